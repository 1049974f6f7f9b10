"""3-D sphere centres to joint angles q2, q3, q4 (joint 1 held at 0).

With joint 1 at 0 the arm's chain is :math:`R_x(q_2)\\,R_y(q_3)` at the blue sphere, then
:math:`R_x(q_4)` at the green one, so link 2 points along

.. math::

    d = \\frac{g - b}{\\lVert g - b \\rVert} = R_x(q_2)\\,R_y(q_3)\\,\\hat z
      = \\begin{pmatrix} \\sin q_3 \\\\ -\\sin q_2 \\cos q_3 \\\\ \\cos q_2 \\cos q_3 \\end{pmatrix}

and link 3 along :math:`e = (r - g)/\\lVert r - g \\rVert = R_x(q_2)R_y(q_3)R_x(q_4)\\,\\hat z`
(b, g, r: the blue, green and red centres). The report's method (:func:`closed_form_angles`)
reads the angles straight off these vectors:

.. math::

    q_2 = \\operatorname{atan2}(-d_y,\\ d_z), \\qquad
    d' = R_x(-q_2)\\,d, \\qquad q_3 = \\operatorname{atan2}(d'_x,\\ d'_z), \\qquad
    q_4 = \\operatorname{atan2}\\big(a \\cdot (d \\times e),\\ d \\cdot e\\big)

where :math:`a = R_x(q_2)R_y(q_3)\\,\\hat x` is joint 4's axis, which gives the angle between the
links its sign. Near :math:`q_3 = \\pm\\pi/2` link 2 points along x and :math:`d_y, d_z` both
vanish: q2 is then unknowable from link 2 alone and the closed form jumps about (in the 30 s
motion this happens at t ≈ 9 s and 27 s). Link 3 still carries q2 there, so :func:`joint_angles`
by default refines the closed form with a few Gauss–Newton steps that fit the forward kinematics
of *both* the green and the red sphere:

.. math::

    \\min_{q_2, q_3, q_4} \\lVert g(q) - g \\rVert^2 + \\lVert r(q) - r \\rVert^2

Conventions: world frame, metres; angles in radians within ``ivrkit.world.JOINT_LIMITS``.

>>> import numpy as np
>>> spheres = {"yellow": np.zeros(3), "blue": np.array([0, 0, 2.5]),
...            "green": np.array([0, 0, 6.0]), "red": np.array([0, -3.0, 6.0])}
>>> joint_angles(spheres).round(4)                  # joint 4 bent a right angle
array([0.    , 0.    , 1.5708])
"""

import numpy as np

from ivrkit import world
from ivrkit.checks import check_array, check_choice

METHODS = ("least_squares", "closed_form")

#: Below this |cos q3| the closed form's q2 is unreliable and the least squares tries more starts.
SINGULAR_COS = 0.3

#: A fit whose spheres are this close (sum of squares, m^2) needs no other start.
WELL_FITTED = 1e-3

_LIMITS = world.JOINT_LIMITS[1:]
_L1, _L2, _L3 = world.LINK_LENGTHS


def _check_spheres(spheres):
    if not isinstance(spheres, dict):
        raise TypeError(f"spheres must be a dict colour -> (3,) position or None, "
                        f"got {type(spheres).__name__}")
    checked = {}
    for colour, position in spheres.items():
        check_choice("spheres key", colour, world.SPHERE_COLOURS)
        checked[colour] = None if position is None else check_array(
            f"spheres[{colour!r}]", position, (3,))
    return {colour: checked.get(colour) for colour in world.SPHERE_COLOURS}


def _rx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]])


def arm_points(q):
    """Green and red sphere centres for joint angles ``(q2, q3, q4)`` with joint 1 at 0.

    .. math::

        g = (0, 0, 2.5)^T + R_x(q_2) R_y(q_3) (0, 0, 3.5)^T, \\qquad
        r = g + R_x(q_2) R_y(q_3) R_x(q_4) (0, 0, 3)^T

    Parameters
    ----------
    q : (3,) float, radians

    Returns
    -------
    green, red : (3,) float, metres

    >>> green, red = arm_points([0.0, 0.0, 0.0])
    >>> green, red
    (array([0., 0., 6.]), array([0., 0., 9.]))
    """
    q = check_array("q", q, (3,))
    return _arm_points(q)


def _arm_points(q):
    rotation = _rx(q[0]) @ _ry(q[1])
    green = np.array([0.0, 0.0, _L1]) + rotation[:, 2] * _L2
    red = green + (rotation @ _rx(q[2]))[:, 2] * _L3
    return green, red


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
    d = green - blue
    q2 = np.arctan2(-d[1], d[2])
    d_back = _rx(-q2) @ d
    q3 = np.arctan2(d_back[0], d_back[2])
    q4 = np.nan
    if red is not None and not np.allclose(red, green):
        e = red - green
        axis = (_rx(q2) @ _ry(q3))[:, 0]
        d_unit, e_unit = d / np.linalg.norm(d), e / np.linalg.norm(e)
        q4 = np.arctan2(axis @ np.cross(d_unit, e_unit), d_unit @ e_unit)
    q = np.array([q2, q3, q4])
    return np.where(np.isnan(q), q, np.clip(q, _LIMITS[:, 0], _LIMITS[:, 1]))


