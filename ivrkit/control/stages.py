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
from dataclasses import dataclass

import numpy as np

from ivrkit import law, loop, vision
from ivrkit.checks import check_number
from ivrkit.loop import Tick, checked_velocity, observed_parts  # noqa: F401 (named here too)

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
class VisionStage(loop.Observer):
    """An ``observe`` stage made of three vision functions (see :func:`observe_with`): the
    student side's :class:`ivrkit.loop.Observer`, with the kit's vision for any not given."""

    locate_spheres: object = None
    locate_target: object = None
    locate_box: object = None

    def __post_init__(self):
        defaults = {"locate_spheres": vision.locate_spheres,
                    "locate_target": vision.locate_target, "locate_box": vision.locate_box}
        for name, default in defaults.items():
            if getattr(self, name) is None:
                object.__setattr__(self, name, default)
        super().__post_init__()


def describe_stage(stage):
    """Return a short text naming a stage: ``"your controller"`` or ``"the kit's observe"``.

    :func:`ivrkit.loop.describe_stage`, with the kit's controller (:func:`kit_controller`) named
    :func:`pinv_controller`.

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
    inner = stage
    while isinstance(inner, functools.partial):
        inner = inner.func
    return loop.describe_stage(pinv_controller if inner is _pinv_controller else stage)
