"""3-D sphere centres to joint angles q2, q3, q4 (joint 1 held at 0).

With joint 1 at 0 the arm's chain is :math:`R = R_x(q_2)\\,R_y(q_3)` at the blue sphere, then
:math:`R_x(q_4)` at the green one, so link 2 points along

.. math::

    d = \\frac{g - b}{\\lVert g - b \\rVert} = R\\,\\hat z
      = \\begin{pmatrix} \\sin q_3 \\\\ -\\sin q_2 \\cos q_3 \\\\ \\cos q_2 \\cos q_3 \\end{pmatrix}

and link 3 along :math:`e = (r - g)/\\lVert r - g \\rVert = R\\,R_x(q_4)\\,\\hat z`
(b, g, r: the blue, green and red centres). The report's method (:func:`closed_form_angles`)
reads the angles straight off these vectors:

.. math::

    q_2 = \\operatorname{atan2}(-d_y,\\ d_z), \\qquad
    d' = R_x(-q_2)\\,d, \\qquad q_3 = \\operatorname{atan2}(d'_x,\\ d'_z), \\qquad
    q_4 = \\operatorname{atan2}\\big(a \\cdot (d \\times e),\\ d \\cdot e\\big)

where :math:`a = R\\,\\hat x` is joint 4's axis, which gives the angle between the links its
sign. Near :math:`q_3 = \\pm\\pi/2` link 2 points along x and :math:`d_y, d_z` both vanish: q2 is
then unknowable from link 2 alone and the closed form jumps about (in the 30 s motion this
happens at t ≈ 9 s and 27 s). Link 3 still carries q2 there. Its part across link 2 is

.. math::

    e - (e \\cdot d)\\,d = -\\sin q_4\\, R\\,\\hat y
                        = -\\sin q_4 \\begin{pmatrix} 0 \\\\ \\cos q_2 \\\\ \\sin q_2 \\end{pmatrix}

which gives q2 up to a half turn, and only one of the two lies within ±π/2 (``cos q2 >= 0``).
The half turn matters: :math:`(q_2, q_3, q_4)` and :math:`(q_2 + \\pi,\\ \\pi - q_3,\\ -q_4)`
(modulo 2π) put both spheres in exactly the same place. The second lies outside the limits,
but only just when q2 and q3 are both near ±π/2; a fit that starts with the sign of q4 that
belongs to it (as the closed form's q4 does when link 2 cannot show q2) slides to the joint
limits beside it and stays there, q2 and q4 about 3 rad off and red some 0.2 m from where it
was seen.
:func:`joint_angles` therefore fits the forward kinematics (:mod:`ivrkit.kinematics`) of *both*
the green and the red sphere,

.. math::

    \\min_{q \\,\\in\\, \\text{limits}} \\lVert g(q) - g \\rVert^2 + \\lVert r(q) - r \\rVert^2

by Gauss–Newton from several starts at once — q2 read off link 2, q2 read off link 3 (the one
within the limits), and the previous estimate's q2 if there is one — each with q3 from link 2
and the q4 that goes with its own q2, and keeps the best fit. Where the spheres cannot tell two
fits apart (q3 = ±π/2 with q4 = 0 leaves q2 free) any of them is right, and the one that
continues ``previous`` is kept.

Conventions: world frame, metres; angles in radians within ``ivrkit.geometry.JOINT_LIMITS``.

>>> import numpy as np
>>> spheres = {"yellow": np.zeros(3), "blue": np.array([0, 0, 2.5]),
...            "green": np.array([0, 0, 6.0]), "red": np.array([0, -3.0, 6.0])}
>>> joint_angles(spheres).round(4)                  # joint 4 bent a right angle
array([0.    , 0.    , 1.5708])
"""

import numpy as np

from ivrkit import geometry, kinematics
from ivrkit.checks import check_array, check_choice, check_points

METHODS = ("least_squares", "closed_form")

