"""Joint 1 moving (option 4.1): all four joint angles q1..q4 from the sphere centres.

With joint 1 turning, the arm beyond joints 2/3 is :math:`R = R_z(q_1) R_x(q_2) R_y(q_3)`, and
the located spheres b, g, r (blue, green, red) give two directions,

.. math::

    d = \\frac{g - b}{\\lVert g - b \\rVert} = R\\,\\hat z, \\qquad
    e = \\frac{r - g}{\\lVert r - g \\rVert} = R\\,R_x(q_4)\\,\\hat z .

Joint 4 turns link 3 about :math:`a = R\\,\\hat x`, which is perpendicular to both links, so
:math:`a = \\pm\\, d \\times e / \\lVert d \\times e \\rVert`. Either sign gives a frame
:math:`R = [a,\\ d \\times a,\\ d]`, and each frame has exactly one set of angles within the
limits (:func:`closed_form_branches`):

.. math::

    q_2 = \\arcsin R_{zy}, \\quad q_3 = \\operatorname{atan2}(-R_{zx}, R_{zz}), \\quad
    q_1 = \\operatorname{atan2}(-R_{xy}, R_{yy}), \\quad
    q_4 = \\operatorname{atan2}\\big(-(R^T e)_y,\\ (R^T e)_z\\big).

**What the spheres cannot tell.** The two signs of :math:`a` are the two *branches*
:math:`(q_1, q_2, q_3, q_4)` and :math:`(q_1 \\mp \\pi, -q_2, -q_3, -q_4)`
(:func:`mirror_branch`): they put every sphere in the same place, so no picture tells them
apart. Only continuity does: from a known start, the branch nearer the previous estimate is the
one the arm is on (the other is π away in q1). And where link 3 is in line with link 2
(:math:`q_4 \\approx 0`, the arm beyond joint 2 straight; also the arm straight up, q = 0),
:math:`d \\times e` vanishes: the spheres then fix only the direction of link 2, and q1 can take
any value, q2 and q3 following it. Near :math:`|q_2| = \\pi/2` the same happens to
:math:`q_1 \\pm q_3` (only their sum or difference is seen). :func:`observability` measures
how well the spheres pin the angles down: the smallest singular value of the spheres' Jacobian.

**How this is handled** (:func:`all_joint_angles`). Both branches, with q1 unwrapped to lie
within π of the previous estimate, are refined by Gauss–Newton on the forward kinematics of the
green and red spheres (:func:`ivrkit.kinematics.joint_positions`) with a weak pull towards the
previous estimate :math:`q_p`,

.. math::

    \\min_q \\ \\lVert g(q) - g \\rVert^2 + \\lVert r(q) - r \\rVert^2
        + \\lambda \\lVert q - q_p \\rVert^2 ,

and the one with the smaller cost is kept. In a direction of q where the spheres move by s
metres per radian, the fit stays a fraction :math:`\\lambda / (s^2 + \\lambda)` of the way at
:math:`q_p`: nothing where the spheres determine q (s = 0.3–1.3 m/rad over most of a motion,
against λ = :data:`PRIOR_WEIGHT` m²/rad²), all of it where they do not (s → 0 in the
directions above, or for what a sphere not located would have told). Over a recording,
:func:`estimate_motion` starts at the known start and passes a constant-velocity prediction as
:math:`q_p`, so that q1 carries on at its last speed through the straight-arm passages instead
of stopping, and the branch is kept after them. What is left is the prediction's error over
those passages: q1 and q3 are off by up to ~0.1 rad in option 4.1's motion (at t ≈ 7 s and
20–21 s, where q4 ≈ 0 runs into q2 ≈ -π/2), against ~0.005 rad elsewhere.

Conventions: world frame, metres; angles radians within ``ivrkit.geometry.JOINT_LIMITS``.

>>> from ivrkit import kinematics
>>> q = np.array([2.0, 0.3, -0.5, 0.8])
>>> spheres = kinematics.joint_positions(q)
>>> all_joint_angles(spheres, previous=[1.9, 0.2, -0.4, 0.7]).round(3)
array([ 2. ,  0.3, -0.5,  0.8])
>>> all_joint_angles(spheres, previous=[-1.2, -0.3, 0.5, -0.8]).round(3)   # the other branch
array([-1.142, -0.3  ,  0.5  , -0.8  ])
"""

import numpy as np

from ivrkit import geometry, kinematics
from ivrkit.checks import check_array, check_choice, check_number, check_q

#: Weight λ of the pull towards the previous estimate, m² per rad².
PRIOR_WEIGHT = 0.005

#: Below this :math:`\\lVert d \\times e \\rVert` (the sine of q4) the closed form is not tried:
#: the spheres do not fix joint 4's axis.
STRAIGHT = 0.02

