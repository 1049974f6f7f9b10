"""Tests of ivrkit.loop, the student side's closed loop: its stand-in stages, your own stages,
and that the reference's loop (ivrkit.control.follow_target) is the same loop."""

import numpy as np
import pytest

import ivrkit
from ivrkit import control, loop, standins


def truth(sim):
    return lambda images, cameras: sim.truth()


def test_without_stages_the_simulators_stand_ins_run_it_and_say_so():
    with ivrkit.Sim(image_size=32) as sim:
        run = loop.follow_target(sim, 3.0, progress=False)
    assert run.stages == {"observe": "the simulator's end effector, target and box",
                          "controller": "the simulator's inverse kinematics"}
    gap = np.linalg.norm(run.end_effector - run.target, axis=1)
    assert gap[-1] < gap[0] - 1.0, f"the stand-ins' arm did not close in: {gap[0]:.2f} -> {gap[-1]:.2f} m"


def test_your_controller_runs_the_same_in_the_student_loop_as_in_the_reference_loop():
    # Only the end effector's prediction (pybullet's link state against the reference's FK) and
    # the tracks' velocity differ; on the simulator's truth every estimate is accepted, so the
    # runs agree to pybullet's single precision.
    def proportional(tick):
        return np.linalg.pinv(standins.jacobian(tick.q)) @ (2.0 * (tick.goal - tick.end_effector))
    runs = []
    for follow in (loop.follow_target, control.follow_target):
        with ivrkit.Sim(image_size=32) as sim:
            runs.append(follow(sim, 2.0, observe=truth(sim), controller=proportional,
                               q_start=[0, 0.3, 0.3, 0.3], progress=False))
    student, reference = runs
    assert student.stages == reference.stages == {"observe": "your lambda",
                                                  "controller": "your proportional"}
    np.testing.assert_allclose(student.q, reference.q, atol=1e-4)
    np.testing.assert_allclose(student.end_effector, reference.end_effector, atol=1e-3)


def test_the_reference_loop_is_this_loop_with_its_stages():
    assert control.ControlConfig is loop.ControlConfig and control.Run is loop.Run
    assert control.Tick is loop.Tick and control.KEEP_OUT == loop.KEEP_OUT
    with ivrkit.Sim(image_size=200) as sim:
        run = control.follow_target(sim, 0.3, progress=False)
    assert isinstance(run, loop.Run)
    assert run.stages == {"observe": "the kit's vision.observe",
                          "controller": "the kit's pinv_controller"}


def test_keep_out_moves_the_goal_your_controller_is_given():
    goals = []

    def record(tick):
        goals.append((tick.goal, tick.target, tick.box))
        return np.zeros(4)
    with ivrkit.Sim(image_size=32) as sim:
        loop.follow_target(sim, 0.5, controller=record, keep_out=5.0, progress=False)
    for goal, target, box in goals:
        np.testing.assert_allclose(goal, loop.keep_out(target, box, 5.0))
        assert np.linalg.norm(goal - target) > 0, "a 5 m keep-out must move the goal"


@pytest.mark.parametrize("kwargs, error, match", [
    ({"nullspace": True}, ValueError, r"nullspace=True turns on the reference controller's"),
    ({"controller": 3}, TypeError, r"controller must be callable, got int"),
    ({"speed": 2}, TypeError, r"unexpected keyword 'speed'"),
])
def test_it_refuses_what_it_cannot_run(kwargs, error, match):
    with pytest.raises(error, match=match):
        loop.follow_target(None, 1.0, **kwargs)


def test_an_unfit_controller_is_named_with_its_tick():
    def broken(tick):
        return np.zeros(3)
    with ivrkit.Sim(image_size=32) as sim, pytest.raises(ValueError, match=r"your broken returned shape \(3,\) at tick 0"):
        loop.follow_target(sim, 0.3, controller=broken, progress=False)
