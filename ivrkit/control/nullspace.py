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

The box is an upright ``ivrkit.geometry.BOX_SIZE`` cuboid; its centre ``b`` comes from vision.
Positions in metres, world frame; angles in radians.

>>> qdot0 = avoidance_velocity([0.0, 0.3, 0.0, 0.0], [0.0, -3.0, 6.0])
>>> qdot0.shape
(4,)
"""

import numpy as np

from ivrkit.checks import check_array, check_number, check_q
from ivrkit.law import avoidance_gradient, link_samples
from ivrkit.loop import keep_out  # noqa: F401 (the loop's goal, named here too)


def link_points(q, *, per_link=4):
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

    >>> points, jacobians = link_points([0, 0, 0, 0], per_link=2)
    >>> points[:, 2]
    array([4.25, 6.  , 7.5 , 9.  ])
    """
    q = check_q(_one(q))
    if int(per_link) != per_link or per_link < 1:
        raise ValueError(f"per_link must be a positive integer, got {per_link!r}")
    return link_samples(q, int(per_link))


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
        Points per link (see :func:`link_points`).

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
    q = check_q(_one(q))
    centre = check_array("box", box, (3,))
    gain = check_number("gain", gain, low=0)
    softness = check_number("softness", softness, low=0, low_open=True)
    if int(per_link) != per_link or per_link < 1:
        raise ValueError(f"per_link must be a positive integer, got {per_link!r}")
    return avoidance_gradient(q, centre, gain, softness, int(per_link))


def _one(q):
    """``q`` as given, after insisting on one ``(4,)`` vector (not rows)."""
    shape = np.shape(q)
    if shape != (4,):
        raise ValueError(f"q must have shape (4,), got {shape}")
    return q
