"""Tests of ivrkit.control.stages and the pluggable loop: Tick, the kit's controller as a stage,
your own observe and controller stages in follow_target, and the errors they get."""

import dataclasses
import functools
import inspect

import numpy as np
import pytest

import ivrkit
from ivrkit import control, kinematics, vision
from ivrkit.coursework import student_stage


def truth_observer(sim, target=None):
    """An observe stage that reads the simulator's truth (tests only), optionally a fixed target."""
    def observe(images, cameras):
        truth = sim.truth()
        return {"end_effector": truth.end_effector,
                "target": truth.target if target is None else target, "box": truth.box}
    return observe


# --- Tick --------------------------------------------------------------------------------------

def test_tick_fills_in_its_defaults_and_is_read_only():
    tick = control.Tick(q=[0.1, 0.2, 0.3, 0.4], end_effector=[0, 0, 9], target=[1, 2, 3], t=2.5)
    np.testing.assert_array_equal(tick.goal, [1, 2, 3])
    np.testing.assert_array_equal(tick.recent_t, [2.5])
    np.testing.assert_array_equal(tick.recent_target, [[1, 2, 3]])
    assert tick.box is None and tick.dt == 0.1
    with pytest.raises(ValueError, match="read-only"):
        tick.q[0] = 1.0


def test_tick_copies_what_it_is_given():
    q = np.zeros(4)
    tick = control.Tick(q=q, end_effector=[0, 0, 9], target=[1, 2, 3])
    q[0] = 1.0
    assert tick.q[0] == 0.0, "the tick must hold a copy, not the loop's own array"


@pytest.mark.parametrize("fields, error, match", [
    ({"q": [0, 0, 0]}, ValueError, r"q must have shape \(4,\), got \(3,\)"),
    ({"q": [0, 2.0, 0, 0]}, ValueError, r"q\[1\]=2.0 is outside joint 2's limits"),
    ({"target": [0, np.nan, 0]}, ValueError, r"target must be finite"),
    ({"dt": 0.0}, ValueError, r"dt must be > 0, got 0.0"),
    ({"recent_t": [0.0, 0.1], "recent_target": [[0, 0, 0]]}, ValueError,
     r"recent_target must have shape \(2, 3\), got \(1, 3\)"),
    ({"recent_t": []}, ValueError, r"recent_t must hold at least one time"),
    ({"box": "here"}, TypeError, r"box must be an array of numbers with shape \(3,\), got str"),
])
def test_tick_refuses_bad_fields(fields, error, match):
    base = {"q": np.zeros(4), "end_effector": [0, 0, 9], "target": [1, 0, 8]}
    with pytest.raises(error, match=match):
        control.Tick(**{**base, **fields})


# --- the kit's controller as a stage -----------------------------------------------------------

def test_pinv_controller_defaults_are_control_configs():
    defaults = {name: p.default for name, p in
                inspect.signature(control.pinv_controller).parameters.items() if name != "tick"}
    config = control.ControlConfig()
    for name, value in defaults.items():
        assert getattr(config, name) == value, (
            f"pinv_controller's {name}={value!r}, ControlConfig's {getattr(config, name)!r}")


def test_pinv_controller_is_the_control_law():
    rng = np.random.default_rng(12)
    limits = np.asarray(ivrkit.geometry.JOINT_LIMITS)
    for _ in range(10):
        q = rng.uniform(limits[:, 0] + 0.2, limits[:, 1] - 0.2)
        x_e, goal, target = rng.normal(size=(3, 3))
        times = np.sort(rng.uniform(0, 1, 5))
        velocity = rng.normal(size=3)
        recent = target + (times - times[-1])[:, None] * velocity
        tick = control.Tick(q=q, end_effector=x_e, target=target, goal=goal,
                            recent_t=times, recent_target=recent, t=times[-1])
        expected = control.joint_velocity(q, x_e, goal, velocity, kp=2.0, kd=0.5, damping=0.2)
        np.testing.assert_allclose(control.pinv_controller(tick, kp=2.0, kd=0.5, damping=0.2),
                                   expected, atol=1e-9)


