"""Closed-loop control: make the end effector follow the orange sphere that the cameras see.

Every vision tick runs two stages, and either can be replaced
(:mod:`ivrkit.control.stages`):

1. **observe** — both cameras render and vision locates the end effector (the red sphere), the
   target (the orange sphere) and the box in 3-D; by default :func:`ivrkit.vision.observe`;
2. the loop's filter (:mod:`ivrkit.control.estimates`) checks each estimate against a prediction
   (a short least-squares track for the target and the box, FK of the commanded angles for the
   end effector), because the red sphere (radius 0.3) vanishes inside the orange one (radius
   0.4) whenever the arm tracks well, and the sphere and the box can be confused while the arm
   covers the sphere;
3. **controller** — a :class:`ivrkit.control.Tick` (the commanded joints, the filtered
   estimates, the goal, the target's recent estimates) in, the joint velocity out; by default
   the kit's damped pseudo-inverse law (:func:`ivrkit.control.pinv_controller`),

   .. math::

       \\dot q = J^*(q)\\,\\left(K_d\\,\\dot x_d + K_p\\,(x_g - x_e)\\right)
                 \\;[\\,+\\,(I - J^* J)\\,\\dot q_0\\,], \\qquad
       J^* = J^T (J J^T + k^2 I)^{-1};

4. between ticks the joint angles are integrated at ``command_rate`` and sent to the motors.

The goal :math:`x_g` is the target, or the target pushed out to ``keep_out`` metres from the
box (:func:`ivrkit.control.keep_out`). The controller is called once a target has been seen
(the arm holds still until then).

The simulator's ground truth is recorded in the :class:`Run` for plots and grading; the stages
never see it.

>>> ControlConfig().rate, ControlConfig(nullspace=True).goal_keep_out
(10.0, 1.7)
"""

import dataclasses
import inspect
from dataclasses import dataclass

import numpy as np

from ivrkit import geometry, kinematics, trajectories, vision
from ivrkit.checks import check_choice, check_int, check_number, check_q
from ivrkit.clearance import arm_clearance, part_clearances
from ivrkit.control import estimates, nullspace, stages
from ivrkit.progress import progress_bar
from ivrkit.workspace import workspace_distance

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)

#: Default keep-out distance (m) between the end effector's centre and the box's surface when
#: avoiding the box. The target passes 1.54 m from the box's surface, so a red sphere (r 0.3)
#: sitting on it would come within 1.24 m; kept out at 1.7 m it stays about 1.4 m clear.
KEEP_OUT = 1.7

#: Where the end effector is taken to be when vision does not find it (:mod:`ivrkit.control.estimates`).
FALLBACKS = ("fk", "hold")

# Who runs each stage when follow_target is given none (Run.stages).
_KIT_STAGES = {"observe": "the kit's vision.observe", "controller": "the kit's pinv_controller"}


