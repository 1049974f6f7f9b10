"""The closed loop's pluggable stages: what vision sees, and what the arm does about it.

:func:`ivrkit.control.follow_target` runs two stages at every tick, and either can be yours:

``observe(images, cameras)``
    What vision makes of the two images: an object with attributes (or a dict with keys)
    ``end_effector``, ``target`` and ``box``, each a ``(3,)`` position in metres or None where
    it was not seen. The default is :func:`ivrkit.vision.observe`; :func:`observe_with` builds
    one from your own ``locate_spheres`` / ``locate_target``. Whatever it returns goes through
    the loop's filter (:mod:`ivrkit.control.estimates`) before the controller sees it.
``controller(tick)``
    The joint velocity for one tick: a :class:`Tick` (numpy arrays with names) in, a ``(4,)``
    array in rad/s out. The default is :func:`pinv_controller`, the kit's damped
    pseudo-inverse law. A controller that needs memory between ticks can be a closure or an
    object with ``__call__``; the tick already carries the target's recent estimates
    (``recent_t``, ``recent_target``) to take its velocity from.

:func:`describe_stage` names a stage for figure titles (``"your controller"``, ``"the kit's
pinv_controller"``); a :class:`ivrkit.coursework.Stage` says itself which it is.

>>> tick = Tick(q=[0.0, 0.3, -0.2, 0.5], end_effector=[0.0, -1.0, 8.0], target=[0.5, -1.0, 8.0])
>>> pinv_controller(tick).shape
(4,)
>>> describe_stage(pinv_controller)
"the kit's pinv_controller"
"""

import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ivrkit import law, vision
from ivrkit.checks import check_array, check_number, check_q

#: The parts an observation must name, each a (3,) position or None.
OBSERVED = ("end_effector", "target", "box")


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
        ``keep_out`` distance from the box (:func:`ivrkit.control.keep_out`). Defaults to
        ``target``.
    box : (3,) float or None, m
        Where the box is taken to be; None until vision has seen it.
    recent_t : (k,) float, s
        Times of the target's last ``k >= 1`` accepted estimates, oldest first (the last is
        ``t`` unless this tick's estimate was set aside). Defaults to ``[t]``.
    recent_target : (k, 3) float, m
        Those estimates; ``recent_target[-1]`` is ``target`` when it was accepted. Defaults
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


def pinv_controller(tick, *, kp=2.5, kd=1.0, damping=0.3, nullspace=False, avoid_gain=1.5,
                    avoid_softness=0.3):
    """The kit's controller: the damped pseudo-inverse law, one tick at a time.

    .. math::

        \\dot q = J^*(q)\\,\\left(K_d\\,\\dot x_d + K_p\\,(x_g - x_e)\\right)
                  \\;[\\,+\\,(I - J^* J)\\,\\dot q_0\\,]

    with :math:`x_g` the tick's ``goal``, :math:`x_e` its ``end_effector``, :math:`\\dot x_d`
    the least-squares slope of its ``recent_target`` (:func:`ivrkit.control.slope`) and
    :math:`\\dot q_0` :func:`ivrkit.control.avoidance_velocity` when ``nullspace`` is on and the
    box has been seen. Joints at a limit are locked as in :func:`ivrkit.control.joint_velocity`.
    The defaults are :class:`ivrkit.control.ControlConfig`'s.

    Parameters
    ----------
    tick : Tick
    kp : float, >= 0, 1/s
    kd : float, >= 0
    damping : float, >= 0, m/rad
    nullspace : bool
    avoid_gain : float, >= 0, rad/s per m
    avoid_softness : float, > 0, m

    Returns
    -------
    (4,) float, rad/s

    Raises
    ------
    TypeError
        If ``tick`` is not a :class:`Tick`.

    >>> tick = Tick(q=[0.0, 0.0, 0.5, 0.5], end_effector=[4.4, 0.0, 6.8],
    ...             target=[4.4, 0.1, 6.8])
    >>> qdot = pinv_controller(tick, kp=1.0, damping=0.0)
    >>> from ivrkit import kinematics
    >>> (kinematics.jacobian(tick.q) @ qdot).round(6) + 0.0   # the end effector moves +y
    array([0. , 0.1, 0. ])
    """
    if not isinstance(tick, Tick):
        raise TypeError(f"tick must be an ivrkit.control.Tick, got {type(tick).__name__}")
    kp, kd, damping, avoid_gain = (check_number(n, x, low=0) for n, x in (
        ("kp", kp), ("kd", kd), ("damping", damping), ("avoid_gain", avoid_gain)))
    avoid_softness = check_number("avoid_softness", avoid_softness, low=0, low_open=True)
    return _pinv_controller(tick, kp, kd, damping, bool(nullspace), avoid_gain, avoid_softness)


