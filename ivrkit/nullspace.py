"""Null-space control: move the arm away from the box without moving the end effector.

With a damped pseudo-inverse :math:`J^*` of the end effector's Jacobian, any joint velocity
:math:`\\dot q_0` projected by :math:`N = I - J^* J` barely moves the end effector
(:math:`J N \\approx 0`; exactly 0 without damping), so a secondary task can ride on the primary
one:

.. math::

    \\dot q = J^*(q)\\,(K_d \\dot x_d + K_p \\Delta x) + (I - J^* J)\\,\\dot q_0 .

Why not the report's :math:`w(q) = \\|\\mathrm{FK}(q) - b\\|`? Its gradient is
:math:`\\nabla w = J^T (\\mathrm{FK} - b) / w`, which lies in the row space of :math:`J`, and
:math:`N` removes exactly that: :math:`N \\nabla w \\approx 0`. The end effector's distance to the
box is the primary task's business; only the *rest* of the arm can move in the null space. So
:math:`\\dot q_0` here climbs the distance between the box and points spread along links 2 and 3
(:func:`avoidance_velocity`).

The box is an upright ``ivrkit.world.BOX_SIZE`` cuboid; its centre ``b`` comes from vision.
Positions in metres, world frame; angles in radians.

>>> import numpy as np
>>> from ivrkit import nullspace
>>> float(nullspace.box_distance([0.0, 0.0, 2.0], [0.0, 0.0, 0.0]))  # 0.4 above the lid
1.6
"""

import numpy as np

from ivrkit import kinematics, world
from ivrkit._checks import check_array, check_number, check_points

#: Half the box's size along x, y, z, m.
BOX_HALF_SIZE = np.asarray(world.BOX_SIZE, dtype=float) / 2

# The arm as capsules: (start sphere, end sphere, radius); spheres cover the cylinders' ends.
_LINKS = (("yellow", "blue", world.LINK_RADII[0]), ("blue", "green", world.LINK_RADII[1]),
          ("green", "red", world.LINK_RADII[2]))


def _box_offset(points, box):
    """Vector from the nearest point of the box (centres ``box``) to each of ``points``."""
    relative = points - box
    return relative - np.clip(relative, -BOX_HALF_SIZE, BOX_HALF_SIZE)


def box_distance(points, box):
    """Return the distance from each point to the box's surface (0 inside the box).

    .. math::

        d(p) = \\left\\| (p - b) - \\operatorname{clip}(p - b, -h, h) \\right\\|

    with :math:`h` half the box's size.

    Parameters
    ----------
    points : (3,) or (n, 3) float, m
    box : (3,) or (n, 3) float, m
        Box centre(s); one centre for all points or one per point.

    Returns
    -------
    float or (n,) float, m

    Raises
    ------
    ValueError
        On wrong shapes or values that are not finite.

    >>> box_distance([[1.0, 0.0, 0.0], [0.0, 0.0, 0.0]], [0.0, 0.0, 0.0])
    array([0.8, 0. ])
    """
    rows, single = check_points("points", points)
    centres, _ = check_points("box", box)
    if len(centres) not in (1, len(rows)):
        raise ValueError(f"box must hold 1 or {len(rows)} centres, got {len(centres)}")
    distance = np.linalg.norm(_box_offset(rows, centres), axis=1)
    return float(distance[0]) if single else distance


def _segment_box_distance(start, end, box, iterations=48):
    """Distance from segments ``start -> end`` (n, 3) to boxes at ``box`` (n, 3).

    The distance to a convex set is convex along a segment, so a golden-section search finds
    its minimum.
    """
    ratio = (np.sqrt(5) - 1) / 2
    low, high = np.zeros(len(start)), np.ones(len(start))

    def along(s):
        return np.linalg.norm(_box_offset(start + s[:, None] * (end - start), box), axis=1)

    for _ in range(iterations):
        a, b = high - ratio * (high - low), low + ratio * (high - low)
        left = along(a) <= along(b)
        high = np.where(left, b, high)
        low = np.where(left, low, a)
    return np.minimum.reduce([along((low + high) / 2), along(np.zeros_like(low)),
                              along(np.ones_like(low))])