#: A fit from ``previous`` is kept if its misfit (sum of squares, m^2) is within this of the
#: best one: spheres that cannot tell the fits apart should not make the estimate jump.
CONTINUITY_TOLERANCE = 1e-6

#: Gauss–Newton stops after this many steps, or once no start moves by more than STEP_TOLERANCE.
ITERATIONS = 12
STEP_TOLERANCE = 1e-5

_LIMITS = geometry.JOINT_LIMITS[1:]
_LOW, _HIGH = _LIMITS[:, 0], _LIMITS[:, 1]
_BLUE = np.array([0.0, 0.0, geometry.LINK_LENGTHS[0]])


def _check_spheres(spheres):
    if not isinstance(spheres, dict):
        raise TypeError(f"spheres must be a dict colour -> (3,) position or None, "
                        f"got {type(spheres).__name__}")
    checked = {}
    for colour, position in spheres.items():
        check_choice("spheres key", colour, geometry.SPHERE_COLOURS)
        checked[colour] = None if position is None else check_array(
            f"spheres[{colour!r}]", position, (3,))
    return {colour: checked.get(colour) for colour in geometry.SPHERE_COLOURS}


def arm_points(q):
    """Green and red sphere centres for joint angles ``(q2, q3, q4)`` with joint 1 at 0.

    :func:`ivrkit.kinematics.joint_positions` with joint 1 at 0:

    .. math::

        g = (0, 0, 2.5)^T + R_x(q_2) R_y(q_3) (0, 0, 3.5)^T, \\qquad
        r = g + R_x(q_2) R_y(q_3) R_x(q_4) (0, 0, 3)^T

    Parameters
    ----------
    q : (3,) or (n, 3) float, radians
        q2, q3, q4 (any angles; the limits are not checked).

    Returns
    -------
    green, red : (3,) or (n, 3) float, metres

    Raises
    ------
    TypeError, ValueError
        If ``q`` is not a finite ``(3,)`` or ``(n, 3)`` array.

    >>> green, red = arm_points([0.0, 0.0, 0.0])
    >>> green, red
    (array([0., 0., 6.]), array([0., 0., 9.]))
    >>> arm_points([[0.0, 0.0, np.pi / 2]])[1].round(6) + 0.0   # one row per configuration
    array([[ 0., -3.,  6.]])
    """
    rows, single = check_points("q", q)
    points = kinematics.joint_positions(_with_joint1(rows), check=False)
    green, red = points["green"], points["red"]
    return (green[0], red[0]) if single else (green, red)


def _with_joint1(q):
    """``(n, 3)`` angles q2..q4 -> ``(n, 4)`` with joint 1 at 0."""
    return np.column_stack([np.zeros(len(q)), q])


def closed_form_angles(blue, green, red):
    """The report's angles from the link vectors (see the module docstring for the formulas).

    Parameters
    ----------
    blue, green, red : (3,) float, metres
        Sphere centres; ``red`` may be None, and q4 is then NaN.

    Returns
    -------
    (3,) float, radians
        q2, q3, q4, clipped to the joint limits.

    Raises
    ------
    ValueError
        If a position is not a finite ``(3,)`` array or green coincides with blue.

    >>> closed_form_angles([0, 0, 2.5], [0, -3.5, 2.5], [0, -3.5, 5.5]).round(4)
    array([ 1.5708,  0.    , -1.5708])
    """
    blue, green = check_array("blue", blue, (3,)), check_array("green", green, (3,))
    red = None if red is None else check_array("red", red, (3,))
    if np.allclose(blue, green):
        raise ValueError("green must differ from blue to give link 2 a direction, "
                         f"got {tuple(green)} for both")
    return _closed_form(blue, green, red)


