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
prediction. An estimate nearer to where the *other* orange object is predicted is that object
and is never accepted. After ``patience`` rejections in a row the next estimate is accepted
if it is not the other object, so a track that went wrong recovers. The same slope :math:`v` is the target velocity
:math:`\\dot x_d` of the control law.

The end effector has a better prediction than its history: forward kinematics of the joint
angles the controller commanded. With ``fallback="fk"`` vision's red sphere is used when it
agrees with that within the gate, and ``FK(q)`` where vision does not find it or disagrees. With
``fallback="hold"`` (nothing but vision) every red sphere vision finds is used, and the last
estimate is held where it finds none.

Positions in metres (world frame), times in simulated seconds.

>>> slope(np.array([0.0, 0.1, 0.2]), np.array([[0.0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]]))
array([1., 0., 0.])
"""

from dataclasses import dataclass, field

import numpy as np

from ivrkit import kinematics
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


@dataclass
class _Track:
    """Accepted estimates of one moving object (the loop's own bookkeeping)."""

    window: int
    gate: float
    patience: int
    times: list = field(default_factory=list)
    points: list = field(default_factory=list)
    misses: int = 0

    def velocity(self):
        if len(self.times) < 2:
            return np.zeros(3)
        return fitted_velocity(np.array(self.times), np.array(self.points))

    def predict(self, t):
        if not self.times:
            return None
        times, points = np.array(self.times), np.array(self.points)
        return points.mean(axis=0) + self.velocity() * (t - times.mean())

    def update(self, t, estimate, rival=None):
        """Take a new estimate (or None); return the position to use now (or None).

        ``rival`` is where the *other* orange object is predicted: an estimate nearer to it
        than to this track's own prediction is that object, taken for this one, and never
        accepted.
        """
        predicted = self.predict(t)
        mistaken = (estimate is not None and predicted is not None and rival is not None
                    and np.linalg.norm(estimate - rival) < np.linalg.norm(estimate - predicted))
        accept = estimate is not None and not mistaken and (
            predicted is None or np.linalg.norm(estimate - predicted) <= self.gate
            or self.misses >= self.patience)
        if not accept:
            self.misses += 1
            return predicted
        self.misses = 0
        self.times.append(t)
        self.points.append(np.asarray(estimate, dtype=float))
        del self.times[:-self.window], self.points[:-self.window]
        return self.points[-1]


def _new_tracks(config):
    return {name: _Track(config.velocity_window, config.gate, config.patience)
            for name in ("target", "box")}


def _filter(t, observed, tracks, q, config, previous_end_effector):
    """Gate one tick's estimates: ``(end_effector, target, box, seen)``.

    ``observed`` is what the observe stage saw, ``(end_effector, target, box)``, each ``(3,)``
    or None; ``q`` is the commanded joint vector ``(4,)``; ``seen`` says whether the end
    effector's estimate is vision's.
    """
    red, seen_target, seen_box = observed
    target_rival, box_rival = tracks["box"].predict(t), tracks["target"].predict(t)
    target = tracks["target"].update(t, _array(seen_target), rival=target_rival)
    box = tracks["box"].update(t, _array(seen_box), rival=box_rival)
    model = kinematics.forward_kinematics(q, check=False)
    seen = red is not None and (config.fallback == "hold"
                                or np.linalg.norm(np.asarray(red) - model) <= config.gate)
    if seen:
        end_effector = np.asarray(red, dtype=float)
    elif config.fallback == "fk":
        end_effector = model
    else:
        end_effector = previous_end_effector
    return end_effector, target, box, seen


def _array(value):
    return None if value is None else np.asarray(value, dtype=float)
