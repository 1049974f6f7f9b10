"""What one run of the closed loop recorded (:class:`Run`), and a made-up one for trying plots
(:func:`example_run`).

>>> example_run(5).q.shape
(5, 4)
"""

import dataclasses
from dataclasses import dataclass

import numpy as np

from ivrkit import geometry, trajectories
from ivrkit.checks import check_int, check_number
from ivrkit.clearance import arm_clearance, part_clearances
from ivrkit.loop.config import ControlConfig
from ivrkit.workspace import workspace_distance
from ivrkit.world import arm

# Who ran each stage of a made-up run (example_run): nobody.
_MADE_UP = {stage: "made up (example_run)" for stage in ("observe", "controller",
                                                          "forward_kinematics")}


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
        :func:`ivrkit.clearance.part_clearances`).
    joints : (n, 4) float, radians
        The true (measured) joint angles.
    end_effector_seen : (n,) bool
        Whether ``end_effector_estimate`` came from vision (else from the ``fallback``).
    config : ControlConfig
    stages : dict str -> str
        Who ran each stage: ``{"observe": ..., "controller": ..., "forward_kinematics": ...}``,
        e.g. ``"your controller"`` or ``"the simulator's inverse kinematics"``
        (:func:`ivrkit.loop.describe_stage`), for figure titles; empty where nobody said.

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
    stages: dict = dataclasses.field(default_factory=dict)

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
               config=ControlConfig(), stages=dict(_MADE_UP))