def _closed_form(blue, green, red):
    d = _unit(green - blue)
    q2 = np.arctan2(-d[1], d[2])
    # R_x(-q2) d has x-component d_x and z-component sqrt(d_y^2 + d_z^2).
    q3 = np.arctan2(d[0], np.hypot(d[1], d[2]))
    q4 = np.nan if red is None or _coincide(red, green) else _q4(d, _unit(red - green), q2, q3)
    q = np.array([q2, q3, q4])
    return np.where(np.isnan(q), q, np.clip(q, _LOW, _HIGH))


def _unit(v):
    return v / np.linalg.norm(v)


def _coincide(a, b):
    """Whether two sphere centres are too close to give a link a direction."""
    return np.abs(a - b).max() <= 1e-8


def _q4(d, e, q2, q3):
    """Joint 4's signed angle between unit links ``d`` and ``e``, given q2 (scalar or (n,))."""
    q2 = np.asarray(q2, dtype=float)
    # Joint 4's axis R x = (cos q3, sin q2 sin q3, -cos q2 sin q3).
    axis = np.stack(np.broadcast_arrays(np.cos(q3), np.sin(q2) * np.sin(q3),
                                        -np.cos(q2) * np.sin(q3)), axis=-1)
    return np.arctan2(axis @ np.cross(d, e), d @ e)


def _q2_from_link3(d, e):
    """q2 within ±π/2 from link 3's part across link 2, ``-sin q4 (0, cos q2, sin q2)``."""
    across = e - (e @ d) * d
    sign = 1.0 if across[1] >= 0 else -1.0
    return np.arctan2(sign * across[2], sign * across[1])


def _starts(blue, green, red, previous):
    """``(n, 3)`` starts for the fit: q2 from ``previous`` (first), from link 2 and from link 3.

    Each takes q3 from link 2, which always shows it, and the q4 that goes with its own q2, so
    that a q2 never comes with the sign of q4 that only fits the other branch (with red missing,
    q4 is ``previous[2]`` or 0).
    """
    d = _unit(green - blue)
    q3 = np.arctan2(d[0], np.hypot(d[1], d[2]))
    q2 = [np.arctan2(-d[1], d[2])]
    usable_red = red is not None and not _coincide(red, green)
    if usable_red:
        e = _unit(red - green)
        q2.append(_q2_from_link3(d, e))
    if previous is not None:
        q2.insert(0, previous[0])
    q2 = np.array(q2)
    if usable_red:
        q4 = _q4(d, e, q2, q3)
    else:
        q4 = np.full(len(q2), 0.0 if previous is None else previous[2])
    return np.clip(np.column_stack([q2, np.full(len(q2), q3), q4]), _LOW, _HIGH)


def _fit(starts, green, red):
    """Gauss–Newton within the joint limits from each row of ``starts`` (n, 3), all at once.

    Returns the fitted ``(n, 3)`` angles and their misfits ``(n,)``, m^2: the sum of squared
    distances of the spheres given (green and/or red) from where the angles put them, taken
    before the last step (smaller than STEP_TOLERANCE, so it changes the misfit no more than
    float noise; and it saves a forward-kinematics call per tick).
    """
    observed = [(name, p) for name, p in (("green", green), ("red", red)) if p is not None]
    q = starts.copy()
    for _ in range(ITERATIONS):
        rows = _with_joint1(q)
        points = kinematics.joint_positions(rows, check=False)
        jacobians = kinematics.joint_jacobians(rows, check=False)
        residual = np.concatenate([points[name] - p for name, p in observed], axis=1)
        jac = np.concatenate([jacobians[name][:, :, 1:] for name, _ in observed], axis=1)
        step = _gauss_newton_step(jac, residual)
        # A joint at its limit that the step pushes further out is held there and the others
        # re-solved; otherwise the clipped step leaves the fit short of the best within limits.
        held = ((q <= _LOW) & (step < 0)) | ((q >= _HIGH) & (step > 0))
        if held.any():
            step = _gauss_newton_step(jac * ~held[:, None, :], residual)
        moved = np.clip(q + step, _LOW, _HIGH) - q
        q = q + moved
        if np.abs(moved).max() < STEP_TOLERANCE:
            break
    return q, np.sum(residual ** 2, axis=1)