def part_clearances(spheres, box):
    """Return the gap between each part of the arm and the box.

    The arm is the union of its four spheres and three link cylinders (the spheres cover the
    cylinders' ends, so capsules model the links exactly). The distance from a link's axis to
    the box is convex along the link, so a golden-section search finds it.

    Parameters
    ----------
    spheres : dict of str -> (3,) or (n, 3) float, m
        Centres of ``"yellow"``, ``"blue"``, ``"green"`` and ``"red"``, as in
        ``Sim.truth().spheres`` or :func:`ivrkit.kinematics.joint_positions`.
    box : (3,) or (n, 3) float, m
        The box's centre(s).

    Returns
    -------
    dict of str -> float or (n,) float, m
        Keys ``"yellow"``, ``"blue"``, ``"green"``, ``"red"`` (spheres) and ``"link1"``,
        ``"link2"``, ``"link3"``: the smallest distance between that part's surface and the
        box's; 0 or less means touching.

    Raises
    ------
    ValueError
        On missing spheres, wrong shapes or values that are not finite.

    >>> from ivrkit import kinematics
    >>> gaps = part_clearances(kinematics.joint_positions([0.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 8.0])
    >>> round(gaps["link3"], 6), round(gaps["red"], 6)  # link 3 (r 0.1) passes 0.8 m from it
    (0.7, 0.7)
    """
    missing = [name for name in world.SPHERE_COLOURS if name not in spheres]
    if missing:
        raise ValueError(f"spheres must have {world.SPHERE_COLOURS!r}, missing {missing!r}")
    centres = {}
    single = False
    for name in world.SPHERE_COLOURS:
        centres[name], single = check_points(f"spheres[{name!r}]", spheres[name])
    boxes, box_single = check_points("box", box)
    n = max(len(boxes), *(len(c) for c in centres.values()))
    centres = {name: np.broadcast_to(c, (n, 3)) for name, c in centres.items()}
    boxes = np.broadcast_to(boxes, (n, 3))
    gaps = {name: np.linalg.norm(_box_offset(centres[name], boxes), axis=1)
            - world.SPHERE_RADII[name] for name in world.SPHERE_COLOURS}
    for i, (a, b, radius) in enumerate(_LINKS):
        gaps[f"link{i + 1}"] = _segment_box_distance(centres[a], centres[b], boxes) - radius
    return {name: float(g[0]) if single and box_single else g for name, g in gaps.items()}


def arm_clearance(spheres, box):
    """Return the gap between the arm (links and spheres) and the box.

    .. math:: \\min_{\\text{parts}}\\; d(\\text{part}, \\text{box})

    over the parts of :func:`part_clearances` (see there for the parameters).

    Returns
    -------
    float or (n,) float, m
        0 or less means touching.

    Raises
    ------
    ValueError
        On missing spheres, wrong shapes or values that are not finite.

    >>> from ivrkit import kinematics
    >>> round(arm_clearance(kinematics.joint_positions([0.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 8.0]), 6)
    0.7
    """
    gaps = part_clearances(spheres, box)
    return min(gaps.values()) if isinstance(gaps["red"], float) else np.min(list(gaps.values()),
                                                                            axis=0)


def keep_out(target, box, distance):
    """Return the target pushed out to at least ``distance`` from the box's surface.

    .. math::

        x_g = \\begin{cases} p & d(p) \\ge r \\\\
              c + r\\,\\dfrac{p - c}{\\|p - c\\|} & \\text{otherwise} \\end{cases}

    with :math:`c` the point of the box nearest the target :math:`p`, :math:`d(p)=\\|p-c\\|`
    and :math:`r` the keep-out ``distance``. The end effector is the one part of the arm the
    null space cannot move away from the box; aiming it at :math:`x_g` lets it give way.

    Parameters
    ----------
    target : (3,) float, m
    box : (3,) float, m
        The box's centre.
    distance : float, >= 0, m

    Returns
    -------
    (3,) float, m

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values or a negative distance.

    >>> keep_out([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)  # 0.6 above the lid: out to 1.0
    array([0. , 0. , 1.4])
    """
    return _keep_out(check_array("target", target, (3,)), check_array("box", box, (3,)),
                     check_number("distance", distance, low=0))


def _keep_out(target, box, distance):
    offset = _box_offset(target[None, :], box)[0]
    gap = np.linalg.norm(offset)
    if gap >= distance:
        return target
    if gap < 1e-9:  # inside the box: leave along the direction from its centre
        offset = target - box
        gap = np.linalg.norm(offset)
        if gap < 1e-9:
            offset, gap = np.array([0.0, 0.0, 1.0]), 1.0
        return box + offset / gap * (np.abs(offset / gap) @ BOX_HALF_SIZE + distance)
    return target + offset / gap * (distance - gap)


def arm_points(q, *, per_link=4):
    """Return points spread along links 2 and 3 and their Jacobians.

    The links are straight, so a point a fraction ``s`` along the link from ``a`` to ``b`` is
    :math:`p = (1 - s)\\,a + s\\,b` with Jacobian :math:`(1 - s)\\,J_a + s\\,J_b`.

    Parameters
    ----------
    q : (4,) float, radians
    per_link : int
        Number of points per link, evenly spaced from its start (exclusive) to its end
        (inclusive); the end effector is the last point.

    Returns
    -------
    points : (2 * per_link, 3) float, m
    jacobians : (2 * per_link, 3, 4) float, m/rad

    Raises
    ------
    ValueError
        If ``q`` is not a valid ``(4,)`` joint vector or ``per_link`` < 1.

    >>> points, jacobians = arm_points([0, 0, 0, 0], per_link=2)
    >>> points[:, 2]
    array([4.25, 6.  , 7.5 , 9.  ])
    """
    rows, single = kinematics.check_q(q)
    if not single:
        raise ValueError(f"q must have shape (4,), got {rows.shape}")
    if int(per_link) != per_link or per_link < 1:
        raise ValueError(f"per_link must be a positive integer, got {per_link!r}")
    return _arm_points(rows[0], int(per_link))


