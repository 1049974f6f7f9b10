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

The loop itself, :class:`ControlConfig` and :class:`Run` are the student side's
(:mod:`ivrkit.loop`, in the student kit); this module runs that loop with the reference plugged
in: vision, the pseudo-inverse controller, FK as the end effector's prediction and the
least-squares track (:mod:`ivrkit.control.estimates`).

>>> ControlConfig().rate, ControlConfig(nullspace=True).goal_keep_out
(10.0, 1.7)
"""

from ivrkit import kinematics, vision
from ivrkit.checks import check_number
from ivrkit.control import estimates, stages
from ivrkit.loop import (FALLBACKS, KEEP_OUT, ControlConfig, Run,  # noqa: F401 (named here too)
                         configure, follow_target_signature, check_stages, example_run, run_loop)

# Who runs each stage when follow_target is given none (Run.stages).
_KIT_STAGES = {"observe": "the kit's vision.observe", "controller": "the kit's pinv_controller",
               "forward_kinematics": "the kit's forward_kinematics"}


def follow_target(sim, seconds, *, observe=None, controller=None, forward_kinematics=None,
                  config=None, progress=True, **settings):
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
    forward_kinematics : callable ``(4,) -> (3,)``, optional
        The model of the end effector the loop's filter predicts it with (see
        :func:`ivrkit.loop.follow_target`). Default :func:`ivrkit.kinematics.forward_kinematics`.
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

    >>> import numpy as np
    >>> from ivrkit import kinematics
    >>> def proportional(tick):
    ...     return np.linalg.pinv(kinematics.jacobian(tick.q)) @ (2.0 * (tick.goal - tick.end_effector))
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     run = follow_target(sim, 0.5, controller=proportional, q_start=[0, 0.3, 0.3, 0.3],
    ...                         observe=lambda images, cameras: sim.truth(), progress=False)
    >>> run.stages
    {'observe': 'your lambda', 'controller': 'your proportional', 'forward_kinematics': "the kit's forward_kinematics"}
    >>> follow_target(None, 1.0, speed=2)
    Traceback (most recent call last):
    ...
    TypeError: follow_target() got an unexpected keyword 'speed'; the settings are ControlConfig's fields: kp, kd, damping, rate, command_rate, velocity_window, gate, patience, nullspace, avoid_gain, avoid_softness, keep_out, fallback, q_start
    """
    config = configure(config, settings, "follow_target")
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    check_stages(observe, controller, forward_kinematics)
    if controller is not None and config.nullspace:
        raise ValueError("nullspace=True turns on the kit controller's null-space term; with a "
                         "controller of your own, add the term in it (keep_out still applies)")
    labels = {"observe": _KIT_STAGES["observe"] if observe is None
              else stages.describe_stage(observe),
              "controller": stages.describe_stage(controller or stages.pinv_controller),
              "forward_kinematics": _KIT_STAGES["forward_kinematics"] if forward_kinematics is None
              else stages.describe_stage(forward_kinematics)}
    return run_loop(sim, seconds, config, sense=_look if observe is None else _observer(observe),
                    controller=controller or stages.kit_controller(config), labels=labels,
                    forward_kinematics=forward_kinematics or _forward_kinematics,
                    track=estimates._Track,
                    progress=progress)


follow_target.__signature__ = follow_target_signature()


def _look(sim):
    """The kit's vision on each image where it was drawn (vision.look): the same numbers as
    ``vision.observe(sim.render(), sim.cameras)``, both cameras' at once."""
    return vision.look(sim)[1]


def _observer(observe):
    return lambda sim: observe(sim.render(), sim.cameras)


def _forward_kinematics(q):
    return kinematics.forward_kinematics(q, check=False)