def _gauss_newton_step(jac, residual):
    """``(n, 3)`` steps solving the damped normal equations of each row."""
    jt = np.swapaxes(jac, 1, 2)
    # A little damping keeps the step finite where a joint does not move the spheres (q4 with
    # red missing, q2 at q3 = +-pi/2 with link 3 straight, a joint held at its limit).
    normal = jt @ jac + 1e-6 * np.eye(3)
    return np.linalg.solve(normal, -(jt @ residual[:, :, None]))[:, :, 0]


def joint_angles(spheres, *, previous=None, method="least_squares"):
    """Estimate q2, q3 and q4 from the sphere centres (joint 1 at 0).

    Parameters
    ----------
    spheres : dict of str -> (3,) float or None, metres
        As :func:`ivrkit.vision.reconstruction.locate_spheres` returns them. Only blue, green and red
        are used; a missing blue is taken where it always is, (0, 0, 2.5).
    previous : (3,) float, radians, optional
        The last estimate (e.g. the previous tick's). It stands in for what the spheres cannot
        tell: with green missing q2, q3 come from fitting red alone starting at ``previous``;
        with red missing q4 is ``previous[2]``; with both missing the result is ``previous``
        (within the limits). Without it those fall back to 0. With green there, its q2 is one
        more start of the fit, kept when it fits as well as the best (within
        :data:`CONTINUITY_TOLERANCE`).
    method : {"least_squares", "closed_form"}
        ``"closed_form"`` is the report's atan2 method alone; ``"least_squares"`` (default)
        fits the forward kinematics to green and red from several starts, which stays right
        through the q3 = ±π/2 singularity from one tick's spheres alone.

    Returns
    -------
    (3,) float, radians
        q2, q3, q4 within their limits.

    Raises
    ------
    TypeError, ValueError
        If ``spheres`` is not a dict of known colours to ``(3,)`` arrays or None, ``previous``
        is not a finite ``(3,)`` array, or ``method`` is unknown.

    >>> green, red = arm_points([0.3, -0.6, 1.0])
    >>> joint_angles({"blue": np.array([0, 0, 2.5]), "green": green, "red": red}).round(6)
    array([ 0.3, -0.6,  1. ])
    >>> joint_angles({"green": green, "red": None}, previous=[0, 0, 0.5]).round(6)
    array([ 0.3, -0.6,  0.5])
    >>> green, red = arm_points([1.49, 1.5707, 1.55])    # link 2 along x, q2 near its limit
    >>> joint_angles({"green": green, "red": red}).round(4)
    array([1.49  , 1.5707, 1.55  ])
    """
    spheres = _check_spheres(spheres)
    previous = None if previous is None else check_array("previous", previous, (3,))
    check_choice("method", method, METHODS)
    return _joint_angles(spheres, previous, method)


def _joint_angles(spheres, previous, method):
    blue = spheres["blue"] if spheres["blue"] is not None else _BLUE
    green, red = spheres["green"], spheres["red"]
    fallback = np.zeros(3) if previous is None else np.clip(previous, _LOW, _HIGH)
    if green is None or _coincide(green, blue):
        if red is None or method == "closed_form":
            return fallback.copy()
        return _fit(fallback[None, :], None, red)[0][0]
    if method == "closed_form":
        q = _closed_form(blue, green, red)
        if np.isnan(q[2]):
            q[2] = fallback[2]
        return q
    fits, misfits = _fit(_starts(blue, green, red, previous), green, red)
    best = int(np.argmin(misfits))
    if previous is not None and misfits[0] <= misfits[best] + CONTINUITY_TOLERANCE:
        best = 0
    return fits[best]
