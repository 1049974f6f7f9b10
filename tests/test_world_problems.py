"""Every generated world poses the report's problems (issue 23, item 1), measured on worlds of
courses used nowhere else: q3 passes ±π/2 in task 2.1's 30 s, a sphere hides behind another,
the target leaves the workspace, option 4.1's q1 passes ±π in notebook 08's 30 s; and the
box's threat is real: in the closed loop with vision at 800 px, links 2/3 come within 0.3 m
of the box without avoidance and the null-space term alone adds at least 0.3 m."""

import functools

import numpy as np
import pytest

import ivrkit
from ivrkit.control import follow_target
from ivrkit.workspace import workspace_distance
from ivrkit.world import World, invariants, visibility

#: Courses nobody else draws from (the drawn worlds are new to every other test).
COURSE = "k7f2-problems-qx"
LOOP_COURSE = "m3v9-realloop-zt"
STUDENTS = [f"p{k:05d}" for k in range(24)]
LOOP_STUDENTS = [f"r{k:05d}" for k in range(12)]
LINKS = ("link2", "green", "link3")


@functools.lru_cache(maxsize=None)
def world_of(student_id, course=COURSE):
    return World.for_student(student_id, course=course)


@pytest.mark.parametrize("student_id", STUDENTS)
def test_q3_comes_near_both_singular_angles_in_task_2_1s_30_seconds(student_id):
    world = world_of(student_id)
    q3 = world.sinusoidal_joints(np.linspace(0.0, 30.0, 3001))[:, 2]
    for side in (1.0, -1.0):
        nearest = float(np.min(np.abs(q3 - side * np.pi / 2)))
        assert nearest <= 0.05, (f"{world}: expected q3 within 0.05 rad of {side:+.0f}·π/2 in "
                                 f"30 s, came {nearest:.3f} rad")


@pytest.mark.parametrize("student_id", STUDENTS)
def test_joint_1_passes_both_half_turns_in_notebook_08s_30_seconds(student_id):
    world = world_of(student_id)
    q1 = world.joint1_moving(np.linspace(0.0, 30.0, 3001))[:, 0]
    for side in (1.0, -1.0):
        nearest = float(np.min(np.abs(q1 - side * np.pi)))
        assert nearest <= 0.05, (f"{world}: expected q1 within 0.05 rad of {side:+.0f}·π in "
                                 f"30 s, came {nearest:.3f} rad")


@pytest.mark.parametrize("student_id", STUDENTS)
def test_a_sphere_hides_behind_the_arm_in_one_camera(student_id):
    world = world_of(student_id)
    shown = visibility.hidden_fraction(world.sinusoidal_joints(np.arange(0.0, 30.01, 0.25)))
    assert shown.min() <= invariants.HIDDEN, (
        f"{world}: expected some sphere at most {invariants.HIDDEN:.0%} visible in one camera "
        f"in 30 s, the least was {shown.min():.0%}")


@pytest.mark.parametrize("student_id", STUDENTS)
def test_the_target_leaves_the_workspace_for_part_of_its_period(student_id):
    world = world_of(student_id)
    orbit = world.target_position
    out = np.mean(workspace_distance(orbit(np.linspace(0, orbit.period, 400))) > 0)
    assert 0.05 <= out <= 0.5, f"{world}: expected 5-50 % of the period out of reach, got {out:.0%}"


def test_the_report_world_poses_its_own_problems():
    world = World.original()
    t = np.linspace(0.0, 30.0, 3001)
    assert np.isclose(world.sinusoidal_joints(t)[:, 2], np.pi / 2).any()
    assert np.isclose(world.joint1_moving(t)[:, 0], -np.pi).any()
    assert visibility.hidden_fraction(world.sinusoidal_joints(np.arange(0, 30.01, 0.25))).min() \
        <= invariants.HIDDEN


@pytest.mark.parametrize("student_id", LOOP_STUDENTS)
def test_the_box_threatens_and_the_null_space_avoids_it_in_the_loop_with_vision(student_id):
    world = world_of(student_id, LOOP_COURSE)
    links, tracking = {}, {}
    for nullspace in (False, True):
        with ivrkit.Sim(world=world) as sim:  # 800 px images: the kit's vision in the loop
            run = follow_target(sim, invariants.APPROACH_WINDOW[1], nullspace=nullspace,
                                keep_out=0.0, progress=False)
        late = run.t >= invariants.APPROACH_WINDOW[0] - 1e-9
        parts = run.part_clearances()
        links[nullspace] = min(float(np.min(parts[name][late])) for name in LINKS)
        tracking[nullspace] = run.rms_tracking_error(after=3.0)
    assert links[False] <= invariants.CLOSE_APPROACH, (
        f"{world}: expected links 2/3 within {invariants.CLOSE_APPROACH} m of the box without "
        f"avoidance, came {links[False]:.3f} m")
    assert links[True] - links[False] >= invariants.NULLSPACE_GAIN, (
        f"{world}: expected the null space to add >= {invariants.NULLSPACE_GAIN} m to links "
        f"2/3's closest approach, got {links[False]:.3f} -> {links[True]:.3f} m")
    assert tracking[True] <= tracking[False] + invariants.TRACKING_SLACK, (
        f"{world}: expected tracking within {invariants.TRACKING_SLACK} m of the plain run's, "
        f"got {tracking}")