def test_pinv_controller_refuses_what_is_not_a_tick():
    with pytest.raises(TypeError, match="tick must be an ivrkit.control.Tick, got dict"):
        control.pinv_controller({"q": np.zeros(4)})


def test_stages_are_named_for_figure_titles():
    def controller(tick):
        return np.zeros(4)

    class Mine:
        def __call__(self, tick):
            return np.zeros(4)

    assert control.describe_stage(controller) == "your controller"
    assert control.describe_stage(Mine()) == "your Mine"
    assert control.describe_stage(lambda tick: 0) == "your lambda"
    assert control.describe_stage(functools.partial(controller)) == "your controller"
    assert control.describe_stage(control.pinv_controller) == "the kit's pinv_controller"
    assert control.describe_stage(vision.observe) == "the kit's observe"
    kit = student_stage("99_nowhere", "controller", reference=control.pinv_controller, folder="/")
    assert control.describe_stage(kit) == "the kit's pinv_controller"
    mine = dataclasses.replace(kit, function=controller, mine=True)
    assert control.describe_stage(mine) == "your controller"


def test_observe_with_the_kits_functions_sees_what_observe_sees():
    with ivrkit.Sim(image_size=800) as sim:
        sim.set_joints([0.3, 0.4, -0.3, 0.6])
        images, cameras = sim.render(), sim.cameras
    seen = vision.observe(images, cameras)
    stage = control.observe_with()
    parts = stage(images, cameras)
    for name in ("end_effector", "target", "box"):
        np.testing.assert_allclose(parts[name], getattr(seen, name), atol=1e-9, err_msg=name)
    mine = control.observe_with(locate_target=lambda images, cameras: None)
    assert mine.label == "the kit's locate_spheres, your lambda, the kit's locate_box"
    assert mine(images, cameras)["target"] is None
    with pytest.raises(TypeError, match="locate_box must be callable, got int"):
        control.observe_with(locate_box=3)


# --- your stages in the loop -------------------------------------------------------------------

def test_the_default_stages_are_the_kits_law_passed_explicitly():
    runs = []
    for stages in ({}, {"controller": control.pinv_controller, "observe": vision.observe}):
        with ivrkit.Sim(image_size=800) as sim:  # vision's templates want 800 px
            # 0.8 s at the default 10 Hz: 8 vision ticks, vision at every tick
            runs.append(control.follow_target(sim, 0.8, progress=False, **stages))
    default, explicit = runs
    assert np.isfinite(default.target_estimate[1:]).all(), "vision should see the target"
    for field in ("q", "end_effector", "end_effector_estimate", "target_estimate", "box_estimate",
                  "joints"):
        np.testing.assert_array_equal(getattr(default, field), getattr(explicit, field),
                                      err_msg=field)
    assert default.stages == {"observe": "the kit's vision.observe",
                              "controller": "the kit's pinv_controller",
                              "forward_kinematics": "the kit's forward_kinematics"}
    assert explicit.stages == {"observe": "the kit's observe",
                               "controller": "the kit's pinv_controller",
                               "forward_kinematics": "the kit's forward_kinematics"}


def test_a_proportional_controller_reaches_a_static_target():
    goal = np.array([2.0, 1.0, 7.0])  # 5.1 m from joints 2/3: reachable

    def proportional(tick):
        J = kinematics.jacobian(tick.q)
        return J.T @ np.linalg.solve(J @ J.T + 0.1 * np.eye(3), 2.0 * (tick.goal - tick.end_effector))

    with ivrkit.Sim(image_size=32) as sim:
        run = control.follow_target(sim, 4.0, controller=proportional,
                                    observe=truth_observer(sim, goal), progress=False)
    gap = np.linalg.norm(run.end_effector[-1] - goal)
    assert gap < 0.05, f"expected the end effector within 0.05 m of a static goal, got {gap:.3f} m"
    assert run.stages["controller"] == "your proportional"
    assert "your proportional" in repr(run)


