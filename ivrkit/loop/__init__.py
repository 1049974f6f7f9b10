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
figure titles. The reference loop, in the instructors' install (not the student kit), is this
loop with the reference's vision, controller and kinematics plugged in.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=32) as sim:
...     run = follow_target(sim, 0.5, progress=False)
>>> run.q.shape, run.stages["controller"]
((5, 4), "the simulator's inverse kinematics")

The loop's modules, in the order the data moves: :mod:`~ivrkit.loop.config` (the settings),
:mod:`~ivrkit.loop.tick` (what the controller gets and gives back), :mod:`~ivrkit.loop.observe`
(the observe stage), :mod:`~ivrkit.loop.tracks` (the filter), :mod:`~ivrkit.loop.goal` (the
goal kept out from the box), :mod:`~ivrkit.loop.run` (the record) and
:mod:`~ivrkit.loop.runner` (the loop).
"""

from ivrkit.loop.config import FALLBACKS, KEEP_OUT, ControlConfig, configure
from ivrkit.loop.goal import keep_out
from ivrkit.loop.observe import (OBSERVED, Labelled, Observer, check_stages, describe_stage,
                                 labelled, observe_with, observed_parts)
from ivrkit.loop.run import Run, example_run
from ivrkit.loop.runner import follow_target, follow_target_signature, run_loop
from ivrkit.loop.tick import Tick, checked_velocity
from ivrkit.loop.tracks import Track

__all__ = ["FALLBACKS", "KEEP_OUT", "OBSERVED", "ControlConfig", "Labelled", "Observer", "Run", "Tick", "Track",
           "check_stages", "checked_velocity", "configure", "describe_stage", "example_run",
           "follow_target", "follow_target_signature", "keep_out", "labelled", "observe_with",
           "observed_parts", "run_loop"]
