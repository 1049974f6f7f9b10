"""The kit's control loop on a perfect arm with perfect estimates: a cheap predictor of runs.

:func:`kinematic_follow` runs the control law of :func:`ivrkit.control.follow_target` (the
damped pseudo-inverse, the target's velocity from its last five positions, the null-space
avoidance of links 2 and 3) with the true target and box and no physics: the arm is where it
is commanded. It takes a fraction of a second, so :meth:`ivrkit.World.for_student` can predict,
for every draw, how close the arm comes to the box with and without the null space; the real
loop (pybullet, and vision) is measured against it by the tests and the benchmark.

The law's pieces are the controller's own, from :mod:`ivrkit.law` (the world sits below
:mod:`ivrkit.control` in the kit's layers, so both take them from there). Its defaults are
:class:`ivrkit.control.ControlConfig`'s.

>>> from ivrkit.world import World
>>> world = World.original()
>>> run = kinematic_follow(world.target_position, world.box_position, seconds=2.0)
>>> run.q.shape, round(float(run.clearance.min()), 2)
((20, 4), 1.52)
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry, kinematics
from ivrkit.checks import check_number
from ivrkit.clearance import part_clearances
from ivrkit.law import avoidance_gradient, fitted_velocity, task_joint_velocity
from ivrkit.workspace import workspace_distance

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)
#: The parts of the arm that make up "links 2 and 3" (the elbow's sphere joins them).
LINK_PARTS = ("link2", "green", "link3")


@dataclass(frozen=True, repr=False)
class KinematicRun:
    """A predicted run, one row per tick.

    Attributes
    ----------
    t : (n,) float, s
    q : (n, 4) float, radians
        The commanded (and, here, actual) joint angles.
    clearance : (n,) float, m
        Gap between the whole arm and the box (as ``Run.clearance``).
    link_clearance : (n,) float, m
        Gap between links 2 and 3 (with the elbow's sphere) and the box.
    tracking_error : (n,) float, m
        Distance to the target beyond the workspace floor (as ``Run.tracking_error()``).
    """

    t: np.ndarray
    q: np.ndarray
    clearance: np.ndarray
    link_clearance: np.ndarray
    tracking_error: np.ndarray

    def __repr__(self):
        return (f"KinematicRun({len(self.t)} ticks, min clearance "
                f"{float(self.clearance.min()):.3f} m)")


def kinematic_follow(target, box, *, seconds=20.0, nullspace=False, rate=10.0, command_rate=60.0,
                     kp=2.5, kd=1.0, damping=0.3, avoid_gain=1.5, avoid_softness=0.3, window=5):
    """Follow ``target`` from q = 0 with the kit's law, on a perfect arm; measure the clearance.

    .. math::

        \\dot q = J^*(q)\\,(K_d \\dot x_d + K_p (p - \\mathrm{FK}(q)))
                  \\;[\\,+ (I - J^* J)\\,\\dot q_0\\,]

    with :math:`\\dot x_d` the slope of the target's last ``window`` positions and
    :math:`\\dot q_0` the avoidance gradient of :func:`ivrkit.control.avoidance_velocity`; the
    goal is the target itself (no keep-out).

    Parameters
    ----------
    target, box : callable t -> (3,) float, m
        The target's and the box's positions (e.g. a world's ``target_position``).
    seconds : float, > 0
    nullspace : bool
        Add the null-space avoidance term.
    rate, command_rate : float, Hz
        Ticks per second, and integration steps per second between them.
    kp, kd, damping, avoid_gain, avoid_softness : float
        As in :class:`ivrkit.control.ControlConfig`.
    window : int
        Target positions the velocity is fitted to.

    Returns
    -------
    KinematicRun

    Raises
    ------
    ValueError
        If ``seconds`` or ``rate`` is not positive.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> run = kinematic_follow(world.target_position, world.box_position, seconds=10.0)
    >>> bool(run.tracking_error[-1] < 0.05)
    True
    """
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    rate = check_number("rate", rate, low=0, low_open=True)
    ticks, dt = max(1, round(seconds * rate)), 1 / rate
    substeps = max(1, round(command_rate / rate))
    q = np.zeros(4)
    times, seen, rows = [], [], []
    for k in range(ticks):
        t = k * dt
        p, b = np.asarray(target(t), float), np.asarray(box(t), float)
        times, seen = (times + [t])[-window:], (seen + [p])[-window:]
        rows.append((t, q.copy(), p, b))
        velocity = fitted_velocity(np.array(times), np.array(seen))
        task = kd * velocity + kp * (p - kinematics.forward_kinematics(q, check=False))
        qdot0 = avoidance_gradient(q, b, avoid_gain, avoid_softness) if nullspace else None
        qdot = task_joint_velocity(q, task, damping, qdot0)
        for _ in range(substeps):
            q = np.clip(q + qdot * dt / substeps, _LIMITS[:, 0], _LIMITS[:, 1])
    return _measured(*(np.array(column) for column in zip(*rows)))


def rescore(run, target, box):
    """``run`` with its clearances and tracking error measured against ``box`` and ``target``.

    The arm's motion without avoidance does not depend on the box, so one plain run serves
    every box drawn for a target.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> run = kinematic_follow(world.target_position, world.target_position, seconds=1.0)
    >>> round(float(rescore(run, world.target_position, world.box_position).clearance.min()), 2)
    1.8
    """
    return _measured(run.t, run.q, target(run.t), box(run.t))


def _measured(t, qs, targets, boxes):
    gaps = part_clearances(kinematics.joint_positions(qs, check=False), boxes)
    distance = np.linalg.norm(kinematics.forward_kinematics(qs, check=False) - targets, axis=1)
    return KinematicRun(t=t, q=qs, clearance=np.min(list(gaps.values()), axis=0),
                        link_clearance=np.min([gaps[name] for name in LINK_PARTS], axis=0),
                        tracking_error=distance - workspace_distance(targets))
