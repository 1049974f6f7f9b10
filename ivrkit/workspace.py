"""The arm's reachable workspace: where the end effector can be, and how far a point is from it.

Joints 2 and 3 sit at :math:`c = (0, 0, L_1)`. Joint 4 bends link 3 against link 2 by
:math:`|q_4| \\le \\pi/2`, so the end effector's distance from :math:`c` is

.. math::

    d(q_4) = \\left|L_2 + L_3 e^{i q_4}\\right| \\in
    \\left[\\sqrt{L_2^2 + L_3^2},\\; L_2 + L_3\\right] = [4.61, 6.5]\\ \\mathrm{m},

a thick spherical shell with a hollow inside. Joints 2 and 3 (each within :math:`\\pm\\pi/2`)
point link 2 anywhere in the upper hemisphere, and joint 1 turns the whole arm about z, so the
shell is cut from below: in the plane through the z axis (horizontal distance :math:`r` from the
axis, height :math:`h = z - L_1`), the lowest reachable points are those with link 2 horizontal
and link 3 bent down, :math:`(r, h) = (L_2 + L_3\\cos q_4, -L_3|\\sin q_4|)`, an arc of the circle
of radius :math:`L_3` about :math:`(L_2, 0)`. The reachable set is therefore

.. math::

    W = \\{\\,d_{\\min} \\le \\|(r, h)\\| \\le d_{\\max}\\,\\} \\cap
        \\left(\\{h \\ge 0\\} \\cup \\{\\|(r, h) - (L_2, 0)\\| \\le L_3\\}\\right),

a solid of revolution about the z axis. The distance from a point to it is a distance in the
point's own half-plane through the axis, to the nearest of the three arcs that bound :math:`W`.

Positions are metres in the world frame; point sets are ``(n, 3)`` rows.

>>> from ivrkit import workspace
>>> workspace.workspace_distance([[0.0, 0.0, 9.0], [0.0, 0.0, 10.0], [0.0, 0.0, 2.5]]).round(2)
array([0.  , 1.  , 4.61])
"""

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_points

_L1, _L2, _L3 = geometry.LINK_LENGTHS
#: Centre of the shell: joints 2 and 3, m.
SHELL_CENTRE = np.array([0.0, 0.0, _L1])
#: Inner and outer radius of the shell (q4 at its limit, and q4 = 0), m.
SHELL_RADII = (float(np.hypot(_L2, _L3)), float(_L2 + _L3))

# The three arcs bounding W in the (r, h) half-plane: (centre, radius, angle from, angle to).
_ARCS = (
    ((0.0, 0.0), SHELL_RADII[1], 0.0, np.pi / 2),                          # outer shell, top
    ((0.0, 0.0), SHELL_RADII[0], -np.arctan2(_L3, _L2), np.pi / 2),        # inner shell (hollow)
    ((_L2, 0.0), _L3, -np.pi / 2, 0.0),                                    # underside
)


def _to_plane(points):
    relative = points - SHELL_CENTRE
    r = np.hypot(relative[:, 0], relative[:, 1])
    return np.stack([r, relative[:, 2]], axis=1), relative


def _inside(plane):
    rho = np.hypot(plane[:, 0], plane[:, 1])
    in_shell = (rho >= SHELL_RADII[0]) & (rho <= SHELL_RADII[1])
    above = plane[:, 1] >= 0
    under_arc = np.hypot(plane[:, 0] - _L2, plane[:, 1]) <= _L3
    return in_shell & (above | under_arc)


def _nearest_on_arc(plane, centre, radius, start, stop):
    offset = plane - np.asarray(centre)
    angle = np.clip(np.arctan2(offset[:, 1], offset[:, 0]), start, stop)
    return np.asarray(centre) + radius * np.stack([np.cos(angle), np.sin(angle)], axis=1)


def _nearest_in_plane(plane):
    candidates = np.stack([_nearest_on_arc(plane, *arc) for arc in _ARCS], axis=1)
    distances = np.linalg.norm(candidates - plane[:, None, :], axis=2)
    best = candidates[np.arange(len(plane)), np.argmin(distances, axis=1)]
    inside = _inside(plane)
    best[inside] = plane[inside]
    return best


def nearest_reachable(points):
    """Return the reachable end-effector position nearest to each point.

    Parameters
    ----------
    points : (3,) or (n, 3) float, m

    Returns
    -------
    (3,) or (n, 3) float, m
        The point itself where it is reachable; otherwise the nearest point of the workspace
        :math:`W` (see the module docstring).

    Raises
    ------
    ValueError
        If ``points`` has the wrong shape or is not finite.

    >>> nearest_reachable([0.0, 0.0, 3.0]).round(3) + 0.0  # in the hollow: up onto the inner shell
    array([0.  , 0.  , 7.11])
    """
    rows, single = check_points("points", points)
    plane, relative = _to_plane(rows)
    nearest = _nearest_in_plane(plane)
    # Back to 3-D in the point's own half-plane (any half-plane for a point on the axis).
    with np.errstate(divide="ignore", invalid="ignore"):
        direction = np.where(plane[:, :1] > 0, relative[:, :2] / plane[:, :1], [[1.0, 0.0]])
    out = np.column_stack([nearest[:, 0:1] * direction, nearest[:, 1]]) + SHELL_CENTRE
    return out[0] if single else out


def workspace_distance(points):
    """Return each point's distance from the reachable workspace (0 inside it).

    .. math::

        w(p) = \\min_{x \\in W} \\|p - x\\|

    where :math:`W` is the set of end-effector positions the joint limits allow (see the module
    docstring). No controller can bring the end effector closer than :math:`w(p)` to a target
    at :math:`p`, so tracking errors are judged against it.

    Parameters
    ----------
    points : (3,) or (n, 3) float, m

    Returns
    -------
    float or (n,) float, m

    Raises
    ------
    ValueError
        If ``points`` has the wrong shape or is not finite.

    >>> round(workspace_distance([3.0, 0.0, 6.5]), 6)  # the target at t = 0 is reachable
    0.0
    """
    rows, single = check_points("points", points)
    plane, _ = _to_plane(rows)
    distance = np.linalg.norm(_nearest_in_plane(plane) - plane, axis=1)
    return float(distance[0]) if single else distance
