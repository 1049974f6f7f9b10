"""What the controller knows: vision's end effector, target and box, filtered tick by tick.

Vision is good but not perfect, and a controller that trusts every estimate inherits its worst
moments: when the arm covers the orange sphere, template matching can take the box for the
sphere for a tick, and the red sphere vanishes inside the orange one (radius 0.3 inside 0.4)
whenever the arm tracks well. So each moving object keeps a short history of accepted estimates,
and a new estimate is *gated*: it is accepted if it lies within ``gate`` metres of where the
history predicts the object to be,

.. math::

    \\hat x(t) = \\bar x + v\\,(t - \\bar t), \\qquad
    v = \\frac{\\sum_i (t_i - \\bar t)(x_i - \\bar x)}{\\sum_i (t_i - \\bar t)^2},

(the least-squares line through the last few estimates), and otherwise replaced by the
prediction. An accepted estimate joins the line only within half the gate (or when the line has
had none for longer than it spans), so that one or two at the gate's edge do not turn it. An
estimate nearer to where the *other* orange object is predicted is that object and is never
accepted. The estimates rejected since the last accepted one form a track of their own, started
again by any that is not within the gate of that track's line; once it holds more than
``patience`` of them (or three near misses, within twice the gate) it replaces the old one, line
and velocity. So a track that went wrong recovers on estimates that move together, while a
stray, or the jumps vision makes while the arm crosses the sphere, never becomes the track. The
same slope :math:`v` is the target velocity :math:`\\dot x_d` of the control law.

The end effector has a better prediction than its history: forward kinematics of the joint
angles the controller commanded. With ``fallback="fk"`` vision's red sphere is used when it
agrees with that within the gate, and ``FK(q)`` where vision does not find it or disagrees. With
``fallback="hold"`` (nothing but vision) every red sphere vision finds is used, and the last
estimate is held where it finds none.

Positions in metres (world frame), times in simulated seconds.

>>> slope(np.array([0.0, 0.1, 0.2]), np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]))
array([1., 0., 0.])
"""

import numpy as np

from ivrkit import loop
from ivrkit.checks import check_array
from ivrkit.law import fitted_velocity


def slope(times, points):
    """Return the least-squares velocity of ``points`` over ``times``.

    .. math::

        v = \\frac{\\sum_i (t_i - \\bar t)(x_i - \\bar x)}{\\sum_i (t_i - \\bar t)^2}

    Parameters
    ----------
    times : (k,) float, seconds
    points : (k, 3) float, m

    Returns
    -------
    (3,) float, m/s
        Zero for fewer than two distinct times.

    Raises
    ------
    ValueError
        On wrong shapes or values that are not finite.

    >>> slope([0.0, 1.0], [[0.0, 0.0, 0.0], [1.0, 2.0, 3.0]])
    array([1., 2., 3.])
    """
    times = check_array("times", times, (None,))
    points = check_array("points", points, (len(times), 3))
    return fitted_velocity(times, points)


class _Track(loop.Track):
    """The loop's track (:class:`ivrkit.loop.Track`), predicting along :func:`slope`'s line."""

    def velocity(self):
        if len(self.times) < 2:
            return np.zeros(3)
        return fitted_velocity(np.array(self.times), np.array(self.points))