#: How much of each tick's change in the estimate :func:`estimate_motion` takes into its
#: velocity (the rest is the previous velocity): smooths the prediction against noise.
VELOCITY_GAIN = 0.3

#: Gauss–Newton steps per fit.
ITERATIONS = 6

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)
_BLUE = np.array([0.0, 0.0, geometry.LINK_LENGTHS[0]])
_FITTED = ("green", "red")


def mirror_branch(q):
    """The other joint angles that put every sphere where ``q`` does.

    .. math:: (q_1, q_2, q_3, q_4) \\mapsto (q_1 \\mp \\pi,\\ -q_2,\\ -q_3,\\ -q_4)

    with the sign that keeps q1 within ±π. Turning joint 1 by π and every other joint the other
    way round is the same arm: :math:`R_z(\\pi) R_x(-q_2) R_y(-q_3) R_x(-q_4) =
    R_x(q_2) R_y(q_3) R_x(q_4) R_z(\\pi)`, and a turn about z does not move the spheres on it.

    Parameters
    ----------
    q : (4,) float, radians

    Returns
    -------
    (4,) float, radians

    Raises
    ------
    ValueError
        If ``q`` is not a finite ``(4,)`` array within the joint limits.

    >>> from ivrkit import kinematics
    >>> q = np.array([0.5, 0.2, -0.3, 1.0])
    >>> mirror_branch(q).round(4)
    array([-2.6416, -0.2   ,  0.3   , -1.    ])
    >>> bool(np.allclose(kinematics.forward_kinematics(mirror_branch(q)),
    ...                  kinematics.forward_kinematics(q)))
    True
    """
    q = check_q(q)
    return _mirror(q)


def _mirror(q):
    flipped = -q
    flipped[0] = q[0] - np.pi if q[0] > 0 else q[0] + np.pi
    return flipped


def closed_form_branches(blue, green, red):
    """Both branches of the joint angles that the three spheres allow, in closed form.

    See the module docstring for the formulas: joint 4's axis is the normal of the plane of
    the two links, up to its sign, and each sign gives one branch.

    Parameters
    ----------
    blue, green, red : (3,) float, metres
        Sphere centres.

    Returns
    -------
    (2, 4) float, radians, or None
        The two branches (the first with joint 4's axis along :math:`d \\times e`), clipped to
        the joint limits; None where link 3 is in line with link 2 (their directions within
        :data:`STRAIGHT`), which leaves q1 undetermined.

    Raises
    ------
    ValueError
        If a position is not a finite ``(3,)`` array, or two of them coincide.

    >>> from ivrkit import kinematics
    >>> spheres = kinematics.joint_positions([1.0, 0.4, 0.2, -0.6])
    >>> closed_form_branches(spheres["blue"], spheres["green"], spheres["red"]).round(4)
    array([[-2.1416, -0.4   , -0.2   ,  0.6   ],
           [ 1.    ,  0.4   ,  0.2   , -0.6   ]])
    >>> closed_form_branches([0, 0, 2.5], [0, 0, 6], [0, 0, 9]) is None     # straight up
    True
    """
    names = ("blue", "green", "red")
    points = [check_array(name, value, (3,)) for name, value in zip(names, (blue, green, red))]
    for k in (0, 1):
        if np.allclose(points[k], points[k + 1]):
            raise ValueError(f"{names[k + 1]} must differ from {names[k]}, "
                             f"got {tuple(points[k + 1].tolist())} for both")
    return _branches(*points)


def _branches(blue, green, red):
    d = (green - blue) / np.linalg.norm(green - blue)
    e = (red - green) / np.linalg.norm(red - green)
    normal = np.cross(d, e)
    if np.linalg.norm(normal) < STRAIGHT:
        return None
    axis = normal / np.linalg.norm(normal)
    branches = []
    for sign in (1.0, -1.0):
        x = sign * axis
        frame = np.column_stack([x, np.cross(d, x), d])
        q2 = np.arcsin(np.clip(frame[2, 1], -1.0, 1.0))
        q3 = np.arctan2(-frame[2, 0], frame[2, 2])
        q1 = np.arctan2(-frame[0, 1], frame[1, 1])
        local = frame.T @ e
        q4 = np.arctan2(-local[1], local[2])
        branches.append([q1, q2, q3, q4])
    return np.clip(np.array(branches), _LIMITS[:, 0], _LIMITS[:, 1])


