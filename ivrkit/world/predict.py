"""A cheap predictor of notebook 07's runs: the simulator's own inverse kinematics, no physics.

:func:`kinematic_follow` follows the true target from q = 0 on a perfect arm (the arm is where
it is put), tick by tick, with pybullet's inverse kinematics (:mod:`ivrkit.world.arm`). With
``nullspace`` it then searches the arm's one self-motion: the elbow swung about the axis from
the shoulder to the goal (every such swing leaves the end effector where it is), by a step
either way, each put by pybullet's IK (the elbow's link to its swung place, then the end
effector back on its goal), and keeps the pose whose links 2 and 3 are clearest of the box. It
takes a fraction of a second, so :meth:`ivrkit.World.for_student` can predict, for every draw,
how close links 2 and 3 come to the box with and without avoidance; the real loop (pybullet's
physics, vision and the students' controllers) is measured against it by the tests and the
benchmark.

It uses the simulator and nothing of the kit's answers (no forward kinematics of the kit's, no
Jacobian, pseudo-inverse or gradient, no control law), so a student's laptop draws the same
world as the grader.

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
from ivrkit.world import arm, visibility

#: The parts of the arm that make up "links 2 and 3" (the elbow's sphere joins them).
LINK_PARTS = ("link2", "green", "link3")
#: How much of the box each camera must see, past the arm and the target, before the
#: null-space run avoids it.
BOX_SEEN = 0.5
#: How fast the null-space run swings the elbow about the shoulder–goal axis, at most, rad/s.
SWING_RATE = 2.0
_ELBOW_ITERATIONS = 10
#: Where :func:`_link_gaps` samples links 2 and 3 (fractions along each), and the radii there:
#: link 2's, link 3's, then the elbow's sphere.
_ALONG = np.linspace(0.0, 1.0, 8)
_ALONG_RADII = np.concatenate([np.full(8, geometry.LINK_RADII[1]), np.full(8, geometry.LINK_RADII[2]),
                               [geometry.SPHERE_RADII["green"]]])
_REACH_SLACK = 0.01  # m: how much further from the goal a swung pose may end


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
                     swing_rate=SWING_RATE, start=(0.0, 0.0, 0.0, 0.0)):
    """Follow ``target`` from q = 0 with pybullet's inverse kinematics; measure the clearance.

    At each tick :math:`t_k` the end effector's goal is where the target goes next, less what
    is left of the present miss after a decay of :math:`e^{-k_p \\Delta t}`:

    .. math::

        g_k = p(t_{k+1}) + e^{-k_p \\Delta t}\\,(x(q_k) - p(t_k)), \\qquad
        q_{k+1} = \\mathrm{IK}(g_k \\mid \\text{from } q_k)

    and with ``nullspace``, :math:`q_{k+1}` is then the clearest (links 2 and 3 from the box
    at :math:`t_k`) of itself and the two poses with the elbow swung by
    :math:`\\pm\\omega\\,\\Delta t` about the shoulder–goal axis that still reach the goal;
    from the first tick on which the box shows at least :data:`BOX_SEEN` of itself in both
    cameras (:func:`ivrkit.world.visibility.box_visible`), as vision must find it before the
    null-space term can act (its track then carries it through passing occlusions).

    Parameters
    ----------
    target, box : callable t -> (3,) or (n, 3) float, m
        The target's and the box's positions (e.g. a world's ``target_position``).
    seconds : float, > 0
    nullspace : bool
        Swing the elbow away from the box where that keeps the goal.
    rate : float, Hz
        Ticks per second.
    kp : float, 1/s
        How fast a miss decays.
    swing_rate : float, > 0, rad/s
        :math:`\\omega`, the fastest the elbow swings.
    start : (4,) float, radians
        Where the arm starts (the loops' ``q_start``).

    Returns
    -------
    KinematicRun

    Raises
    ------
    ValueError
        If ``seconds``, ``rate`` or ``swing_rate`` is not positive.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> run = kinematic_follow(world.target_position, world.box_position, seconds=10.0)
    >>> bool(run.tracking_error[-1] < 0.05)
    True
    """
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    rate = check_number("rate", rate, low=0, low_open=True)
    swing_rate = check_number("swing_rate", swing_rate, low=0, low_open=True)
    dt = 1 / rate
    t = np.arange(max(1, round(seconds * rate))) * dt
    goals = np.asarray(target(np.append(t, t[-1] + dt)), dtype=float)
    boxes = np.asarray(box(t), dtype=float)
    decay = np.exp(-kp * dt)
    q = np.asarray(start, dtype=float).reshape(4)
    rows = []
    seen = False
    for k in range(len(t)):
        rows.append(q)
        goal = goals[k + 1] + decay * (arm.end_effector(q) - goals[k])
        seen = seen or (nullspace and visibility.box_visible(q, goals[k], boxes[k]) >= BOX_SEEN)
        q = arm.inverse_kinematics(goal, q)
        if seen:
            q = _clearest_swing(q, goal, boxes[k], swing_rate * dt)
    return _measured(t, np.array(rows), goals[:-1], boxes)


def _clearest_swing(q, goal, box, angle):
    """Of ``q`` and its elbow swung by ``±angle`` about the shoulder–goal axis (then put back on
    ``goal``), the pose whose links 2 and 3 are clearest of ``box``, among those that miss
    ``goal`` by at most :data:`_REACH_SLACK` more than ``q`` does."""
    spheres = arm.sphere_positions(q)
    shoulder = spheres["blue"]
    axis = (goal - shoulder) / max(np.linalg.norm(goal - shoulder), 1e-9)
    poses = [q]
    for turn in (-angle, angle):
        elbow = shoulder + _turned(spheres["green"] - shoulder, axis, turn)
        swung = arm.inverse_kinematics(elbow, q, link=arm.SPHERE_LINKS["green"],
                                       iterations=_ELBOW_ITERATIONS)
        poses.append(arm.inverse_kinematics(goal, swung))
    poses = np.array(poses)
    at = arm.sphere_positions(poses)
    miss = np.linalg.norm(at["red"] - goal, axis=1)
    gaps = _link_gaps(at, box)
    return poses[int(np.argmax(np.where(miss <= miss[0] + _REACH_SLACK, gaps, -np.inf)))]


def _link_gaps(spheres, box):
    """``(n,)``: the gap between the box and links 2 and 3 (with the elbow's sphere), sampled at
    points along them (:data:`_ALONG`; cheaper than the exact :func:`part_clearances`), m."""
    points = np.stack([spheres["blue"] + s * (spheres["green"] - spheres["blue"]) for s in _ALONG]
                      + [spheres["green"] + s * (spheres["red"] - spheres["green"])
                         for s in _ALONG] + [spheres["green"]], axis=1)          # (n, points, 3)
    gaps = np.linalg.norm(box_offset(points.reshape(-1, 3), box), axis=1).reshape(
        points.shape[:2]) - _ALONG_RADII
    return gaps.min(axis=1)


def _turned(vector, axis, angle):
    """``vector`` turned by ``angle`` about the unit ``axis`` (Rodrigues' formula)."""
    cos, sin = np.cos(angle), np.sin(angle)
    return vector * cos + np.cross(axis, vector) * sin + axis * (axis @ vector) * (1 - cos)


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