def _drx(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[0, 0, 0], [0, -s, -c], [0, c, -s]])


def _dry(a):
    c, s = np.cos(a), np.sin(a)
    return np.array([[-s, 0, c], [0, 0, 0], [-c, 0, -s]])


def _arm_jacobians(q):
    """Green and red centres and their ``(3, 3)`` Jacobians in (q2, q3, q4)."""
    rx2, ry3, rx4 = _rx(q[0]), _ry(q[1]), _rx(q[2])
    d2, d3 = _drx(q[0]) @ ry3, rx2 @ _dry(q[1])
    link2, link3 = (rx2 @ ry3)[:, 2], (rx2 @ ry3 @ rx4)[:, 2]
    green = np.array([0.0, 0.0, _L1]) + _L2 * link2
    red = green + _L3 * link3
    jac_green = np.column_stack([_L2 * d2[:, 2], _L2 * d3[:, 2], np.zeros(3)])
    jac_red = jac_green + _L3 * np.column_stack([(d2 @ rx4)[:, 2], (d3 @ rx4)[:, 2],
                                                 (rx2 @ ry3 @ _drx(q[2]))[:, 2]])
    return green, red, jac_green, jac_red


def _refine(q, green, red, iterations=8):
    """Gauss–Newton on the green and red sphere positions, within the joint limits."""
    if green is None and red is None:
        return q
    for _ in range(iterations):
        g, r, jac_g, jac_r = _arm_jacobians(q)
        parts = [(g - green, jac_g)] if green is not None else []
        parts += [(r - red, jac_r)] if red is not None else []
        residual = np.concatenate([p[0] for p in parts])
        jac = np.vstack([p[1] for p in parts])
        # A little damping keeps the step finite where a joint does not move the spheres
        # (q4 with red missing, q2 at the q3 = +-pi/2 singularity with link 3 straight).
        step = np.linalg.solve(jac.T @ jac + 1e-6 * np.eye(3), -jac.T @ residual)
        q = np.clip(q + step, _LIMITS[:, 0], _LIMITS[:, 1])
        if step @ step < 1e-12:
            break
    return q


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
        with red missing q4 is ``previous[2]``; with both missing the result is ``previous``.
        Without it those fall back to 0.
    method : {"least_squares", "closed_form"}
        ``"closed_form"`` is the report's atan2 method alone; ``"least_squares"`` (default)
        refines it by fitting the forward kinematics to green and red, which stays continuous
        through the q3 = ±π/2 singularity.

    Returns
    -------
    (3,) float, radians
        q2, q3, q4 within their limits.

    Raises
    ------
    TypeError, ValueError
        If ``spheres`` is not a dict of known colours to ``(3,)`` arrays or None, ``previous``
        is not a finite ``(3,)`` array, or ``method`` is unknown.

    >>> from ivrkit.vision.angles import arm_points
    >>> green, red = arm_points([0.3, -0.6, 1.0])
    >>> joint_angles({"blue": np.array([0, 0, 2.5]), "green": green, "red": red}).round(6)
    array([ 0.3, -0.6,  1. ])
    >>> joint_angles({"green": green, "red": None}, previous=[0, 0, 0.5]).round(6)
    array([ 0.3, -0.6,  0.5])
    """
    spheres = _check_spheres(spheres)
    previous = None if previous is None else check_array("previous", previous, (3,))
    check_choice("method", method, METHODS)
    return _joint_angles(spheres, previous, method)


def _joint_angles(spheres, previous, method):
    blue = spheres["blue"] if spheres["blue"] is not None else np.array([0.0, 0.0, _L1])
    green, red = spheres["green"], spheres["red"]
    fallback = np.zeros(3) if previous is None else np.asarray(previous, float)
    if green is None or np.allclose(green, blue):
        if red is None or method == "closed_form":
            return fallback.copy()
        return _refine(fallback.copy(), None, red)
    q = _closed_form(blue, green, red)
    if np.isnan(q[2]):
        q[2] = fallback[2]
    if method == "closed_form":
        return q
    # Refine the closed form. Near the singularity (link 2 within ~17 degrees of the x axis),
    # where the closed form's q2 may be anything, or if that fit leaves the spheres off, keep
    # the best of more starts: the previous estimate, and a spread of q2 values if there is
    # no previous estimate or it fits no better.
    singular = abs(np.cos(q[1])) < SINGULAR_COS
    fits = [_refine(q, green, red)]
    if not singular and _misfit(fits[0], green, red) < WELL_FITTED:
        return fits[0]
    if previous is not None:
        fits.append(_refine(np.clip(fallback, _LIMITS[:, 0], _LIMITS[:, 1]), green, red))
    if min(_misfit(fit, green, red) for fit in fits) >= WELL_FITTED or (
            singular and previous is None):
        fits += [_refine(np.array([q2, q[1], q[2]]), green, red) for q2 in (-1.0, 0.0, 1.0)]
    return min(fits, key=lambda fit: _misfit(fit, green, red))


def _misfit(q, green, red):
    g, r = _arm_points(q)
    return np.sum((g - green) ** 2) + (0.0 if red is None else np.sum((r - red) ** 2))
