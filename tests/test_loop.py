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
                          "controller": "the simulator's inverse kinematics",
                          "forward_kinematics": standins.end_effector.label}
    gap = np.linalg.norm(run.end_effector - run.target, axis=1)
    assert gap[-1] < gap[0] - 1.0, f"the stand-ins' arm did not close in: {gap[0]:.2f} -> {gap[-1]:.2f} m"


def test_your_controller_runs_the_same_in_the_student_loop_as_in_the_reference_loop():
    # Only the tracks' velocity differs; on the simulator's truth every estimate is accepted, so
    # the runs agree to pybullet's single precision.
    def proportional(tick):
        return np.linalg.pinv(standins.jacobian(tick.q)) @ (2.0 * (tick.goal - tick.end_effector))
    runs = []
    for follow in (loop.follow_target, control.follow_target):
        with ivrkit.Sim(image_size=32) as sim:
            runs.append(follow(sim, 2.0, observe=truth(sim), controller=proportional,
                               forward_kinematics=standins.end_effector,
                               q_start=[0, 0.3, 0.3, 0.3], progress=False))
    student, reference = runs
    assert student.stages == reference.stages == {
        "observe": "your lambda", "controller": "your proportional",
        "forward_kinematics": "the simulator's end effector (pybullet's link states)"}
    np.testing.assert_allclose(student.q, reference.q, atol=1e-4)
    np.testing.assert_allclose(student.end_effector, reference.end_effector, atol=1e-3)


def test_the_reference_loop_is_this_loop_with_its_stages():
    assert control.ControlConfig is loop.ControlConfig and control.Run is loop.Run
    assert control.Tick is loop.Tick and control.KEEP_OUT == loop.KEEP_OUT
    with ivrkit.Sim(image_size=200) as sim:
        run = control.follow_target(sim, 0.3, progress=False)
    assert isinstance(run, loop.Run)
    assert run.stages == {"observe": "the kit's vision.observe",
                          "controller": "the kit's pinv_controller",
                          "forward_kinematics": "the kit's forward_kinematics"}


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
    ({"forward_kinematics": "fk"}, TypeError, r"forward_kinematics must be callable, got str"),
])
def test_it_refuses_what_it_cannot_run(kwargs, error, match):
    with pytest.raises(error, match=match):
        loop.follow_target(None, 1.0, **kwargs)


def test_an_unfit_controller_is_named_with_its_tick():
    def broken(tick):
        return np.zeros(3)
    with ivrkit.Sim(image_size=32) as sim, pytest.raises(ValueError, match=r"your broken returned shape \(3,\) at tick 0"):
        loop.follow_target(sim, 0.3, controller=broken, progress=False)


def proportional(tick):
    """Towards the goal from where the loop takes the end effector to be (its tick)."""
    return np.linalg.pinv(standins.jacobian(tick.q)) @ (2.0 * (tick.goal - tick.end_effector))


def test_a_wrong_forward_kinematics_costs_the_tracking():
    # 06's loop with a student's FK that is 0.5 m off in x: vision's red sphere disagrees with it
    # by more than the gate, so it is set aside and the wrong FK steers the arm (the right one
    # sets it aside only while the motors lag the command by more than the gate).
    shift = np.array([0.5, 0.0, 0.0])
    wrong = loop.labelled(lambda q: standins.end_effector(q) + shift, "your forward_kinematics (05)")
    runs = {}
    for name, fk in (("right", standins.end_effector), ("wrong", wrong)):
        with ivrkit.Sim(image_size=32) as sim:
            runs[name] = loop.follow_target(sim, 3.0, observe=truth(sim), controller=proportional,
                                            forward_kinematics=fk, q_start=[0, 0.3, 0.3, 0.3],
                                            progress=False)
    assert runs["wrong"].stages["forward_kinematics"] == "your forward_kinematics (05)"
    seen = {name: run.end_effector_seen.mean() for name, run in runs.items()}
    assert seen["right"] > 0.5 and seen["wrong"] == 0.0, f"vision's end effector accepted: {seen}"
    late = runs["right"].t >= 2.0
    apart = np.linalg.norm(runs["wrong"].end_effector - runs["right"].end_effector, axis=1)[late]
    assert apart.min() > 0.3, f"the wrong FK's end effector came within {apart.min():.2f} m of the right one's"
    error = {name: run.tracking_error()[late].mean() for name, run in runs.items()}
    assert error["wrong"] > error["right"] + 0.1, \
        f"mean tracking error over the last second (m): {error}; expected the wrong FK's 0.1 m larger"


def test_a_forward_kinematics_that_returns_no_position_is_named():
    with ivrkit.Sim(image_size=32) as sim, pytest.raises(
            ValueError, match=r"forward_kinematics \(your <lambda>|forward_kinematics \(your lambda\)"):
        loop.follow_target(sim, 0.2, forward_kinematics=lambda q: q[:2], progress=False)


def _feed(track, estimates, t0=0.0, dt=0.1):
    """The positions a track gives for ``estimates`` (x only, or None), one tick each."""
    used = []
    for k, x in enumerate(estimates):
        estimate = None if x is None else np.array([x, 0.0, 0.0])
        position = track.update(t0 + k * dt, estimate)
        used.append(None if position is None else float(position[0]))
    return used