def observability(q):
    """How firmly the green and red spheres pin the joint angles down near ``q``.

    The smallest singular value of the ``(6, 4)`` Jacobian of the green and red centres with
    respect to q1..q4 (:func:`ivrkit.kinematics.joint_jacobians`): the sphere motion, in metres,
    of the least visible unit change of the joint angles. It is 0 where some change of the
    angles moves no sphere: with link 3 in line with link 2 (q4 = 0) and at
    :math:`|q_2| = \\pi/2`.

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians

    Returns
    -------
    float or (n,) float, metres per radian

    Raises
    ------
    ValueError
        If ``q`` is not a finite ``(4,)`` or ``(n, 4)`` array within the joint limits.

    >>> round(observability([0.0, 0.0, 0.0, 0.0]), 6)        # straight up: q1 is not seen
    0.0
    >>> round(observability([0.0, 0.3, -0.2, 1.0]), 2)
    1.16
    """
    q = check_q(q)
    jacobians = kinematics.joint_jacobians(q, check=False)
    stacked = np.concatenate([jacobians[name] for name in _FITTED], axis=-2)
    smallest = np.linalg.svd(stacked, compute_uv=False)[..., -1]
    return float(smallest) if np.ndim(q) == 1 else smallest


def all_joint_angles(spheres, *, previous=None, prior_weight=PRIOR_WEIGHT):
    """Estimate all four joint angles q1..q4 from the sphere centres (joint 1 moving).

    Both closed-form branches (:func:`closed_form_branches`) and ``previous`` itself are
    refined by Gauss–Newton on the green and red spheres with a pull of weight
    ``prior_weight`` towards ``previous``; the fit with the smallest cost wins (see the module
    docstring). So the branch nearer ``previous`` is kept, and what the spheres do not
    determine (q1 with the arm beyond joint 2 straight, q4 with red not located, ...) stays
    at ``previous``.

    Parameters
    ----------
    spheres : dict of str -> (3,) float or None, metres
        As :func:`ivrkit.vision.locate_spheres` returns them; green and red are fitted, blue
        (where located) sets the origin of the closed form's link 2.
    previous : (4,) float, radians, optional
        What the angles are expected to be now: the last estimate, or (as
        :func:`estimate_motion` passes it) a prediction from the last few. Default q = 0, the
        pose every Sim starts in. Angles a little past the limits (a prediction) are clipped.
    prior_weight : float, m² per rad², > 0
        λ, the pull towards ``previous``.

    Returns
    -------
    (4,) float, radians
        q1..q4 within the joint limits.

    Raises
    ------
    TypeError, ValueError
        If ``spheres`` is not a dict of known colours to ``(3,)`` arrays or None, ``previous``
        is not a finite ``(4,)`` array, or ``prior_weight`` is not positive.

    >>> from ivrkit import kinematics
    >>> spheres = kinematics.joint_positions([-2.5, 0.6, 0.4, -0.9])
    >>> all_joint_angles(spheres, previous=[-2.4, 0.5, 0.5, -0.8]).round(3)
    array([-2.5,  0.6,  0.4, -0.9])
    >>> straight = kinematics.joint_positions([1.2, 0.0, 0.0, 0.0])   # q1 unobservable
    >>> all_joint_angles(straight, previous=[0.7, 0.0, 0.0, 0.0]).round(4)
    array([0.7, 0. , 0. , 0. ])
    """
    spheres = _check_spheres(spheres)
    previous = np.zeros(4) if previous is None else check_q(previous, name="previous",
                                                             limits=False)
    prior_weight = check_number("prior_weight", prior_weight, low=0, low_open=True)
    return _all_joint_angles(spheres, np.clip(previous, _LIMITS[:, 0], _LIMITS[:, 1]),
                             prior_weight)