def _pinv_controller(tick, kp, kd, damping, use_nullspace, avoid_gain, avoid_softness):
    velocity = law.fitted_velocity(tick.recent_t, tick.recent_target)
    qdot0 = None
    if use_nullspace and tick.box is not None:
        qdot0 = law.avoidance_gradient(tick.q, tick.box, avoid_gain, avoid_softness,
                                       per_link=4)
    task = kd * velocity + kp * (tick.goal - tick.end_effector)
    return law.task_joint_velocity(tick.q, task, damping, qdot0)


def tracking_controller(tick, *, kp=2.5, kd=1.0, damping=0.3):
    """The closed-loop law alone, without a null-space term: notebook 06's controller.

    The same as :func:`pinv_controller` with ``nullspace=False``; the kit's stand-in where a
    later notebook builds on the student's 06 controller and it is not finished.

    Parameters
    ----------
    tick : Tick
    kp, kd, damping : float
        As in :func:`pinv_controller`.

    Returns
    -------
    (4,) float, rad/s

    Raises
    ------
    TypeError
        If ``tick`` is not a :class:`Tick`.

    >>> tick = Tick(q=[0.0, 0.0, 0.5, 0.5], end_effector=[4.4, 0.0, 6.8],
    ...             target=[4.4, 0.1, 6.8], box=[4.4, -1.0, 5.0])
    >>> bool(np.allclose(tracking_controller(tick), pinv_controller(tick)))
    True
    """
    if not isinstance(tick, Tick):
        raise TypeError(f"tick must be an ivrkit.control.Tick, got {type(tick).__name__}")
    kp, kd, damping = (check_number(n, x, low=0) for n, x in
                       (("kp", kp), ("kd", kd), ("damping", damping)))
    # The private core, not pinv_controller: 07 lists pinv_controller as its own answer, and
    # this stand-in for 06 must not reach it.
    return _pinv_controller(tick, kp, kd, damping, False, 1.0, 1.0)


def kit_controller(config):
    """Return :func:`pinv_controller` with the gains of ``config`` (the loop's default stage).

    Parameters
    ----------
    config : ivrkit.control.ControlConfig

    Returns
    -------
    callable ``controller(tick) -> (4,)``

    >>> from ivrkit.control import ControlConfig
    >>> describe_stage(kit_controller(ControlConfig(kp=1.0)))
    "the kit's pinv_controller"
    """
    return functools.partial(_pinv_controller, kp=config.kp, kd=config.kd,
                             damping=config.damping, use_nullspace=config.nullspace,
                             avoid_gain=config.avoid_gain, avoid_softness=config.avoid_softness)


def observe_with(locate_spheres=None, locate_target=None, locate_box=None):
    """Return an ``observe`` stage built from separate vision functions (yours or the kit's).

    Parameters
    ----------
    locate_spheres : callable ``(images, cameras) -> {colour: (3,) or None}``, optional
        Its ``"red"`` is the end effector. Default :func:`ivrkit.vision.locate_spheres`.
    locate_target : callable ``(images, cameras) -> (3,) or None``, optional
        Default :func:`ivrkit.vision.locate_target`.
    locate_box : callable ``(images, cameras) -> (3,) or None``, optional
        Default :func:`ivrkit.vision.locate_box`.

    Returns
    -------
    VisionStage
        Calling it runs the three on the tick's images and returns a dict with
        ``end_effector``, ``target`` and ``box``; its ``label`` says whose each one is.

    Raises
    ------
    TypeError
        If one of them is given but not callable.

    >>> stage = observe_with(locate_target=vision.locate_target)
    >>> stage.label
    "the kit's locate_spheres, the kit's locate_target, the kit's locate_box"
    """
    return VisionStage(locate_spheres, locate_target, locate_box)


