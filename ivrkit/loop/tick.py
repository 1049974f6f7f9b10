"""What the controller is given at one tick (:class:`Tick`), and what it must give back
(:func:`checked_velocity`).

>>> Tick(q=[0, 0, 0, 0], end_effector=[0, 0, 9], target=[1, 0, 8]).goal
array([1., 0., 8.])
"""

from dataclasses import dataclass

import numpy as np

from ivrkit.checks import check_array, check_number, check_q


def _frozen(array):
    array = np.array(array, dtype=float)  # a copy: a controller cannot change the loop's state
    array.setflags(write=False)
    return array


@dataclass(frozen=True, repr=False)
class Tick:
    """What the controller knows at one tick of the loop (all estimates, never the truth).

    Attributes
    ----------
    q : (4,) float, radians
        The joint angles the loop commanded last (vision does not see joint 1; these are
        what the motors are driving towards).
    end_effector : (3,) float, m
        Where the end effector is taken to be: vision's red sphere, or FK of ``q`` where
        vision missed it (``ControlConfig.fallback``).
    target : (3,) float, m
        Where the orange sphere is taken to be (vision's estimate, filtered).
    t : float, s
        Simulated time of this tick.
    dt : float, s
        Time until the next tick (``1 / rate``): the joint velocity returned now is held that
        long.
    goal : (3,) float, m
        Where the end effector should go: ``target``, or ``target`` pushed out to the loop's
        ``keep_out`` distance from the box (:func:`ivrkit.loop.keep_out`). Defaults to
        ``target``.
    box : (3,) float or None, m
        Where the box is taken to be; None until vision has seen it.
    recent_t : (k,) float, s
        Times of the target's last ``k >= 1`` estimates on its track's line, oldest first (the
        last is ``t`` unless this tick's estimate was set aside or kept off the line, see
        :class:`ivrkit.loop.Track`). Defaults to ``[t]``.
    recent_target : (k, 3) float, m
        Those estimates; ``recent_target[-1]`` is ``target`` when it joined the line. Defaults
        to ``[target]``.

    All arrays are read-only copies. Build one yourself to try a controller:

    >>> tick = Tick(q=[0, 0, 0, 0], end_effector=[0, 0, 9], target=[1, 0, 8])
    >>> tick
    Tick(t=0.00 s, q=[0. 0. 0. 0.], end_effector=[0. 0. 9.], target=[1. 0. 8.], box=None, 1 recent)
    >>> tick.goal, tick.recent_target.shape
    (array([1., 0., 8.]), (1, 3))

    Raises
    ------
    ValueError, TypeError
        On wrong shapes, non-finite values or joints outside their limits, naming the field.
    """

    q: np.ndarray
    end_effector: np.ndarray
    target: np.ndarray
    t: float = 0.0
    dt: float = 0.1
    goal: np.ndarray = None
    box: np.ndarray = None
    recent_t: np.ndarray = None
    recent_target: np.ndarray = None

    def __post_init__(self):
        t = check_number("t", self.t)
        fields = {
            "q": check_q(self.q),
            "end_effector": check_array("end_effector", self.end_effector, (3,)),
            "target": check_array("target", self.target, (3,)),
            "t": t,
            "dt": check_number("dt", self.dt, low=0, low_open=True),
        }
        fields["goal"] = (fields["target"] if self.goal is None
                          else check_array("goal", self.goal, (3,)))
        fields["box"] = None if self.box is None else check_array("box", self.box, (3,))
        recent_t = [t] if self.recent_t is None else self.recent_t
        fields["recent_t"] = check_array("recent_t", recent_t, (None,))
        if len(fields["recent_t"]) == 0:
            raise ValueError("recent_t must hold at least one time, got none")
        recent = fields["target"][None] if self.recent_target is None else self.recent_target
        fields["recent_target"] = check_array("recent_target", recent,
                                              (len(fields["recent_t"]), 3))
        for name, value in fields.items():
            object.__setattr__(self, name, value if np.isscalar(value) or value is None
                               else _frozen(value))

    def __repr__(self):
        def text(v):
            return "None" if v is None else np.array2string(v, precision=3, suppress_small=True)
        return (f"Tick(t={self.t:.2f} s, q={text(self.q)}, end_effector={text(self.end_effector)}, "
                f"target={text(self.target)}, box={text(self.box)}, {len(self.recent_t)} recent)")


def checked_velocity(qdot, controller, tick, index):
    """``qdot`` as a finite ``(4,)`` float array, or an error naming the controller and tick.

    >>> checked_velocity([0, 0, 0], "your controller", Tick(q=np.zeros(4), end_effector=[0, 0, 9],
    ...                  target=[0, 0, 9]), 7)
    Traceback (most recent call last):
    ...
    ValueError: your controller returned shape (3,) at tick 7 (t = 0.00 s); it must return the joint velocity, shape (4,), rad/s
    """
    where = f"{controller} returned"
    when = f"at tick {index} (t = {tick.t:.2f} s)"
    if qdot is None:
        raise ValueError(f"{where} None {when}; it must return the joint velocity, shape (4,), "
                         f"rad/s (a missing return?)")
    try:
        array = np.asarray(qdot, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{where} a value of type {type(qdot).__name__} {when}; it must return the joint "
                        f"velocity, an array of 4 numbers, rad/s") from None
    if array.shape != (4,):
        raise ValueError(f"{where} shape {array.shape} {when}; it must return the joint "
                         f"velocity, shape (4,), rad/s")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{where} {array} {when}; the joint velocity must be finite (a "
                         f"singular matrix inverted without damping?)")
    return array
