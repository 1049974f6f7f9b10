"""The closed loop itself: :func:`run_loop` with every stage given, :func:`follow_target` with
yours (the simulator standing in for any not given).
"""

import dataclasses
import inspect

import numpy as np

from ivrkit import geometry, standins
from ivrkit.checks import check_number
from ivrkit.clearance import arm_clearance
from ivrkit.loop.config import ControlConfig, configure
from ivrkit.loop.goal import _keep_out
from ivrkit.loop.observe import check_stages, describe_stage, observed_parts
from ivrkit.loop.run import Run
from ivrkit.loop.tick import Tick, checked_velocity
from ivrkit.loop.tracks import Track, _filter, _new_tracks
from ivrkit.progress import progress_bar

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)


def follow_target_signature():
    """follow_target's signature with ControlConfig's fields spelled out, for help() and Tab.

    >>> list(follow_target_signature().parameters)[:4]
    ['sim', 'seconds', 'observe', 'controller']
    """
    parameters = [inspect.Parameter("sim", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("seconds", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("observe", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("controller", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("forward_kinematics", inspect.Parameter.KEYWORD_ONLY,
                                    default=None),
                  inspect.Parameter("config", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("progress", inspect.Parameter.KEYWORD_ONLY, default=True)]
    parameters += [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default)
                   for f in dataclasses.fields(ControlConfig)]
    return inspect.Signature(parameters)


def run_loop(sim, seconds, config, *, sense, controller, labels, forward_kinematics,
             track=Track, progress=True):
    """Run the closed loop with every stage given; what :func:`follow_target` and the reference
    loop (instructors' install) both run.

    Parameters
    ----------
    sim : ivrkit.Sim
    seconds : float, > 0
    config : ControlConfig
    sense : callable ``(sim) -> observation``
        One tick's observation (usually ``observe(sim.render(), sim.cameras)``).
    controller : callable ``(Tick) -> (4,)``
    labels : dict str -> str
        ``{"observe": ..., "controller": ..., "forward_kinematics": ...}``: who runs each stage
        (:attr:`Run.stages`).
    forward_kinematics : callable ``(4,) -> (3,)``
        The end effector of commanded joint angles: the end effector's prediction.
    track : type
        The tracks' class (:class:`Track` or one predicting with a velocity of its own).
    progress : bool

    Returns
    -------
    Run

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     run = run_loop(sim, 0.2, ControlConfig(), sense=lambda s: s.truth(),
    ...                    controller=lambda tick: np.zeros(4),
    ...                    labels={"observe": "truth", "controller": "still", "forward_kinematics": "pybullet"},
    ...                    forward_kinematics=standins.end_effector, progress=False)
    >>> run.q.shape, run.stages["controller"]
    ((2, 4), 'still')
    """
    ticks = max(1, round(seconds * config.rate))
    substeps = max(1, round(config.command_rate / config.rate))
    dt = 1.0 / config.rate
    q = np.array(config.q_start)
    sim.command(q)
    tracks = _new_tracks(config, track)
    x_e = np.asarray(forward_kinematics(q), dtype=float)
    keep = config.goal_keep_out
    rows = []
    for index in progress_bar(range(ticks), enabled=progress, description="follow_target"):
        t = sim.t
        seen_parts = observed_parts(sense(sim), f"observe ({labels['observe']}) at tick {index}")
        model = np.asarray(forward_kinematics(q), dtype=float)
        x_e, x_t, box, seen = _filter(t, seen_parts, tracks, model, config, x_e)
        truth = sim.truth()
        rows.append((t, q.copy(), truth.end_effector, x_e, truth.target,
                     np.full(3, np.nan) if x_t is None else x_t, truth.box,
                     np.full(3, np.nan) if box is None else box,
                     np.array([truth.spheres[name] for name in geometry.SPHERE_COLOURS]),
                     truth.joints, seen))
        if x_t is None:  # nothing to follow yet: hold still
            qdot = np.zeros(4)
        else:
            goal = x_t if keep == 0 or box is None else _keep_out(x_t, box, keep)
            track = tracks["target"]
            tick = Tick(q=q, end_effector=x_e, target=x_t, t=t, dt=dt, goal=goal, box=box,
                        recent_t=track.times, recent_target=track.points)
            qdot = checked_velocity(controller(tick), labels["controller"], tick, index)
        for _ in range(substeps):
            q = np.clip(q + qdot * dt / substeps, _LIMITS[:, 0], _LIMITS[:, 1])
            sim.command(q)
            sim.step(dt / substeps)
    names = ("t", "q", "end_effector", "end_effector_estimate", "target", "target_estimate",
             "box", "box_estimate", "spheres", "joints", "end_effector_seen")
    columns = {name: np.array(column) for name, column in zip(names, zip(*rows))}
    spheres = dict(zip(geometry.SPHERE_COLOURS, columns["spheres"].transpose(1, 0, 2)))
    clearance = arm_clearance(spheres, columns["box"])
    return Run(**columns, clearance=clearance, config=config, stages=labels)


def follow_target(sim, seconds, *, observe=None, controller=None, forward_kinematics=None,
                  config=None, progress=True, **settings):
    """Run the closed loop for ``seconds`` of simulated time with your stages, and record it.

    Parameters
    ----------
    sim : ivrkit.Sim
        An open simulator; the run starts at its current time.
    seconds : float, > 0
        Simulated duration.
    observe : callable ``(images, cameras) -> observation``, optional
        The vision stage (see the module's description). Default: the simulator's end effector,
        target and box (:func:`ivrkit.standins.observation`), not vision.
    controller : callable ``(Tick) -> (4,)``, optional
        The joint velocity in rad/s for one :class:`Tick`. Default: a follower of pybullet's
        inverse kinematics (:func:`ivrkit.standins.follower`), not a control law.
    forward_kinematics : callable ``(4,) -> (3,)``, optional
        The end effector of joint angles, m: the model the loop predicts the end effector with
        from the commanded angles. Vision's red sphere is set aside where it is further than
        ``gate`` from it, and it stands in for vision then (``fallback="fk"``): a wrong FK puts
        the end effector somewhere else. Default: pybullet's link states
        (:data:`ivrkit.standins.end_effector`).
    config : ControlConfig, optional
    progress : bool
        Show a progress bar.
    **settings
        Any field of :class:`ControlConfig` (``rate``, ``keep_out``, ...), each overriding
        ``config``'s. ``nullspace`` is the reference controller's: here the null-space term is
        your controller's to add.

    Returns
    -------
    Run
        With ``run.stages`` naming who ran each stage.

    Raises
    ------
    ValueError, TypeError
        On a closed sim, an unknown setting or a bad value, ``nullspace=True``, a stage that is
        not callable, an observation without its three parts, or a joint velocity that is not a
        finite ``(4,)`` array, naming the stage and the tick.

    >>> import ivrkit
    >>> def hold(tick):
    ...     return np.zeros(4)
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     run = follow_target(sim, 0.3, controller=hold, progress=False)
    >>> run.stages["controller"], run.stages["forward_kinematics"]
    ('your hold', "the simulator's end effector (pybullet's link states)")
    >>> follow_target(None, 1.0, nullspace=True)
    Traceback (most recent call last):
    ...
    ValueError: nullspace=True turns on the reference controller's null-space term; in this loop add the term in your controller (keep_out still applies)
    """
    config = configure(config, settings, "follow_target")
    if config.nullspace:
        raise ValueError("nullspace=True turns on the reference controller's null-space term; in "
                         "this loop add the term in your controller (keep_out still applies)")
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    check_stages(observe, controller, forward_kinematics)
    observe = standins.observation(sim) if observe is None else observe
    controller = standins.follower(config.kp) if controller is None else controller
    model = standins.end_effector if forward_kinematics is None else forward_kinematics
    labels = {"observe": describe_stage(observe), "controller": describe_stage(controller),
              "forward_kinematics": describe_stage(model)}
    return run_loop(sim, seconds, config, sense=lambda s: observe(s.render(), s.cameras),
                    controller=controller, labels=labels,
                    forward_kinematics=_checked_model(model, labels["forward_kinematics"]),
                    progress=progress)


def _checked_model(forward_kinematics, label):
    """``forward_kinematics`` returning a finite ``(3,)`` float array, or an error naming it."""
    def model(q):
        where = np.asarray(forward_kinematics(q), dtype=float).reshape(-1)
        if where.shape != (3,) or not np.all(np.isfinite(where)):
            raise ValueError(f"forward_kinematics ({label}) must return a finite (3,) position "
                             f"in m, got {np.round(where, 3)} at q = {np.round(q, 3)}")
        return where
    return model


follow_target.__signature__ = follow_target_signature()
