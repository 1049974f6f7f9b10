"""The closed loop, with stages you plug in: the camera-to-motor loop of notebooks 06 and 07.

Every vision tick the loop

1. renders both cameras and calls the **observe** stage, ``observe(images, cameras)``: an object
   with attributes (or a dict with keys) ``end_effector``, ``target`` and ``box``, each ``(3,)``
   metres or None where it was not seen;
2. filters those estimates: each moving object keeps a short track of accepted estimates, and a
   new one further than ``gate`` from the track's prediction is set aside (the red sphere hides
   inside the orange one whenever the arm tracks well, and the sphere and the box can be
   confused); the end effector's prediction is its forward kinematics at the commanded angles;
3. calls the **controller** stage with a :class:`Tick` (the commanded joints, the filtered
   estimates, the goal, the target's recent estimates) and gets the joint velocity back;
4. integrates the joint angles at ``command_rate`` and sends them to the motors until the next
   tick.

The goal is the target, or the target pushed out to ``keep_out`` metres from the box
(:func:`keep_out`). The controller is called once a target has been seen (the arm holds still
until then). The simulator's ground truth is recorded in the :class:`Run` for plots and tests;
the stages never see it.

Where no stage is given, the simulator stands in (:mod:`ivrkit.standins`): observe reads the
end effector, target and box from ``sim.truth()``, the controller follows pybullet's inverse
kinematics, the end effector's prediction is pybullet's link state; ``run.stages`` says so, for
figure titles. The kit's reference loop (:func:`ivrkit.control.follow_target`, instructors'
side) is this loop with the reference's vision, controller and kinematics plugged in.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=32) as sim:
...     run = follow_target(sim, 0.5, progress=False)
>>> run.q.shape, run.stages["controller"]
((5, 4), "the simulator's inverse kinematics")
"""

import dataclasses
import functools
import inspect
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ivrkit import geometry, standins, trajectories
from ivrkit.checks import check_array, check_choice, check_int, check_number, check_q
from ivrkit.clearance import BOX_HALF_SIZE, arm_clearance, box_offset, part_clearances
from ivrkit.progress import progress_bar
from ivrkit.workspace import workspace_distance
from ivrkit.world import arm

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)

#: Default keep-out distance (m) between the end effector's centre and the box's surface when
#: avoiding the box. The target passes 1.54 m from the box's surface, so a red sphere (r 0.3)
#: sitting on it would come within 1.24 m; kept out at 1.7 m it stays about 1.4 m clear.
KEEP_OUT = 1.7

#: Where the end effector is taken to be when vision does not find it (:mod:`ivrkit.control.estimates`).
FALLBACKS = ("fk", "hold")

# Who runs each stage when follow_target is given none (Run.stages).
_KIT_STAGES = {"observe": "the kit's vision.observe", "controller": "the kit's pinv_controller"}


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


def keep_out(target, box, distance):
    """Return the target pushed out to at least ``distance`` from the box's surface.

    .. math::

        x_g = \\begin{cases} p & d(p) \\ge r \\\\
              c + r\\,\\dfrac{p - c}{\\|p - c\\|} & \\text{otherwise} \\end{cases}

    with :math:`c` the point of the box nearest the target :math:`p`, :math:`d(p)=\\|p-c\\|`
    and :math:`r` the keep-out ``distance``. The end effector is the one part of the arm the
    null space cannot move away from the box; aiming it at :math:`x_g` lets it give way.

    Parameters
    ----------
    target : (3,) float, m
    box : (3,) float, m
        The box's centre.
    distance : float, >= 0, m

    Returns
    -------
    (3,) float, m

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values or a negative distance.

    >>> keep_out([0.0, 0.0, 1.0], [0.0, 0.0, 0.0], 1.0)  # 0.6 above the lid: out to 1.0
    array([0. , 0. , 1.4])
    """
    return _keep_out(check_array("target", target, (3,)), check_array("box", box, (3,)),
                     check_number("distance", distance, low=0))


def _keep_out(target, box, distance):
    offset = box_offset(target[None, :], box)[0]
    gap = np.linalg.norm(offset)
    if gap >= distance:
        return target
    if gap < 1e-9:  # inside the box: leave along the direction from its centre
        offset = target - box
        gap = np.linalg.norm(offset)
        if gap < 1e-9:
            offset, gap = np.array([0.0, 0.0, 1.0]), 1.0
        return box + offset / gap * (np.abs(offset / gap) @ BOX_HALF_SIZE + distance)
    return target + offset / gap * (distance - gap)