def _arm_points(q, per_link):
    """:func:`arm_points` for an already-checked ``(4,)`` ``q``."""
    points = kinematics._points(q[None, :])[0]
    jacobians = kinematics._point_jacobians(q[None, :])[0]
    s = np.arange(1, per_link + 1) / per_link
    out_points, out_jacobians = [], []
    for start, end in ((1, 2), (2, 3)):  # blue -> green, green -> red
        out_points.append((1 - s)[:, None] * points[start] + s[:, None] * points[end])
        out_jacobians.append((1 - s)[:, None, None] * jacobians[start]
                             + s[:, None, None] * jacobians[end])
    return np.concatenate(out_points), np.concatenate(out_jacobians)


def avoidance_velocity(q, box, *, gain=1.0, softness=0.3, per_link=4):
    """Return a joint velocity that moves links 2 and 3 away from the box.

    The secondary objective is a smooth minimum of the distances :math:`d_i` from points
    :math:`p_i(q)` spread along links 2 and 3 to the box (the end effector excluded: it belongs
    to the primary task):

    .. math::

        w(q) = -\\sigma \\log \\sum_i e^{-d_i(q)/\\sigma}, \\qquad
        \\dot q_0 = k_0 \\nabla w = k_0 \\sum_i \\pi_i\\, J_i^T\\, \\frac{p_i - c_i}{d_i},
        \\qquad \\pi_i = \\frac{e^{-d_i/\\sigma}}{\\sum_j e^{-d_j/\\sigma}},

    where :math:`c_i` is the point of the box nearest :math:`p_i` and :math:`J_i` the point's
    Jacobian. The weights :math:`\\pi_i` put the push on the part of the arm nearest the box.

    Parameters
    ----------
    q : (4,) float, radians
    box : (3,) float, m
        The box's centre.
    gain : float, >= 0
        :math:`k_0`, rad/s per m of distance gradient.
    softness : float, > 0, m
        :math:`\\sigma`: how sharply the smooth minimum picks the nearest point.
    per_link : int
        Points per link (see :func:`arm_points`).

    Returns
    -------
    (4,) float, rad/s

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, joints outside their limits or bad knobs.

    >>> qdot0 = avoidance_velocity([0.0, 0.3, 0.0, 0.0], [0.0, -3.0, 6.0])
    >>> bool(qdot0[1] < 0)  # the box is towards -y: tilt joint 2 back towards +y
    True
    """
    rows, _ = kinematics.check_q(q)
    if rows.shape[0] != 1:
        raise ValueError(f"q must have shape (4,), got {rows.shape}")
    centre = check_array("box", box, (3,))
    gain = check_number("gain", gain, low=0)
    softness = check_number("softness", softness, low=0, low_open=True)
    if int(per_link) != per_link or per_link < 1:
        raise ValueError(f"per_link must be a positive integer, got {per_link!r}")
    return _avoidance_velocity(rows[0], centre, gain, softness, int(per_link))


def _avoidance_velocity(q, box, gain, softness, per_link):
    """:func:`avoidance_velocity` for already-checked inputs."""
    points, jacobians = _arm_points(q, per_link)
    points, jacobians = points[:-1], jacobians[:-1]  # the end effector is the primary task's
    offset = _box_offset(points, box)
    distance = np.linalg.norm(offset, axis=1)
    weights = np.exp(-(distance - distance.min()) / softness)
    weights /= weights.sum()
    # Inside the box the direction is undefined; push away from its centre instead.
    inside = distance < 1e-9
    offset[inside] = points[inside] - box
    unit = offset / np.linalg.norm(offset, axis=1, keepdims=True).clip(1e-12)
    return gain * np.einsum("i,ijk,ij->k", weights, jacobians, unit)


def nullspace_projector(jacobian, damping):
    """Return :math:`N = I - J^* J`, which maps joint velocities into the task's null space.

    .. math::

        N = I - J^T (J J^T + k^2 I)^{-1} J

    Parameters
    ----------
    jacobian : (3, 4) float
    damping : float, >= 0
        :math:`k`, as in :func:`ivrkit.control.damped_pinv`.

    Returns
    -------
    (4, 4) float

    Raises
    ------
    ValueError
        On a wrong shape, non-finite entries or negative damping.

    >>> from ivrkit import kinematics
    >>> J = kinematics.jacobian([0.2, 0.3, -0.4, 0.5])
    >>> bool(np.allclose(J @ nullspace_projector(J, 0.0), 0, atol=1e-12))
    True
    """
    from ivrkit.control import damped_pinv

    pinv = damped_pinv(jacobian, damping)
    return np.eye(pinv.shape[0]) - pinv @ np.asarray(jacobian, dtype=float)
