"""A cheap predictor of notebook 07's runs: the simulator's own inverse kinematics, no physics.

:func:`kinematic_follow` follows the true target from q = 0 on a perfect arm (the arm is where
it is put), tick by tick, with pybullet's inverse kinematics (:mod:`ivrkit.world.arm`), and
optionally steps the joints up the gradient of the links' clearance from the box before each
solve, so that the solve keeps the end effector on its goal and the step moves only what the
end effector does not need: the null space. It takes a fraction of a second, so
:meth:`ivrkit.World.for_student` can predict, for every draw, how close links 2 and 3 come to
the box with and without avoidance; the real loop (pybullet's physics, vision and the
students' controllers) is measured against it by the tests and the benchmark.

It uses the simulator and nothing of the kit's answers (no forward kinematics of the kit's,
no pseudo-inverse, no control law), so a student's laptop draws the same world as the grader.

>>> from ivrkit.world import World
>>> world = World.original()
>>> run = kinematic_follow(world.target_position, world.box_position, seconds=2.0)
>>> run.q.shape, round(float(run.clearance.min()), 1)
((20, 4), 1.5)
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_number
from ivrkit.clearance import box_offset, part_clearances
from ivrkit.workspace import workspace_distance
from ivrkit.world import arm

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)
#: The parts of the arm that make up "links 2 and 3" (the elbow's sphere joins them).
LINK_PARTS = ("link2", "green", "link3")
#: Where the clearance's gradient samples links 2 and 3: fractions along each.
_ALONG = np.linspace(0.0, 1.0, 6)
_STEP = 1e-3  # rad: the central differences of the clearance's gradient


@dataclass(frozen=True, repr=False)
class KinematicRun:
    """A predicted run, one row per tick.

    Attributes
    ----------
    t : (n,) float, s
    q : (n, 4) float, radians
        The joint angles (here the commanded ones are the actual ones).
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


def kinematic_follow(target, box, *, seconds=20.0, nullspace=False, rate=10.0, kp=2.5,
                     avoid_gain=1.5, avoid_softness=0.3):
    """Follow ``target`` from q = 0 with pybullet's inverse kinematics; measure the clearance.

    At each tick :math:`t_k` the end effector's goal is where the target goes next, less what
    is left of the present miss after a decay of :math:`e^{-k_p \\Delta t}`:

    .. math::

        g_k = p(t_{k+1}) + e^{-k_p \\Delta t}\\,(x(q_k) - p(t_k)), \\qquad
        q_{k+1} = \\mathrm{IK}(g_k \\mid \\text{from } q_k + \\Delta t\\, k_0 \\nabla_q w(q_k))

    with :math:`w` the smooth minimum (softness :math:`\\sigma`) of the gaps between the box and
    points along links 2 and 3 and its gradient by central differences of pybullet's link
    states; without ``nullspace`` the solve starts from :math:`q_k` itself.

    Parameters
    ----------
    target, box : callable t -> (3,) or (n, 3) float, m
        The target's and the box's positions (e.g. a world's ``target_position``).
    seconds : float, > 0
    nullspace : bool
        Step up the clearance's gradient before each solve.
    rate : float, Hz
        Ticks per second.
    kp : float, 1/s
        How fast a miss decays.
    avoid_gain, avoid_softness : float, rad/s per m and m
        :math:`k_0` and :math:`\\sigma` (as ``ControlConfig``'s ``avoid_gain`` and
        ``avoid_softness``).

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
    dt = 1 / rate
    t = np.arange(max(1, round(seconds * rate))) * dt
    goals = np.asarray(target(np.append(t, t[-1] + dt)), dtype=float)
    boxes = np.asarray(box(t), dtype=float)
    decay = np.exp(-kp * dt)
    q = np.zeros(4)
    rows = []
    for k in range(len(t)):
        rows.append(q)
        miss = arm.end_effector(q) - goals[k]
        start = q + dt * avoid_gain * _clearance_gradient(q, boxes[k], avoid_softness) if (
            nullspace) else q
        q = arm.inverse_kinematics(goals[k + 1] + decay * miss, start)
    return _measured(t, np.array(rows), goals[:-1], boxes)


def _clearance_gradient(q, box, softness):
    """``(4,)``: the gradient in q of the smooth minimum gap of links 2 and 3 to ``box``, m/rad."""
    rows = np.vstack([q + _STEP * np.eye(4), q - _STEP * np.eye(4)])
    at = arm.sphere_positions(rows)
    points = np.stack([at["blue"] + s * (at["green"] - at["blue"]) for s in _ALONG]
                      + [at["green"] + s * (at["red"] - at["green"]) for s in _ALONG[1:-1]], axis=1)
    radii = np.repeat(geometry.LINK_RADII[1:], [len(_ALONG), len(_ALONG) - 2])
    gaps = np.linalg.norm(box_offset(points.reshape(-1, 3), box), axis=1).reshape(
        points.shape[:2]) - radii
    nearest = gaps.min(axis=1)
    smooth = nearest - softness * np.log(
        np.exp(-(gaps - nearest[:, None]) / softness).sum(axis=1))
    return (smooth[:4] - smooth[4:]) / (2 * _STEP)


def rescore(run, target, box):
    """``run`` with its clearances and tracking error measured against ``box`` and ``target``.

    The arm's motion without avoidance does not depend on the box, so one plain run serves
    every box drawn for a target.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> run = kinematic_follow(world.target_position, world.target_position, seconds=1.0)
    >>> round(float(rescore(run, world.target_position, world.box_position).clearance.min()), 1)
    1.8
    """
    return _measured(run.t, run.q, target(run.t), box(run.t))


def _measured(t, qs, targets, boxes):
    spheres = arm.sphere_positions(qs)
    gaps = part_clearances(spheres, boxes)
    distance = np.linalg.norm(spheres["red"] - targets, axis=1)
    return KinematicRun(t=t, q=qs, clearance=np.min(list(gaps.values()), axis=0),
                        link_clearance=np.min([gaps[name] for name in LINK_PARTS], axis=0),
                        tracking_error=distance - workspace_distance(targets))