@dataclass(frozen=True)
class VisionStage:
    """An ``observe`` stage made of three vision functions (see :func:`observe_with`)."""

    locate_spheres: object = None
    locate_target: object = None
    locate_box: object = None

    def __post_init__(self):
        defaults = {"locate_spheres": vision.locate_spheres,
                    "locate_target": vision.locate_target, "locate_box": vision.locate_box}
        for name, default in defaults.items():
            value = getattr(self, name)
            if value is None:
                object.__setattr__(self, name, default)
            elif not callable(value):
                raise TypeError(f"{name} must be callable, got {type(value).__name__}")

    def __call__(self, images, cameras):
        spheres = self.locate_spheres(images, cameras)
        if not isinstance(spheres, Mapping) or "red" not in spheres:
            raise TypeError(f"locate_spheres ({describe_stage(self.locate_spheres)}) must "
                            f"return a dict with a 'red' entry, got {type(spheres).__name__}")
        return {"end_effector": spheres["red"], "target": self.locate_target(images, cameras),
                "box": self.locate_box(images, cameras)}

    @property
    def label(self):
        """Whose each function is, for a figure's title."""
        return ", ".join(describe_stage(f) for f in
                         (self.locate_spheres, self.locate_target, self.locate_box))


def describe_stage(stage):
    """Return a short text naming a stage: ``"your controller"`` or ``"the kit's observe"``.

    A :class:`ivrkit.coursework.Stage` is yours or the kit's reference, as it says (its
    ``label`` also gives the reason, for a longer note); a stage with a ``label`` of its own
    (:class:`VisionStage`) gives that; a :func:`functools.partial` is named after its function;
    a function of ivrkit is the kit's, any other is yours.

    Parameters
    ----------
    stage : callable

    Returns
    -------
    str

    >>> def controller(tick):
    ...     return np.zeros(4)
    >>> describe_stage(controller), describe_stage(functools.partial(pinv_controller, kp=1.0))
    ('your controller', "the kit's pinv_controller")
    """
    mine, function = getattr(stage, "mine", None), getattr(stage, "function", None)
    if isinstance(mine, bool) and callable(function):  # a coursework Stage: short, no reason
        return f"your {stage.name}" if mine else describe_stage(function)
    label = getattr(stage, "label", None)
    if isinstance(label, str):
        return label
    while isinstance(stage, functools.partial):
        stage = stage.func
    if stage is _pinv_controller:
        stage = pinv_controller
    name = getattr(stage, "__name__", None) or type(stage).__name__
    name = "lambda" if name == "<lambda>" else name
    return f"the kit's {name}" if _in_kit(stage) else f"your {name}"


_KIT_FOLDER = Path(__file__).resolve().parents[1]


def _in_kit(stage):
    """Whether ``stage`` is written in ivrkit's own files (a doctest or notebook is not)."""
    code = getattr(stage, "__code__", None)
    if code is not None:
        where = code.co_filename
    else:
        module = sys.modules.get(getattr(type(stage), "__module__", ""), None)
        where = getattr(module, "__file__", None) or ""
    if not where or where.startswith("<"):
        return False
    try:
        return Path(where).resolve().is_relative_to(_KIT_FOLDER)
    except (OSError, ValueError):
        return False


def observed_parts(observation, where):
    """``(end_effector, target, box)`` from what an ``observe`` stage returned, each checked.

    ``where`` names the stage and the tick in error messages.

    >>> observed_parts({"end_effector": [0, 0, 9], "target": None, "box": None}, "tick 0")
    (array([0., 0., 9.]), None, None)
    >>> observed_parts({"target": None}, "observe at tick 3")
    Traceback (most recent call last):
    ...
    TypeError: observe at tick 3 returned no 'end_effector' (got dict); return an object with attributes, or a dict with keys, 'end_effector', 'target' and 'box'
    """
    parts = []
    for name in OBSERVED:
        if isinstance(observation, Mapping):
            value = observation.get(name, _MISSING)
        else:
            value = getattr(observation, name, _MISSING)
        if value is _MISSING:
            raise TypeError(f"{where} returned no {name!r} (got {type(observation).__name__}); "
                            f"return an object with attributes, or a dict with keys, "
                            f"'end_effector', 'target' and 'box'")
        parts.append(None if value is None else check_array(f"{where}: {name}", value, (3,)))
    return tuple(parts)


_MISSING = object()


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
