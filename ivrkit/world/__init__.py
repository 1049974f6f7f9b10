"""The world a student works in: the motions, paths, light and configurations a course may vary.

The modules, in the order a world is made:

- :mod:`ivrkit.world.parts` — its parts, each callable in time: :class:`JointSignals`,
  :class:`Orbit`, :class:`LightSweep`;
- :mod:`ivrkit.world.arm` — the arm's kinematics as the simulator computes them (pybullet's
  link states, Jacobian and inverse kinematics: never the kit's answers);
- :mod:`ivrkit.world.invariants` — what every world must satisfy, measured with margins
  (:func:`world_invariants`); :mod:`ivrkit.world.predict`, the cheap kinematic loop that
  predicts whether avoiding the box matters (:func:`kinematic_follow`);
- :mod:`ivrkit.world.visibility` — what each camera sees of the arm, the target and the box,
  by ray-casting (for the invariants of the configurations, of the target's view and of a
  hidden sphere, and for when the predictor's vision finds the box);
- :mod:`ivrkit.world.draw` — the ranges a student's world is drawn from, and the drawing;
- :mod:`ivrkit.world.model` — :class:`World`, with :meth:`World.original` (the report's world,
  the default everywhere) and :meth:`World.for_student` (a seeded variant).

This package lists the names a world is made of; the invariants, the predictor and the drawing
are imported from their modules (they start a pybullet client of their own, so ``import ivrkit``
leaves them until a student's world is drawn or checked). They use only the simulator, so the
student kit (which holds no answer) draws the same world for an id as the grader does.

>>> World.original().name
'original'
"""

from ivrkit.world.model import REPORT_CONFIGURATIONS, World
from ivrkit.world.parts import JointSignals, LightSweep, Orbit

__all__ = ["REPORT_CONFIGURATIONS", "JointSignals", "LightSweep", "Orbit", "World"]
