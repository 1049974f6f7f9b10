"""Control: make the end effector follow the orange sphere that the cameras see.

The modules, in the order the loop uses them:

- :mod:`ivrkit.control.pinv` — the damped pseudo-inverse, the null-space projector and the
  control law (:func:`damped_pinv`, :func:`nullspace_projector`, :func:`joint_velocity`);
- :mod:`ivrkit.control.nullspace` — the secondary task: keep links 2 and 3 away from the box
  (:func:`avoidance_velocity`, :func:`link_points`, :func:`keep_out`);
- :mod:`ivrkit.control.estimates` — vision's estimates filtered tick by tick (:func:`slope`);
- :mod:`ivrkit.control.stages` — the loop's pluggable stages: what the controller is given
  (:class:`Tick`), the kit's controller (:func:`pinv_controller`), an observe stage from your
  own vision functions (:func:`observe_with`), and who ran what (:func:`describe_stage`);
- :mod:`ivrkit.control.loop` — the closed loop (:func:`follow_target`, :class:`ControlConfig`,
  :class:`Run`).

This package lists their public names.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=200) as sim:
...     run = follow_target(sim, 0.3, kp=2.0, progress=False)
>>> run.config.kp
2.0
"""

from ivrkit.control.estimates import slope
from ivrkit.control.loop import FALLBACKS, KEEP_OUT, ControlConfig, Run, example_run, follow_target
from ivrkit.control.nullspace import avoidance_velocity, keep_out, link_points
from ivrkit.control.pinv import damped_pinv, joint_velocity, nullspace_projector
from ivrkit.control.stages import (Tick, VisionStage, describe_stage, kit_controller,
                                   observe_with, pinv_controller, tracking_controller)

__all__ = ["FALLBACKS", "KEEP_OUT", "ControlConfig", "Run", "Tick", "VisionStage",
           "avoidance_velocity", "damped_pinv", "describe_stage", "example_run",
           "follow_target", "joint_velocity", "keep_out", "kit_controller", "link_points",
           "nullspace_projector", "observe_with", "pinv_controller", "slope",
           "tracking_controller"]
