"""The closed loop's settings: :class:`ControlConfig`, checked when made, and :func:`configure`.

>>> ControlConfig(rate=5.0).rate, configure(None, {"kp": 1.0}, "follow_target").kp
(5.0, 1.0)
"""

import dataclasses
from dataclasses import dataclass

from ivrkit.checks import check_choice, check_int, check_number, check_q

#: Default keep-out distance (m) between the end effector's centre and the box's surface when
#: avoiding the box. The target passes 1.54 m from the box's surface, so a red sphere (r 0.3)
#: sitting on it would come within 1.24 m; kept out at 1.7 m it stays about 1.4 m clear.
KEEP_OUT = 1.7

#: Where the end effector is taken to be when vision misses it (:attr:`ControlConfig.fallback`).
FALLBACKS = ("fk", "hold")


@dataclass(frozen=True)
class ControlConfig:
    """The settings of the closed loop, each checked when the config is made.

    Every field is also a keyword of :func:`follow_target`, which builds a config from them.
    ``kp``, ``kd``, ``damping``, ``nullspace``, ``avoid_gain`` and ``avoid_softness`` are the
    settings of the reference controller (in the instructors' install, not the student kit); a
    controller of your own (``follow_target(..., controller=...)``) has its own.

    Attributes
    ----------
    kp : float, >= 0, 1/s
        Proportional gain :math:`K_p` on the position error.
    kd : float, >= 0
        Feed-forward gain :math:`K_d` on the target's estimated velocity (1 follows it exactly).
    damping : float, >= 0, m/rad
        :math:`k` of the damped pseudo-inverse (notebook 06's control law).
    rate : float, > 0, Hz
        Vision ticks per second (each renders both cameras).
    command_rate : float, >= rate, Hz
        How often the integrated joint angles are sent to the motors between ticks.
    velocity_window : int, >= 2
        Number of recent accepted estimates each track keeps: the target's are the tick's
        ``recent_target``, whose slope is the kit's :math:`\\dot x_d`, and both tracks'
        predictions are lines through them.
    gate : float, > 0, m
        An estimate further than this from its prediction is set aside; one further than half
        of it is used but kept off the track's line (:class:`ivrkit.loop.Track`).
    patience : int, >= 0
        Once more than this many estimates set aside since the last accepted one (and at least
        two) agree with each other as a moving object does, each within ``gate`` of the line
        through those before it, they replace the track; three that also lie within twice
        ``gate`` of its prediction replace it at once (:class:`ivrkit.loop.Track`).
    nullspace : bool
        Add the reference controller's null-space term that moves links 2 and 3 away from the
        box (notebook 07's secondary task; a controller of your own adds its own).
    avoid_gain : float, >= 0, rad/s per m
        :math:`k_0` of the null-space objective.
    avoid_softness : float, > 0, m
        :math:`\\sigma` of the null-space objective's smooth minimum.
    keep_out : float >= 0, or None, m
        If > 0, the end effector aims at the target pushed out to this distance from the box's
        surface (:func:`ivrkit.loop.keep_out`). The end effector is the part of the arm
        nearest the box and the one part the null space cannot move, so to keep the *whole*
        arm away it has to give way. ``None`` means :data:`KEEP_OUT` with ``nullspace=True``
        and 0 (follow the target itself) without; :attr:`goal_keep_out` is what is used.
    fallback : {"fk", "hold"}
        The end effector's estimate when vision does not find the red sphere (it hides inside
        the orange sphere whenever the arm tracks well): ``"fk"`` is FK of the commanded joint
        angles, ``"hold"`` keeps the last estimate.
    q_start : (4,) float, radians
        The joint angles the controller starts from (a new Sim's arm stands at zero).

    Raises
    ------
    ValueError, TypeError
        On a setting out of its range or of the wrong type, naming it.

    >>> ControlConfig(nullspace=True).goal_keep_out
    1.7
    >>> ControlConfig(kp=-1.0)
    Traceback (most recent call last):
    ...
    ValueError: kp must be >= 0, got -1.0
    """

    kp: float = 2.5
    kd: float = 1.0
    damping: float = 0.3
    rate: float = 10.0
    command_rate: float = 60.0
    velocity_window: int = 5
    gate: float = 0.2
    patience: int = 10
    nullspace: bool = False
    avoid_gain: float = 1.5
    avoid_softness: float = 0.3
    keep_out: float = None
    fallback: str = "fk"
    q_start: tuple = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("kp", "kd", "damping", "avoid_gain"):
            check_number(name, getattr(self, name), low=0)
        if self.keep_out is not None:
            check_number("keep_out", self.keep_out, low=0)
        check_number("rate", self.rate, low=0, low_open=True)
        check_number("command_rate", self.command_rate, low=self.rate)
        check_number("avoid_softness", self.avoid_softness, low=0, low_open=True)
        check_int("velocity_window", self.velocity_window, low=2)
        check_number("gate", self.gate, low=0, low_open=True)
        check_int("patience", self.patience, low=0)
        check_choice("fallback", self.fallback, FALLBACKS)
        if not isinstance(self.nullspace, bool):
            raise TypeError(f"nullspace must be True or False, got {self.nullspace!r}")
        q = check_q(self.q_start, name="q_start")
        object.__setattr__(self, "q_start", tuple(float(v) for v in q))

    @property
    def goal_keep_out(self):
        """The keep-out distance in force, m (``keep_out``, or its default when None)."""
        if self.keep_out is not None:
            return float(self.keep_out)
        return KEEP_OUT if self.nullspace else 0.0


def configure(config, settings, caller):
    """``config`` (or the defaults) with ``settings`` applied; unknown names are a TypeError.

    >>> configure(None, {"kp": 1.0}, "follow_target").kp
    1.0
    """
    names = [f.name for f in dataclasses.fields(ControlConfig)]
    unknown = sorted(set(settings) - set(names))
    if unknown:
        raise TypeError(f"{caller}() got an unexpected keyword {unknown[0]!r}; the settings are "
                        f"ControlConfig's fields: {', '.join(names)}")
    if config is None:
        return ControlConfig(**settings)
    if not isinstance(config, ControlConfig):
        raise TypeError(f"config must be a ControlConfig, got {type(config).__name__}")
    return dataclasses.replace(config, **settings)