def estimate_motion(spheres, *, start=(0.0, 0.0, 0.0, 0.0), prior_weight=PRIOR_WEIGHT,
                    velocity_gain=VELOCITY_GAIN):
    """Estimate q1..q4 over a recording, tick by tick, from a known start.

    Tick k is fitted by :func:`all_joint_angles` with ``previous`` the constant-velocity
    prediction :math:`\\hat q_k = q_{k-1} + v_{k-1}`, where the velocity per tick follows the
    estimates, :math:`v_k = \\beta (q_k - q_{k-1}) + (1 - \\beta) v_{k-1}` (β =
    ``velocity_gain``), starting at rest at ``start``. Through the poses where the spheres do
    not determine q1 the estimate carries on at the last velocity, and afterwards the branch
    nearer the prediction is kept. Each tick uses only the ticks before it, so running this
    after the recording gives what a live loop would have.

    Parameters
    ----------
    spheres : sequence of dict str -> (3,) float or None, metres
        One :func:`ivrkit.vision.locate_spheres` result per tick, at a steady rate.
    start : (4,) float, radians
        The joint angles before the first tick (the arm at rest there). Default q = 0, where
        every Sim starts.
    prior_weight : float, m² per rad², > 0
        λ of :func:`all_joint_angles`.
    velocity_gain : float in (0, 1]
        β above.

    Returns
    -------
    (n, 4) float, radians
        q1..q4 at each tick.

    Raises
    ------
    TypeError, ValueError
        For a bad sphere dict (naming its tick), ``start`` not a valid ``(4,)`` joint vector,
        or a gain out of range.

    Ten seconds at 10 Hz with link 3 passing through line with link 2 (q4 = 0) at t = 4.5 s,
    while joint 1 turns:

    >>> from ivrkit import kinematics
    >>> t = np.arange(1, 101) / 10
    >>> truth = np.column_stack([1.5 * np.sin(0.3 * t), 0.5 * np.sin(0.5 * t),
    ...                          0.4 * np.sin(0.4 * t), 0.8 * np.cos(0.35 * t)])
    >>> located = [kinematics.joint_positions(q) for q in truth]
    >>> estimates = estimate_motion(located, start=[0.0, 0.0, 0.0, 0.8])
    >>> float(np.abs(estimates - truth).max()) < 0.02                     # radians
    True
    """
    start = check_q(start, name="start")
    prior_weight = check_number("prior_weight", prior_weight, low=0, low_open=True)
    velocity_gain = check_number("velocity_gain", velocity_gain, low=0, high=1, low_open=True)
    estimates = np.empty((len(spheres), 4))
    last, velocity = start, np.zeros(4)
    for k, located in enumerate(spheres):
        located = _check_spheres(located, name=f"spheres[{k}]")
        prediction = np.clip(last + velocity, _LIMITS[:, 0], _LIMITS[:, 1])
        estimates[k] = _all_joint_angles(located, prediction, prior_weight)
        velocity = velocity_gain * (estimates[k] - last) + (1 - velocity_gain) * velocity
        last = estimates[k]
    return estimates


def _all_joint_angles(spheres, previous, prior_weight):
    targets = {name: spheres[name] for name in _FITTED if spheres[name] is not None}
    if not targets:
        return previous.copy()
    starts = [previous]
    if len(targets) == 2:
        blue = _BLUE if spheres["blue"] is None else spheres["blue"]
        ends = (blue, targets["green"], targets["red"])
        if not (np.allclose(ends[0], ends[1]) or np.allclose(ends[1], ends[2])):
            branches = _branches(*ends)
            if branches is not None:
                starts += [_unwrap(branch, previous[0]) for branch in branches]
    fits, costs = _refine(np.array(starts), targets, previous, prior_weight)
    best = fits[int(np.argmin(costs))]
    return np.clip(best, _LIMITS[:, 0], _LIMITS[:, 1])


def _unwrap(q, reference):
    """``q`` with q1 moved by a multiple of 2π to within π of ``reference``."""
    q = q.copy()
    q[0] = reference + (q[0] - reference + np.pi) % (2 * np.pi) - np.pi
    return q


def _refine(q, targets, previous, prior_weight):
    """Gauss–Newton on ``(m, 4)`` starts at once; their fits and costs."""
    names = list(targets)
    target = np.concatenate([targets[name] for name in names])
    damping = prior_weight * np.eye(4)
    for _ in range(ITERATIONS):
        positions = kinematics.joint_positions(q, check=False)
        jacobians = kinematics.joint_jacobians(q, check=False)
        residual = np.concatenate([positions[name] for name in names], axis=1) - target
        jac = np.concatenate([jacobians[name] for name in names], axis=1)
        jt = np.transpose(jac, (0, 2, 1))
        gradient = jt @ residual[..., None] + prior_weight * (q - previous)[..., None]
        step = -np.linalg.solve(jt @ jac + damping, gradient)[..., 0]
        # Joint 1 may leave ±pi while it converges (it is clipped at the end); joints 2-4 not.
        q = q + step
        q[:, 1:] = np.clip(q[:, 1:], _LIMITS[1:, 0], _LIMITS[1:, 1])
        if np.max(np.abs(step)) < 1e-7:
            break
    positions = kinematics.joint_positions(q, check=False)
    residual = np.concatenate([positions[name] for name in names], axis=1) - target
    costs = (residual ** 2).sum(axis=1) + prior_weight * ((q - previous) ** 2).sum(axis=1)
    return q, costs


def _check_spheres(spheres, name="spheres"):
    if not isinstance(spheres, dict):
        raise TypeError(f"{name} must be a dict colour -> (3,) position or None, "
                        f"got {type(spheres).__name__}")
    checked = dict.fromkeys(geometry.SPHERE_COLOURS)
    for colour, position in spheres.items():
        check_choice(f"{name} key", colour, geometry.SPHERE_COLOURS)
        checked[colour] = None if position is None else check_array(
            f"{name}[{colour!r}]", position, (3,))
    return checked
