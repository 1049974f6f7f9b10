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

@dataclass
class Track:
    """Accepted estimates of one moving object (the loop's own bookkeeping).

    Its prediction is a line through the accepted estimates, with :meth:`velocity` the line's
    slope: here the span's mean velocity (last minus first over the time between them); the
    reference loop (instructors' install) puts its own in. An estimate further than
    ``gate`` from the prediction is set aside; after ``patience`` in a row, one that agrees
    with the estimate set aside just before it (within ``gate``: two looks at the same thing)
    starts the track again from itself, so a track that went wrong recovers, and a single
    stray estimate (the arm across the target) never becomes the track.

    >>> track = Track(window=5, gate=0.5, patience=3)
    >>> for t in (0.0, 0.1, 0.2):
    ...     _ = track.update(t, np.array([t, 0.0, 0.0]))
    >>> track.predict(0.3).round(6).tolist(), track.update(0.3, np.array([2.0, 0.0, 0.0])).tolist()
    ([0.3, 0.0, 0.0], [0.3, 0.0, 0.0])
    """

    window: int
    gate: float
    patience: int
    times: list = field(default_factory=list)
    points: list = field(default_factory=list)
    misses: int = 0
    #: The last estimate set aside, ``(3,)``, or None.
    aside: np.ndarray = None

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
        mistaken = (estimate is not None and predicted is not None and rival is not None
                    and np.linalg.norm(estimate - rival) < np.linalg.norm(estimate - predicted))
        near = estimate is not None and (
            predicted is None or np.linalg.norm(estimate - predicted) <= self.gate)
        confirmed = (estimate is not None and self.misses >= self.patience
                     and self.aside is not None
                     and np.linalg.norm(estimate - self.aside) <= self.gate)
        if mistaken or not (near or confirmed):
            self.misses += 1
            self.aside = None if estimate is None or mistaken else np.asarray(estimate, float)
            return predicted
        if not near:  # confirmed: the old history is what went wrong, start again here
            self.times, self.points = [], []
        self.misses, self.aside = 0, None
        self.times.append(t)
        self.points.append(np.asarray(estimate, dtype=float))
        del self.times[:-self.window], self.points[:-self.window]
        return self.points[-1]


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