def test_a_track_sets_a_stray_estimate_aside_and_follows_on():
    track = loop.Track(window=5, gate=0.2, patience=3)
    used = _feed(track, [0.0, 0.1, 0.2, 0.3, 1.5, 0.5, 0.6])   # moving at 1 m/s, one stray
    assert used[4] == pytest.approx(0.4), f"expected the stray set aside for the line's 0.4, got {used}"
    assert used[5:] == pytest.approx([0.5, 0.6]), f"expected the track to follow on, got {used}"


def test_a_track_that_went_wrong_starts_again_where_two_estimates_agree():
    # The object is really at 3.0 from the fourth tick (the track had it wrong before): after
    # `patience` estimates set aside, the first that agrees with the one before it starts the
    # track again, with nothing of the old line in it.
    track = loop.Track(window=5, gate=0.2, patience=3)
    used = _feed(track, [0.0, 0.1, 0.2] + [3.0] * 8)
    assert used[3:6] == pytest.approx([0.3, 0.4, 0.5]), f"expected 3 set aside, got {used}"
    assert used[6:] == pytest.approx([3.0] * 5), f"expected the track to start again at 3.0, got {used}"
    assert track.velocity() == pytest.approx(np.zeros(3)), "expected no velocity left of the old line"


def test_after_patience_a_lone_stray_still_does_not_become_the_track():
    track = loop.Track(window=5, gate=0.2, patience=2)
    # Three strays that disagree with each other, then the object where the line says.
    used = _feed(track, [0.0, 0.1, 0.2, 2.0, -2.0, 4.0, 0.6])
    assert used[3:6] == pytest.approx([0.3, 0.4, 0.5]), f"expected every stray set aside, got {used}"
    assert used[6] == pytest.approx(0.6), f"expected the track kept, got {used}"


def test_estimates_that_jump_about_never_take_the_track_however_long_they_last():
    # The arm across the target: for 1.5 s vision puts the object 0.5-0.7 m off, jumping from
    # tick to tick (every other estimate within the gate of the one before), then sees it again.
    # The jumps are no moving object: the track holds its line through them, then takes the
    # object back where the line says.
    track = loop.Track(window=5, gate=0.2, patience=3)
    truth = [0.1 * k for k in range(25)]
    fooled = [x + (0.6 + 0.09 * (-1) ** k if 5 <= k < 20 else 0.0) for k, x in enumerate(truth)]
    used = _feed(track, fooled)
    assert used == pytest.approx(truth), f"expected the line held through the jumps, got {used}"


def test_estimates_set_aside_that_move_together_take_the_track_with_their_velocity():
    # The track had the object wrong (standing at 0), while it moves at 1 m/s from 3.0: once more
    # than `patience` estimates set aside agree as a moving object, they are the track, line and
    # velocity, and the next estimate is accepted on that line.
    # The loop's own settings (a window shorter than the patience): patience 10, window 5.
    track = loop.Track(window=5, gate=0.2, patience=10)
    moving = [3.0 + 0.1 * k for k in range(14)]
    used = _feed(track, [0.0, 0.0, 0.0] + moving)
    assert used[3:13] == pytest.approx([0.0] * 10), f"expected 10 set aside, got {used}"
    assert used[13:] == pytest.approx(moving[10:]), f"expected the moving estimates taken, got {used}"
    assert track.velocity() == pytest.approx([1.0, 0.0, 0.0]), "expected the new line's velocity"


def test_estimates_at_the_gates_edge_are_used_but_do_not_turn_the_line():
    # Moving at 1 m/s; two estimates 0.15 m ahead (within the 0.2 m gate, beyond half of it):
    # they are where the object is taken to be on their ticks, but the line keeps its velocity.
    track = loop.Track(window=5, gate=0.2, patience=10)
    seen = [0.1 * k + (0.15 if k in (5, 6) else 0.0) for k in range(7)]
    used = _feed(track, seen)
    assert used == pytest.approx(seen), f"expected every estimate used, got {used}"
    assert track.velocity() == pytest.approx([1.0, 0.0, 0.0]), "expected the line's velocity kept"
    assert track.times[-1] == pytest.approx(0.4), "expected the edge estimates kept off the line"


def test_a_line_that_has_predicted_for_long_takes_any_estimate_in_the_gate():
    # The object unseen for a second: the line, 0.4 s long, has predicted 1 s ahead, so an
    # estimate 0.15 m off it (within the gate) renews it.
    track = loop.Track(window=5, gate=0.2, patience=10)
    _feed(track, [0.1 * k for k in range(5)] + [None] * 10)
    assert track.update(1.5, np.array([1.65, 0.0, 0.0])).tolist() == [1.65, 0.0, 0.0]
    assert track.times[-1] == 1.5, f"expected the estimate on the line, got times {track.times}"


def test_near_misses_that_agree_take_the_track_without_waiting_for_patience():
    # The line has drifted 0.25 m ahead of the object (beyond the 0.2 m gate, within twice it):
    # three estimates in a row that agree with each other replace it, not eleven.
    track = loop.Track(window=5, gate=0.2, patience=10)
    seen = [0.1 * k for k in range(5)] + [0.1 * k - 0.25 for k in range(5, 9)]
    used = _feed(track, seen)
    assert used[5:7] == pytest.approx([0.5, 0.6]), f"expected two set aside, got {used}"
    assert used[7:] == pytest.approx(seen[7:]), f"expected the near misses taken, got {used}"
    assert track.velocity() == pytest.approx([1.0, 0.0, 0.0]), "expected their line's velocity"