@dataclass
class Track:
    """Accepted estimates of one moving object (the loop's own bookkeeping).

    Its prediction is a line through the accepted estimates, with :meth:`velocity` the line's
    slope: here the span's mean velocity (last minus first over the time between them); the
    reference loop puts its own in (:mod:`ivrkit.control.estimates`).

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


def follow_target_signature():
    """follow_target's signature with ControlConfig's fields spelled out, for help() and Tab.

    >>> list(follow_target_signature().parameters)[:4]
    ['sim', 'seconds', 'observe', 'controller']
    """
    parameters = [inspect.Parameter("sim", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("seconds", inspect.Parameter.POSITIONAL_OR_KEYWORD),
                  inspect.Parameter("observe", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("controller", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("config", inspect.Parameter.KEYWORD_ONLY, default=None),
                  inspect.Parameter("progress", inspect.Parameter.KEYWORD_ONLY, default=True)]
    parameters += [inspect.Parameter(f.name, inspect.Parameter.KEYWORD_ONLY, default=f.default)
                   for f in dataclasses.fields(ControlConfig)]
    return inspect.Signature(parameters)


def run_loop(sim, seconds, config, *, sense, controller, labels, forward_kinematics,
             track=Track, progress=True):
    """Run the closed loop with every stage given; what :func:`follow_target` and the reference's
    :func:`ivrkit.control.follow_target` both run.

    Parameters
    ----------
    sim : ivrkit.Sim
    seconds : float, > 0
    config : ControlConfig
    sense : callable ``(sim) -> observation``
        One tick's observation (usually ``observe(sim.render(), sim.cameras)``).
    controller : callable ``(Tick) -> (4,)``
    labels : dict str -> str
        ``{"observe": ..., "controller": ...}``: who runs each stage (:attr:`Run.stages`).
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
    ...                    labels={"observe": "truth", "controller": "still"},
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


def follow_target(sim, seconds, *, observe=None, controller=None, config=None, progress=True,
                  **settings):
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
    >>> run.stages
    {'observe': "the simulator's end effector, target and box", 'controller': 'your hold'}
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
    check_stages(observe, controller)
    observe = standins.observation(sim) if observe is None else observe
    controller = standins.follower(config.kp) if controller is None else controller
    labels = {"observe": describe_stage(observe), "controller": describe_stage(controller)}
    return run_loop(sim, seconds, config, sense=lambda s: observe(s.render(), s.cameras),
                    controller=controller, labels=labels,
                    forward_kinematics=standins.end_effector, progress=progress)


def check_stages(observe, controller):
    """Raise TypeError if ``observe`` or ``controller`` is given (not None) but not callable.

    >>> check_stages(None, 3)
    Traceback (most recent call last):
    ...
    TypeError: controller must be callable, got int
    """
    for name, stage in (("observe", observe), ("controller", controller)):
        if stage is not None and not callable(stage):
            raise TypeError(f"{name} must be callable, got {type(stage).__name__}")


follow_target.__signature__ = follow_target_signature()


def observe_with(locate_spheres, locate_target, locate_box):
    """Return an ``observe`` stage made of three vision functions (yours, or stand-ins).

    Parameters
    ----------
    locate_spheres : callable ``(images, cameras) -> {colour: (3,) or None}``
        Its ``"red"`` is the end effector.
    locate_target, locate_box : callable ``(images, cameras) -> (3,) or None``

    Returns
    -------
    Observer
        Calling it runs the three on the tick's images and returns a dict with
        ``end_effector``, ``target`` and ``box``; its ``label`` says whose each one is.

    Raises
    ------
    TypeError
        If one of them is not callable.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     stage = observe_with(standins.sphere_positions(sim), standins.target_position(sim),
    ...                          standins.box_position(sim))
    ...     seen = stage(sim.render(), sim.cameras)
    >>> stage.label
    "the simulator's sphere positions, the simulator's target position, the simulator's box position"
    >>> seen["end_effector"].tolist()
    [0.0, 0.0, 9.0]
    """
    return Observer(locate_spheres, locate_target, locate_box)


@dataclass(frozen=True)
class Observer:
    """An ``observe`` stage made of three vision functions (see :func:`observe_with`)."""

    locate_spheres: object
    locate_target: object
    locate_box: object

    def __post_init__(self):
        for name in ("locate_spheres", "locate_target", "locate_box"):
            value = getattr(self, name)
            if not callable(value):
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
    ``label`` also gives the reason, for a longer note); a stage with a ``label`` of its own (a
    stand-in, an :class:`Observer`) gives that; a :func:`functools.partial` is named after its
    function; a function of ivrkit is the kit's, any other is yours.

    Parameters
    ----------
    stage : callable

    Returns
    -------
    str

    >>> def controller(tick):
    ...     return np.zeros(4)
    >>> describe_stage(controller), describe_stage(functools.partial(standins.follower, 1.0))
    ('your controller', "the kit's follower")
    """
    mine, function = getattr(stage, "mine", None), getattr(stage, "function", None)
    if isinstance(mine, bool) and callable(function):  # a coursework Stage: short, no reason
        return f"your {stage.name}" if mine else describe_stage(function)
    label = getattr(stage, "label", None)
    if isinstance(label, str):
        return label
    while isinstance(stage, functools.partial):
        stage = stage.func
    name = getattr(stage, "__name__", None) or type(stage).__name__
    name = "lambda" if name == "<lambda>" else name
    return f"the kit's {name}" if _in_kit(stage) else f"your {name}"


_KIT_FOLDER = Path(__file__).resolve().parent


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
    where = arm.sphere_positions(q)  # pybullet's link states
    spheres = np.stack([where[name] for name in geometry.SPHERE_COLOURS], axis=1)
    target, box = trajectories.target_position(t), trajectories.box_position(t)
    clearance = arm_clearance(dict(zip(geometry.SPHERE_COLOURS, spheres.transpose(1, 0, 2))), box)
    return Run(t=t, q=q, end_effector=spheres[:, 3], end_effector_estimate=spheres[:, 3],
               target=target, target_estimate=target, box=box, box_estimate=box,
               clearance=clearance, spheres=spheres, joints=q, end_effector_seen=np.ones(n, bool),
               config=ControlConfig())