def test_a_controller_with_memory_sees_every_tick_in_order():
    seen = []

    def remembering(tick):
        seen.append((tick.t, tick.dt, len(tick.recent_t)))
        return np.zeros(4)

    with ivrkit.Sim(image_size=32) as sim:
        run = control.follow_target(sim, 1.0, controller=remembering, observe=truth_observer(sim),
                                    velocity_window=3, progress=False)
    np.testing.assert_allclose([t for t, _, _ in seen], run.t)
    assert {dt for _, dt, _ in seen} == {0.1}
    assert [k for _, _, k in seen] == [1, 2, 3] + [3] * (len(seen) - 3)
    np.testing.assert_array_equal(run.q, np.zeros_like(run.q))


def test_keep_out_moves_the_goal_the_controller_is_given():
    goals = []

    def recording(tick):
        goals.append((tick.goal, tick.target, tick.box))
        return np.zeros(4)

    with ivrkit.Sim(image_size=32) as sim:
        control.follow_target(sim, 0.3, controller=recording, observe=truth_observer(sim),
                              keep_out=3.0, progress=False)
    for goal, target, box in goals:
        np.testing.assert_allclose(goal, control.keep_out(target, box, 3.0))
        assert np.linalg.norm(goal - target) > 0.1, "3 m keep-out should move the goal"


@pytest.mark.parametrize("returned, error, match", [
    (np.zeros(3), ValueError,
     r"your bad returned shape \(3,\) at tick 0 \(t = 0.00 s\); it must return the joint "
     r"velocity, shape \(4,\)"),
    (None, ValueError, r"your bad returned None at tick 0 .*a missing return\?"),
    (np.array([0, np.inf, 0, 0]), ValueError, r"your bad returned .* at tick 0 .*must be finite"),
    ("fast", TypeError, r"your bad returned a value of type str at tick 0"),
    (object(), TypeError, r"your bad returned a value of type object at tick 0"),
])
def test_a_bad_joint_velocity_is_refused_naming_the_controller_and_tick(returned, error, match):
    def bad(tick):
        return returned

    with ivrkit.Sim(image_size=32) as sim:
        with pytest.raises(error, match=match):
            control.follow_target(sim, 0.5, controller=bad, observe=truth_observer(sim),
                                  progress=False)


def test_a_bad_observation_is_refused_naming_the_stage_and_tick():
    with ivrkit.Sim(image_size=32) as sim:
        with pytest.raises(TypeError, match=r"observe \(your lambda\) at tick 0 returned no 'box'"):
            control.follow_target(sim, 0.3, observe=lambda images, cameras: {
                "end_effector": None, "target": None}, progress=False)
        with pytest.raises(ValueError, match=r"observe \(your lambda\) at tick 0: target must "
                                             r"have shape \(3,\), got \(2,\)"):
            control.follow_target(sim, 0.3, observe=lambda images, cameras: {
                "end_effector": None, "target": [1.0, 2.0], "box": None}, progress=False)


def test_stages_must_be_callable_and_the_null_space_term_yours():
    with ivrkit.Sim(image_size=32) as sim:
        with pytest.raises(TypeError, match="controller must be callable, got str"):
            control.follow_target(sim, 0.3, controller="pinv")
        with pytest.raises(TypeError, match="observe must be callable, got int"):
            control.follow_target(sim, 0.3, observe=3)
        with pytest.raises(ValueError, match="nullspace=True turns on the kit controller's"):
            control.follow_target(sim, 0.3, controller=control.pinv_controller, nullspace=True)


def test_follow_targets_signature_lists_the_stages_and_every_setting():
    parameters = inspect.signature(control.follow_target).parameters
    fields = [f.name for f in dataclasses.fields(control.ControlConfig)]
    assert list(parameters)[:7] == ["sim", "seconds", "observe", "controller",
                                    "forward_kinematics", "config", "progress"]
    assert list(parameters)[7:] == fields