@dataclass(frozen=True)
class ControlConfig:
    """The settings of the closed loop, each checked when the config is made.

    Every field is also a keyword of :func:`follow_target`, which builds a config from them.
    ``kp``, ``kd``, ``damping``, ``nullspace``, ``avoid_gain`` and ``avoid_softness`` are the
    settings of the kit's controller (:func:`ivrkit.control.pinv_controller`); a controller of
    your own (``follow_target(..., controller=...)``) has its own.

    Attributes
    ----------
    kp : float, >= 0, 1/s
        Proportional gain :math:`K_p` on the position error.
    kd : float, >= 0
        Feed-forward gain :math:`K_d` on the target's estimated velocity (1 follows it exactly).
    damping : float, >= 0, m/rad
        :math:`k` of the damped pseudo-inverse (:func:`ivrkit.control.damped_pinv`).
    rate : float, > 0, Hz
        Vision ticks per second (each renders both cameras).
    command_rate : float, >= rate, Hz
        How often the integrated joint angles are sent to the motors between ticks.
    velocity_window : int, >= 2
        Number of recent accepted estimates each track keeps: the target's are the tick's
        ``recent_target``, whose slope is the kit's :math:`\\dot x_d`, and both tracks'
        predictions are lines through them.
    gate : float, > 0, m
        An estimate further than this from its prediction is set aside
        (:mod:`ivrkit.control.estimates`).
    patience : int, >= 0
        After this many estimates set aside in a row, the next is taken whatever it says.
    nullspace : bool
        Add the null-space term that moves links 2 and 3 away from the box
        (:func:`ivrkit.control.avoidance_velocity`).
    avoid_gain : float, >= 0, rad/s per m
        :math:`k_0` of the null-space objective.
    avoid_softness : float, > 0, m
        :math:`\\sigma` of the null-space objective's smooth minimum.
    keep_out : float >= 0, or None, m
        If > 0, the end effector aims at the target pushed out to this distance from the box's
        surface (:func:`ivrkit.control.keep_out`). The end effector is the part of the arm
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


@dataclass(frozen=True, repr=False)
class Run:
    """What happened in one closed-loop run, one row per vision tick.

    Attributes
    ----------
    t : (n,) float, seconds
    q : (n, 4) float, radians
        Joint angles commanded at each tick.
    end_effector, end_effector_estimate : (n, 3) float, m
        The red sphere's true centre, and where the controller took it to be (vision's estimate,
        or the fallback where vision did not find it, see ``end_effector_seen``).
    target, target_estimate : (n, 3) float, m
        The orange sphere's true centre, and where the controller took it to be (vision's
        estimate, or its track's prediction where that was set aside; NaN before the first).
    box, box_estimate : (n, 3) float, m
        The same for the box.
    clearance : (n,) float, m
        True gap between the arm (links and spheres) and the box.
    spheres : (n, 4, 3) float, m
        True centres of the yellow, blue, green and red spheres (for
        :func:`ivrkit.control.nullspace.part_clearances`).
    joints : (n, 4) float, radians
        The true (measured) joint angles.
    end_effector_seen : (n,) bool
        Whether ``end_effector_estimate`` came from vision (else from the ``fallback``).
    config : ControlConfig
    stages : dict str -> str
        Who ran each stage: ``{"observe": ..., "controller": ...}``, e.g. ``"your controller"``
        or ``"the kit's pinv_controller"`` (:func:`ivrkit.control.describe_stage`), for
        figure titles.

    Examples
    --------
    >>> run = example_run()  # made up: the arm sweeps slowly, ignoring the target
    >>> run.q.shape, round(run.rms_tracking_error(after=3.0), 2)
    ((30, 4), 4.06)
    """

    t: np.ndarray
    q: np.ndarray
    end_effector: np.ndarray
    end_effector_estimate: np.ndarray
    target: np.ndarray
    target_estimate: np.ndarray
    box: np.ndarray
    box_estimate: np.ndarray
    clearance: np.ndarray
    spheres: np.ndarray
    joints: np.ndarray
    end_effector_seen: np.ndarray
    config: ControlConfig
    stages: dict = dataclasses.field(default_factory=lambda: dict(_KIT_STAGES))

    def tracking_error(self):
        """Distance to the target beyond what the workspace allows, per tick, m.

        .. math:: e(t) = \\|x_e(t) - p(t)\\| - w(p(t))

        where :math:`w` is :func:`ivrkit.workspace.workspace_distance`.
        """
        distance = np.linalg.norm(self.end_effector - self.target, axis=1)
        return distance - workspace_distance(self.target)

    def part_clearances(self):
        """True gap between each part of the arm and the box, per tick, m.

        Returns
        -------
        dict of str -> (n,) float
            :func:`ivrkit.clearance.part_clearances` of the run's spheres and box: ``"green"``
            (the elbow), ``"red"`` (the end effector), ``"link2"``, ``"link3"``, ...; their
            minimum is :attr:`clearance`.

        >>> gaps = example_run().part_clearances()
        >>> bool(np.allclose(np.min(list(gaps.values()), axis=0), example_run().clearance))
        True
        """
        return part_clearances(dict(zip(geometry.SPHERE_COLOURS, self.spheres.transpose(1, 0, 2))),
                               self.box)

    def rms_tracking_error(self, after=3.0):
        """RMS of :meth:`tracking_error` over the ticks at ``t >= after`` seconds, m."""
        keep = self.t >= check_number("after", after) - 1e-9
        return float(np.sqrt(np.mean(self.tracking_error()[keep] ** 2)))

    def __repr__(self):
        if len(self.t) == 0:
            return "Run(empty)"
        return (f"Run({len(self.t)} ticks, t={self.t[0]:.1f}..{self.t[-1]:.1f} s, "
                f"{self.stages.get('controller', '?')}, nullspace={self.config.nullspace}, "
                f"keep_out={self.config.goal_keep_out:g} m, rms tracking error "
                f"{self.rms_tracking_error(after=self.t[0] + 3.0):.3f} m, "
                f"min clearance {self.clearance.min():.2f} m)")


def follow_target(sim, seconds, *, observe=None, controller=None, config=None, progress=True,
                  **settings):
    """Run the closed loop for ``seconds`` of simulated time and record what happened.

    Parameters
    ----------
    sim : ivrkit.Sim
        An open simulator; the run starts at its current time.
    seconds : float, > 0
        Simulated duration.
    observe : callable ``(images, cameras) -> observation``, optional
        The vision stage: returns an object with attributes (or a dict with keys)
        ``end_effector``, ``target`` and ``box``, each ``(3,)`` metres or None. Default
        :func:`ivrkit.vision.observe`; see :func:`ivrkit.control.observe_with`.
    controller : callable ``(Tick) -> (4,)``, optional
        The control stage: the joint velocity in rad/s for one :class:`ivrkit.control.Tick`.
        Default :func:`ivrkit.control.pinv_controller` with the gains of ``config``.
    config : ControlConfig, optional
        The loop's settings; the defaults of :class:`ControlConfig` if not given.
    progress : bool
        Show a progress bar (``tqdm``).
    **settings
        Any field of :class:`ControlConfig` (``nullspace``, ``kp``, ``kd``, ``damping``,
        ``rate``, ``keep_out``, ...), documented there; each overrides the same field of
        ``config``.

    Returns
    -------
    Run
        With ``run.stages`` naming who ran each stage.

    Raises
    ------
    ValueError, TypeError
        On a closed sim, an unknown setting or a bad value; ``nullspace=True`` with a
        ``controller`` of your own (the null-space term is then yours to add); a stage that is
        not callable; an observation without its three parts, or a joint velocity that is not
        a finite ``(4,)`` array, naming the stage and the tick.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=200) as sim:
    ...     run = follow_target(sim, 0.5, progress=False)
    >>> run.q.shape, run.end_effector.shape, run.stages["controller"]
    ((5, 4), (5, 3), "the kit's pinv_controller")

    A controller of your own, here proportional only (no damping: fine away from
    singularities), on the simulator's ground truth instead of vision:

    >>> from ivrkit import kinematics
    >>> def proportional(tick):
    ...     return np.linalg.pinv(kinematics.jacobian(tick.q)) @ (2.0 * (tick.goal - tick.end_effector))
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     run = follow_target(sim, 0.5, controller=proportional, q_start=[0, 0.3, 0.3, 0.3],
    ...                         observe=lambda images, cameras: sim.truth(), progress=False)
    >>> run.stages
    {'observe': 'your lambda', 'controller': 'your proportional'}
    >>> follow_target(None, 1.0, speed=2)
    Traceback (most recent call last):
    ...
    TypeError: follow_target() got an unexpected keyword 'speed'; the settings are ControlConfig's fields: kp, kd, damping, rate, command_rate, velocity_window, gate, patience, nullspace, avoid_gain, avoid_softness, keep_out, fallback, q_start
    """
    config = _configure(config, settings, "follow_target")
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    for name, stage in (("observe", observe), ("controller", controller)):
        if stage is not None and not callable(stage):
            raise TypeError(f"{name} must be callable, got {type(stage).__name__}")
    if controller is not None and config.nullspace:
        raise ValueError("nullspace=True turns on the kit controller's null-space term; with a "
                         "controller of your own, add the term in it (keep_out still applies)")
    labels = {"observe": _KIT_STAGES["observe"] if observe is None
              else stages.describe_stage(observe),
              "controller": stages.describe_stage(controller or stages.pinv_controller)}
    return _run(sim, seconds, config, progress, observe or vision.observe,
                controller or stages.kit_controller(config), labels)


def _configure(config, settings, caller):
    """``config`` (or the defaults) with ``settings`` applied; unknown names are a TypeError."""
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


def _signature():
    """follow_target's signature with ControlConfig's fields spelled out, for help() and Tab."""
    parameters = [inspect.Parameter("sim", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("seconds", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("observe", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("controller", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("config", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("progress", inspect.Parameter.KEYWORD_ONLY, default=True)]
    parameters += [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default)
                   for f in dataclasses.fields(ControlConfig)]
    return inspect.Signature(parameters)


follow_target.__signature__ = _signature()


def _run(sim, seconds, config, progress, observe, controller, labels):
    ticks = max(1, round(seconds * config.rate))
    substeps = max(1, round(config.command_rate / config.rate))
    dt = 1.0 / config.rate
    q = np.array(config.q_start)
    sim.command(q)
    tracks = estimates._new_tracks(config)
    x_e = kinematics.forward_kinematics(q, check=False)
    keep = config.goal_keep_out
    rows = []
    for index in progress_bar(range(ticks), enabled=progress, description="follow_target"):
        t = sim.t
        # The kit's vision does each image's share where it was drawn (vision.look): the same
        # numbers as observe(sim.render(), sim.cameras), both cameras' at once.
        observation = (vision.look(sim)[1] if observe is vision.observe
                       else observe(sim.render(), sim.cameras))
        seen_parts = stages.observed_parts(observation,
                                           f"observe ({labels['observe']}) at tick {index}")
        x_e, x_t, box, seen = estimates._filter(t, seen_parts, tracks, q, config, x_e)
        truth = sim.truth()
        rows.append((t, q.copy(), truth.end_effector, x_e, truth.target,
                     np.full(3, np.nan) if x_t is None else x_t, truth.box,
                     np.full(3, np.nan) if box is None else box,
                     np.array([truth.spheres[name] for name in geometry.SPHERE_COLOURS]),
                     truth.joints, seen))
        if x_t is None:  # nothing to follow yet: hold still
            qdot = np.zeros(4)
        else:
            goal = x_t if keep == 0 or box is None else nullspace._keep_out(x_t, box, keep)
            track = tracks["target"]
            tick = stages.Tick(q=q, end_effector=x_e, target=x_t, t=t, dt=dt, goal=goal, box=box,
                               recent_t=track.times, recent_target=track.points)
            qdot = stages.checked_velocity(controller(tick), labels["controller"], tick, index)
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


def example_run(n=30):
    """Return a made-up :class:`Run`: the arm on a slow sweep, ignoring the target.

    No simulator runs, so it is instant: for trying out plots (:mod:`ivrkit.plots`) and for
    examples.

    Parameters
    ----------
    n : int, >= 2
        Number of ticks, spread over 29 s.

    Returns
    -------
    Run

    >>> example_run(10).t.shape
    (10,)
    """
    n = check_int("n", n, low=2)
    t = np.linspace(0.0, 29.0, n)
    q = np.column_stack([0.2 * np.sin(t / 5), 0.4 * np.sin(t / 7), 0.5 * np.sin(t / 9),
                         np.full(n, -1.0)])
    spheres = np.stack([kinematics.joint_positions(q)[name] for name in geometry.SPHERE_COLOURS],
                       axis=1)
    target, box = trajectories.target_position(t), trajectories.box_position(t)
    clearance = arm_clearance(dict(zip(geometry.SPHERE_COLOURS, spheres.transpose(1, 0, 2))), box)
    return Run(t=t, q=q, end_effector=spheres[:, 3], end_effector_estimate=spheres[:, 3],
               target=target, target_estimate=target, box=box, box_estimate=box,
               clearance=clearance, spheres=spheres, joints=q, end_effector_seen=np.ones(n, bool),
               config=ControlConfig())
