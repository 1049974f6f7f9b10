"""The loop's filter: each moving object's track of accepted estimates (:class:`Track`), and the
gate that sets an estimate aside when it is too far from its prediction.

The end effector's prediction is the forward kinematics of the commanded joint angles, so a
wrong FK sets vision's end effector aside and puts itself in its place.

>>> track = Track(window=3, gate=0.5, patience=2)
>>> track.update(0.0, np.array([1.0, 0.0, 0.0])).tolist()
[1.0, 0.0, 0.0]
"""

from dataclasses import dataclass, field

import numpy as np

#: Near misses in a row (set aside, but within twice the gate, and agreeing with each other)
#: after which they replace the track without waiting for ``patience``: the line has drifted.
NEAR_MISSES = 3


@dataclass
class Track:
    """Accepted estimates of one moving object (the loop's own bookkeeping).

    Its prediction is a line through the last ``window`` accepted estimates, with
    :meth:`velocity` the line's slope: here the span's mean velocity (last minus first over the
    time between them); the reference loop (instructors' install) puts its own in.

    An estimate within ``gate`` of the prediction is accepted: it is where the object is now.
    It joins the line only if it is within half the gate, or if the line is predicting further
    ahead than it is long (nothing has joined it for a while), so that one or two estimates at
    the gate's edge (vision a little wrong while the arm crosses the sphere) do not turn the
    line's velocity and carry the prediction off.

    An estimate further than ``gate`` from the prediction is set aside. The estimates set aside
    since the last accepted one are a track of their own (:attr:`challenger`), started again by
    any that is further than ``gate`` from its line; once it holds more than ``patience`` of
    them (and at least two), or its last :data:`NEAR_MISSES` were all near misses (within twice
    the gate of this track's prediction: the line has drifted), it replaces this track. So a
    track that went wrong recovers on estimates that agree with each other as a moving object
    does, line and velocity included, while a stray, or the jumps of an arm across the target,
    never becomes the track.

    >>> track = Track(window=5, gate=0.5, patience=3)
    >>> for t in (0.0, 0.1, 0.2):
    ...     _ = track.update(t, np.array([t, 0.0, 0.0]))
    >>> track.predict(0.3).round(6).tolist(), track.update(0.3, np.array([2.0, 0.0, 0.0])).tolist()
    ([0.3, 0.0, 0.0], [0.3, 0.0, 0.0])
    >>> len(track.challenger.times)   # the estimate set aside, kept as a track of its own
    1
    """

    window: int
    gate: float
    patience: int
    times: list = field(default_factory=list)
    points: list = field(default_factory=list)
    #: The estimates set aside since the last accepted one that agree with each other, as a
    #: track of the same kind (its last ``window``), or None.
    challenger: "Track" = None
    #: How many estimates :attr:`challenger` has taken, and how many of the last of them in a
    #: row were near misses (within twice ``gate`` of this track's prediction).
    challenges: int = 0
    near_misses: int = 0

    def velocity(self):
        if len(self.times) < 2:
            return np.zeros(3)
        span = self.times[-1] - self.times[0]
        if span <= 0:
            return np.zeros(3)
        return (self.points[-1] - self.points[0]) / span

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
        if estimate is None:
            return predicted
        estimate = np.asarray(estimate, dtype=float)
        if (predicted is not None and rival is not None
                and np.linalg.norm(estimate - rival) < np.linalg.norm(estimate - predicted)):
            return predicted  # the other object
        off = None if predicted is None else np.linalg.norm(estimate - predicted)
        if off is None or off <= self.gate:
            self._drop_challenger()
            if off is None or off <= self.gate / 2 or self._stale(t):
                self._append(t, estimate)
            return estimate
        self._challenge(t, estimate, near=off <= 2 * self.gate)
        if self.challenges > max(self.patience, 1) or self.near_misses >= NEAR_MISSES:
            # The estimates set aside agree with each other: they are the object, and this
            # track's line went wrong. Take theirs, with its velocity.
            self.times, self.points = self.challenger.times, self.challenger.points
            self._drop_challenger()
            return estimate
        return predicted

    def _stale(self, t):
        """Whether the line is predicting further ahead than it is long."""
        return t - self.times[-1] > self.times[-1] - self.times[0]

    def _append(self, t, estimate):
        self.times.append(t)
        self.points.append(estimate)
        del self.times[:-self.window], self.points[:-self.window]

    def _drop_challenger(self):
        self.challenger, self.challenges, self.near_misses = None, 0, 0

    def _challenge(self, t, estimate, near):
        """Add an estimate set aside to :attr:`challenger`, or start it again from it."""
        expected = None if self.challenger is None else self.challenger.predict(t)
        if expected is None or np.linalg.norm(estimate - expected) > self.gate:
            self._drop_challenger()
            self.challenger = type(self)(self.window, self.gate, self.patience)
        self.challenger._append(t, estimate)
        self.challenges += 1
        self.near_misses = self.near_misses + 1 if near else 0


def _new_tracks(config, track=Track):
    return {name: track(config.velocity_window, config.gate, config.patience)
            for name in ("target", "box")}


def _filter(t, observed, tracks, model, config, previous_end_effector):
    """Gate one tick's estimates: ``(end_effector, target, box, seen)``.

    ``observed`` is what the observe stage saw, ``(end_effector, target, box)``, each ``(3,)``
    or None; ``model`` is the end effector's forward kinematics at the commanded joints
    ``(3,)``; ``seen`` says whether the end effector's estimate is vision's.
    """
    red, seen_target, seen_box = observed
    target_rival, box_rival = tracks["box"].predict(t), tracks["target"].predict(t)
    target = tracks["target"].update(t, _array(seen_target), rival=target_rival)
    box = tracks["box"].update(t, _array(seen_box), rival=box_rival)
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
    """``value`` as a float array, or None."""
    if value is None:
        return None
    return np.array(value, dtype=float)
