"""How far the arm is from the box: distances between points, links and an upright box.

The box is an upright ``ivrkit.geometry.BOX_SIZE`` cuboid given by its centre; the arm is the union
of its four spheres and three link cylinders. Used to measure a run (``Run.clearance``), to
plot clearances and by the reference's null-space task (instructors' install). Positions in
metres, world frame.

>>> float(box_distance([0.0, 0.0, 2.0], [0.0, 0.0, 0.0]))  # 0.4 above the lid
1.6
"""

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_points

#: Half the box's size along x, y, z, m.
BOX_HALF_SIZE = np.asarray(geometry.BOX_SIZE, dtype=float) / 2

# The arm as capsules: (start sphere, end sphere, radius); spheres cover the cylinders' ends.
_LINKS = (("yellow", "blue", geometry.LINK_RADII[0]), ("blue", "green", geometry.LINK_RADII[1]),
          ("green", "red", geometry.LINK_RADII[2]))


def box_offset(points, box):
    """Return the vector from the nearest point of the box to each point (0 inside the box).

    The unchecked core of :func:`box_distance`, for inner loops: ``points`` and ``box`` must be
    float arrays that broadcast, ``(n, 3)`` or ``(3,)``, m.

    >>> box_offset(np.array([[1.0, 0.0, 0.0]]), np.zeros(3))
    array([[0.8, 0. , 0. ]])
    """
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
    distance = np.linalg.norm(box_offset(rows, centres), axis=1)
    return float(distance[0]) if single else distance


def _segment_box_distance(start, end, box, iterations=48):
    """Distance from segments ``start -> end`` (n, 3) to boxes at ``box`` (n, 3).

    The distance to a convex set is convex along a segment, so a golden-section search finds
    its minimum.
    """
    ratio = (np.sqrt(5) - 1) / 2
    low, high = np.zeros(len(start)), np.ones(len(start))

    def along(s):
        return np.linalg.norm(box_offset(start + s[:, None] * (end - start), box), axis=1)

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
        ``Sim.truth().spheres`` or :func:`ivrkit.world.arm.sphere_positions`.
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

    >>> from ivrkit.world import arm
    >>> gaps = part_clearances(arm.sphere_positions([0.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 8.0])
    >>> round(gaps["link3"], 6), round(gaps["red"], 6)  # link 3 (r 0.1) passes 0.8 m from it
    (0.7, 0.7)
    """
    missing = [name for name in geometry.SPHERE_COLOURS if name not in spheres]
    if missing:
        raise ValueError(f"spheres must have {geometry.SPHERE_COLOURS!r}, missing {missing!r}")
    centres = {}
    single = False
    for name in geometry.SPHERE_COLOURS:
        centres[name], single = check_points(f"spheres[{name!r}]", spheres[name])
    boxes, box_single = check_points("box", box)
    n = max(len(boxes), *(len(c) for c in centres.values()))
    centres = {name: np.broadcast_to(c, (n, 3)) for name, c in centres.items()}
    boxes = np.broadcast_to(boxes, (n, 3))
    gaps = {name: np.linalg.norm(box_offset(centres[name], boxes), axis=1)
            - geometry.SPHERE_RADII[name] for name in geometry.SPHERE_COLOURS}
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

    >>> from ivrkit.world import arm
    >>> round(arm_clearance(arm.sphere_positions([0.0, 0.0, 0.0, 0.0]), [1.0, 0.0, 8.0]), 6)
    0.7
    """
    gaps = part_clearances(spheres, box)
    return min(gaps.values()) if isinstance(gaps["red"], float) else np.min(list(gaps.values()),
                                                                            axis=0)
