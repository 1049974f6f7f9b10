"""Closed-loop control: make the end effector follow the orange sphere that the cameras see.

At every vision tick the loop renders both cameras, locates the end effector (the red sphere) and
the target (the orange sphere) in 3-D, and sets the joint velocity

.. math::

    \\dot q = J^*(q)\\,\\left(K_d\\,\\dot x_d + K_p\\,\\Delta x\\right)
              \\;[\\,+\\,(I - J^* J)\\,\\dot q_0\\,], \\qquad
    J^* = J^T (J J^T + k^2 I)^{-1},

where :math:`\\Delta x` is the target's position minus the end effector's, :math:`\\dot x_d` the
target's velocity (the slope of its last few position estimates) and :math:`J` the Jacobian at
the commanded joint angles :math:`q`. The damping :math:`k` keeps :math:`\\dot q` bounded near
singular configurations (the arm stretched out, or straight up). Joints that sit at a limit and
would be pushed past it are locked for the step (their Jacobian columns zeroed), so the other
joints do the work. Between ticks :math:`q` is integrated at a higher command rate and sent to
the joint motors. The optional null-space term :math:`\\dot q_0` comes from
:mod:`ivrkit.nullspace`.

What the loop knows comes from :mod:`ivrkit.estimates`: vision's estimates, each checked
against a prediction (a short least-squares track for the target and the box, FK of the
commanded angles for the end effector), because the red sphere (radius 0.3) vanishes inside the
orange one (radius 0.4) whenever the arm tracks well, and the sphere and the box can be
confused while the arm covers the sphere.

The simulator's ground truth is recorded in the :class:`Run` for plots and grading; the
controller itself never sees it.

>>> import numpy as np
>>> J = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0], [0.0, 0.0, 4.0, 0.0]])
>>> damped_pinv(J, 0.0)
array([[1.  , 0.  , 0.  ],
       [0.  , 0.5 , 0.  ],
       [0.  , 0.  , 0.25],
       [0.  , 0.  , 0.  ]])
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import estimates, kinematics, nullspace, trajectories, world
from ivrkit._checks import check_array, check_choice, check_int, check_number

_LIMITS = np.asarray(world.JOINT_LIMITS, dtype=float)

#: Default keep-out distance (m) between the end effector's centre and the box's surface when
#: avoiding the box. The target passes 1.54 m from the box's surface, so a red sphere (r 0.3)
#: sitting on it would come within 1.24 m; kept out at 1.7 m it stays about 1.4 m clear.
KEEP_OUT = 1.7

#: Where the end effector is taken to be when vision does not find it (:mod:`ivrkit.estimates`).
FALLBACKS = ("fk", "hold")


def damped_pinv(J, damping):
    """Return the damped pseudo-inverse of a Jacobian.

    .. math::

        J^* = J^T \\left(J J^T + k^2 I\\right)^{-1}

    As :math:`k \\to 0` this tends to the Moore–Penrose pseudo-inverse, which ``damping=0``
    returns (also for a singular :math:`J`).

    Parameters
    ----------
    J : (m, n) float
        A Jacobian, usually ``(3, 4)`` (m/rad).
    damping : float, >= 0
        :math:`k`, in the units of :math:`J` (m/rad): the larger, the smaller and smoother the
        steps near singular configurations.

    Returns
    -------
    (n, m) float

    Raises
    ------
    ValueError
        If ``J`` is not a finite 2-D array or ``damping`` is negative or not finite.

    >>> J = np.array([[0.0, 0.0, 6.5, 0.0], [0.0, -6.5, 0.0, -3.0], [0.0, 0.0, 0.0, 0.0]])
    >>> (damped_pinv(J, 0.1) @ [0.0, 0.0, 1.0]).round(6) + 0.0  # straight up: z is unreachable
    array([0., 0., 0., 0.])
    """
    J = check_array("J", J, (None, None))
    damping = check_number("damping", damping, low=0)
    return _damped_pinv(J, damping)


def _damped_pinv(J, damping):
    if damping == 0:
        return np.linalg.pinv(J)
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(J.shape[0]))


@dataclass(frozen=True)
class ControlConfig:
    """The knobs of :func:`follow_target` (all validated; see there for their meaning)."""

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
    keep_out: float = 0.0
    fallback: str = "fk"
    q_start: tuple = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        for name in ("kp", "kd", "damping", "avoid_gain", "keep_out"):
            check_number(name, getattr(self, name), low=0)
        check_number("rate", self.rate, low=0, low_open=True)
        check_number("command_rate", self.command_rate, low=self.rate)
        check_number("avoid_softness", self.avoid_softness, low=0, low_open=True)
        check_int("velocity_window", self.velocity_window, low=2)
        check_number("gate", self.gate, low=0, low_open=True)
        check_int("patience", self.patience, low=0)
        check_choice("fallback", self.fallback, FALLBACKS)
        if not isinstance(self.nullspace, bool):
            raise TypeError(f"nullspace must be True or False, got {self.nullspace!r}")
        q = kinematics.check_q(self.q_start, name="q_start")[0][0]
        object.__setattr__(self, "q_start", tuple(float(v) for v in q))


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
        :func:`ivrkit.nullspace.part_clearances`).
    joints : (n, 4) float, radians
        The true (measured) joint angles.
    end_effector_seen : (n,) bool
        Whether ``end_effector_estimate`` came from vision (else from the ``fallback``).
    config : ControlConfig

    Examples
    --------
    >>> run = _example_run()  # made up: the arm sweeps slowly, ignoring the target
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

    def tracking_error(self):
        """Distance to the target beyond what the workspace allows, per tick, m.

        .. math:: e(t) = \\|x_e(t) - p(t)\\| - w(p(t))

        where :math:`w` is :func:`ivrkit.workspace.workspace_distance`.
        """
        distance = np.linalg.norm(self.end_effector - self.target, axis=1)
        return distance - kinematics.workspace_distance(self.target)

    def rms_tracking_error(self, after=3.0):
        """RMS of :meth:`tracking_error` over the ticks at ``t >= after`` seconds, m."""
        keep = self.t >= check_number("after", after) - 1e-9
        return float(np.sqrt(np.mean(self.tracking_error()[keep] ** 2)))

    def __repr__(self):
        if len(self.t) == 0:
            return "Run(empty)"
        return (f"Run({len(self.t)} ticks, t={self.t[0]:.1f}..{self.t[-1]:.1f} s, "
                f"nullspace={self.config.nullspace}, rms tracking error "
                f"{self.rms_tracking_error(after=self.t[0] + 3.0):.3f} m, "
                f"min clearance {self.clearance.min():.2f} m)")


def joint_velocity(q, end_effector, target, target_velocity, *, kp, kd, damping, qdot0=None):
    """Return the control law's joint velocity for one tick.

    .. math::

        \\dot q = J^*(q)\\,(K_d\\,\\dot x_d + K_p\\,(x_t - x_e)) + (I - J^* J)\\,\\dot q_0

    Joints at a limit that the step would push further are locked (their Jacobian columns
    zeroed) and the step is solved again for the others.

    Parameters
    ----------
    q : (4,) float, radians
        Current joint angles (the commanded ones).
    end_effector, target : (3,) float, m
        Where the end effector and the target are (estimates).
    target_velocity : (3,) float, m/s
        :math:`\\dot x_d`.
    kp : float, 1/s
    kd : float
        Feed-forward gain on the target's velocity (1 follows it exactly).
    damping : float, m/rad
    qdot0 : (4,) float, rad/s, optional
        A secondary joint velocity to project into the null space.

    Returns
    -------
    (4,) float, rad/s

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, joints outside their limits or negative gains.

    >>> qdot = joint_velocity([0.0, 0.0, 0.5, 0.5], [0.0, 0.0, 8.0], [0.0, 0.1, 8.0],
    ...                       [0.0, 0.0, 0.0], kp=1.0, kd=1.0, damping=0.0)
    >>> bool(np.allclose(kinematics.jacobian([0.0, 0.0, 0.5, 0.5]) @ qdot, [0.0, 0.1, 0.0]))
    True
    """
    q = kinematics.check_q(q)[0][0]
    x_e = check_array("end_effector", end_effector, (3,))
    x_t = check_array("target", target, (3,))
    v = check_array("target_velocity", target_velocity, (3,))
    kp, kd, damping = (check_number(n, x, low=0) for n, x in
                       (("kp", kp), ("kd", kd), ("damping", damping)))
    q0 = None if qdot0 is None else check_array("qdot0", qdot0, (4,))
    return _joint_velocity(q, kd * v + kp * (x_t - x_e), damping, q0)


def _joint_velocity(q, task_velocity, damping, qdot0=None):
    J_full = kinematics._jacobian(q[None, :])[0]
    locked = np.zeros(4, dtype=bool)
    for _ in range(4):
        J = np.where(locked, 0.0, J_full)
        pinv = _damped_pinv(J, damping)
        qdot = pinv @ task_velocity
        if qdot0 is not None:
            qdot = qdot + (np.eye(4) - pinv @ J) @ np.where(locked, 0.0, qdot0)
        qdot[locked] = 0.0
        pushing = ((q <= _LIMITS[:, 0] + 1e-6) & (qdot < 0)) | ((q >= _LIMITS[:, 1] - 1e-6)
                                                              & (qdot > 0))
        if not np.any(pushing & ~locked):
            return qdot
        locked |= pushing
    return qdot


def follow_target(sim, seconds, *, nullspace=False, kp=2.5, kd=1.0, damping=0.3, rate=10.0,
                  command_rate=60.0, velocity_window=5, gate=0.2, patience=10, avoid_gain=1.5,
                  avoid_softness=0.3, keep_out=None, fallback="fk", q_start=(0.0, 0.0, 0.0, 0.0),
                  progress=True):
    """Run the closed loop for ``seconds`` of simulated time and record what happened.

    Parameters
    ----------
    sim : ivrkit.Sim
        An open simulator; the run starts at its current time.
    seconds : float, > 0
        Simulated duration.
    nullspace : bool
        Add the null-space term that moves links 2 and 3 away from the box
        (:func:`ivrkit.nullspace.avoidance_velocity`).
    kp : float, 1/s
        Proportional gain :math:`K_p` on the position error.
    kd : float
        Feed-forward gain :math:`K_d` on the target's estimated velocity.
    damping : float, m/rad
        :math:`k` of the damped pseudo-inverse.
    rate : float, Hz
        Vision ticks per second (each renders both cameras).
    command_rate : float, Hz
        How often the integrated joint angles are sent to the motors between ticks.
    velocity_window : int
        Number of recent target estimates whose slope gives :math:`\\dot x_d`.
    gate : float, m
        An estimate further than this from its prediction is set aside
        (:mod:`ivrkit.estimates`).
    patience : int
        After this many estimates set aside in a row, the next is taken whatever it says.
    avoid_gain, avoid_softness : float
        :math:`k_0` (rad/s per m) and :math:`\\sigma` (m) of the null-space objective.
    keep_out : float or None, m
        If > 0, the end effector aims at the target pushed out to this distance from the box's
        surface (:func:`ivrkit.nullspace.keep_out`). The end effector is the part of the arm
        nearest the box (the target passes 1.54 m from it) and the one part the null space
        cannot move, so to keep the *whole* arm away it has to give way. ``None`` means
        :data:`KEEP_OUT` with ``nullspace=True`` and 0 (follow the target itself) without.
    fallback : {"fk", "hold"}
        The end effector's estimate when vision does not find the red sphere (it hides inside
        the orange sphere whenever the arm tracks well): ``"fk"`` is FK of the commanded joint
        angles, ``"hold"`` keeps the last estimate.
    q_start : (4,) float, radians
        The joint angles the controller starts from (a new Sim's arm stands at zero).
    progress : bool
        Show a progress bar (``tqdm``).

    Returns
    -------
    Run

    Raises
    ------
    ValueError, TypeError
        On a closed sim or bad knobs.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=200) as sim:
    ...     run = follow_target(sim, 0.5, progress=False)
    >>> run.q.shape, run.end_effector.shape
    ((5, 4), (5, 3))
    """
    if keep_out is None:
        keep_out = KEEP_OUT if nullspace else 0.0
    config = ControlConfig(kp=kp, kd=kd, damping=damping, rate=rate, command_rate=command_rate,
                           velocity_window=velocity_window, gate=gate, patience=patience,
                           nullspace=nullspace,
                           avoid_gain=avoid_gain, avoid_softness=avoid_softness,
                           keep_out=keep_out, fallback=fallback, q_start=q_start)
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    return _run(sim, seconds, config, estimates._observe, progress)


def _run(sim, seconds, config, observe, progress):
    from tqdm.auto import tqdm

    ticks = max(1, round(seconds * config.rate))
    substeps = max(1, round(config.command_rate / config.rate))
    dt = 1.0 / config.rate
    q = np.array(config.q_start)
    sim.command(q)
    tracks = estimates._new_tracks(config)
    x_e = kinematics._fk(q[None, :])[0]
    rows = []
    for _ in tqdm(range(ticks), disable=not progress, desc="follow_target", unit="tick"):
        t = sim.t
        x_e, x_t, box, seen = observe(sim, tracks, q, config, x_e)
        truth = sim.truth()
        rows.append((t, q.copy(), truth.end_effector, x_e, truth.target,
                     np.full(3, np.nan) if x_t is None else x_t, truth.box,
                     np.full(3, np.nan) if box is None else box,
                     np.array([truth.spheres[name] for name in world.SPHERE_COLOURS]),
                     truth.joints, seen))
        if x_t is None:  # nothing to follow yet: hold still
            qdot = np.zeros(4)
        else:
            velocity = tracks["target"].velocity()
            qdot0 = None
            if config.nullspace and box is not None:
                qdot0 = nullspace._avoidance_velocity(q, box, config.avoid_gain,
                                                      config.avoid_softness, per_link=4)
            goal = x_t if config.keep_out == 0 or box is None else nullspace._keep_out(
                x_t, box, config.keep_out)
            task = config.kd * velocity + config.kp * (goal - x_e)
            qdot = _joint_velocity(q, task, config.damping, qdot0)
        for _ in range(substeps):
            q = np.clip(q + qdot * dt / substeps, _LIMITS[:, 0], _LIMITS[:, 1])
            sim.command(q)
            sim.step(dt / substeps)
    names = ("t", "q", "end_effector", "end_effector_estimate", "target", "target_estimate",
             "box", "box_estimate", "spheres", "joints", "end_effector_seen")
    columns = {name: np.array(column) for name, column in zip(names, zip(*rows))}
    spheres = dict(zip(world.SPHERE_COLOURS, columns["spheres"].transpose(1, 0, 2)))
    clearance = nullspace.arm_clearance(spheres, columns["box"])
    return Run(**columns, clearance=clearance, config=config)


def _example_run(n=30):
    """A made-up :class:`Run` (the arm on a slow sweep, no simulator) for examples."""
    t = np.linspace(0.0, 29.0, n)
    q = np.column_stack([0.2 * np.sin(t / 5), 0.4 * np.sin(t / 7), 0.5 * np.sin(t / 9),
                         np.full(n, -1.0)])
    spheres = np.stack([kinematics.joint_positions(q)[name] for name in world.SPHERE_COLOURS],
                       axis=1)
    target, box = trajectories.target_position(t), trajectories.box_position(t)
    clearance = nullspace.arm_clearance(dict(zip(world.SPHERE_COLOURS,
                                                 spheres.transpose(1, 0, 2))), box)
    return Run(t=t, q=q, end_effector=spheres[:, 3], end_effector_estimate=spheres[:, 3],
               target=target, target_estimate=target, box=box, box_estimate=box,
               clearance=clearance, spheres=spheres, joints=q, end_effector_seen=np.ones(n, bool),
               config=ControlConfig())
