"""Fuzz: the closed loop and the recorder never raise, over many generated worlds (issue 24).

Vision must treat a degenerate fit (too few or collinear edge pixels, a sphere cut by the box or
the image border) as "not found", and the loop carry on with its fallback. Here worlds are drawn
with ``World.for_student`` (ids from a seeded generator, in a course no other test uses), at
image sizes from 200 to 800 px, under both lightings, with both robots. In each world:

- the closed loop (:func:`ivrkit.control.follow_target`) runs briefly from a random pose at a
  random time, with and without the null space, following the target itself or kept out;
- the recorder drives the world's motion with every vision entry point the loop and the
  notebooks use observing each tick, then drives the end effector through the box.

Simulated time is what costs, so the runs are short and many; two longer loops follow (about a
minute in all on a 2-core machine). The same worlds at length (40 s loops at 400, 600 and
800 px) are run by hand: see docs/benchmarks.md, "Vision never raises".
"""

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, kinematics, vision
from ivrkit.control import follow_target
from ivrkit.recorder import record_motion

COURSE = "fuzz-issue-24"
_DRAW = np.random.default_rng(24)
#: ``(student id, image size, lighting, robot)`` of each fuzzed world.
WORLDS = [(f"s{_DRAW.integers(1_000_000, 10_000_000)}", int(_DRAW.integers(200, 801)),
           ("fixed", "varying")[i % 2], ("coloured", "black")[i // 2 % 2]) for i in range(10)]
_LOW, _HIGH = geometry.JOINT_LIMITS[:, 0] + 1e-3, geometry.JOINT_LIMITS[:, 1] - 1e-3


def every_entry_point(robot):
    """An ``observe`` for the recorder that runs each vision entry point on the tick's images."""
    def observe(images, cameras):
        for image in images:
            vision.find_spheres(image)
            vision.find_target(image)
            vision.find_box(image)
            vision.match_templates(image)
            if robot == "black":
                vision.find_black_spheres(image)
        spheres = vision.locate_spheres(images, cameras)
        vision.joint_angles(spheres)
        vision.all_joint_angles(spheres)
        vision.locate_spheres_naive(images)
        if robot == "black":
            vision.locate_black_spheres(images, cameras)
        seen = vision.observe(images, cameras)
        return {"red": spheres["red"], "target": vision.locate_target(images, cameras),
                "box": vision.locate_box(images, cameras), "joints": seen.joints}
    return observe


def through_the_box(sim):
    """Joint targets that put the end effector on the box's centre, so links pass through it."""
    q = np.zeros(4)

    def joints(t):
        nonlocal q
        goal = sim.world.box_position(t)
        for _ in range(10):  # damped least squares, from the last tick's answer
            J = kinematics.jacobian(q)
            error = goal - kinematics.forward_kinematics(q)
            q = np.clip(q + J.T @ np.linalg.solve(J @ J.T + 0.1 * np.eye(3), error), _LOW, _HIGH)
        return q
    return joints


@pytest.mark.parametrize("student_id, size, lighting, robot", WORLDS,
                         ids=[f"{w[0]}-{w[1]}px-{w[2]}-{w[3]}" for w in WORLDS])
def test_the_loop_and_the_recorder_never_raise(student_id, size, lighting, robot):
    rng = np.random.default_rng(int(student_id[1:]))
    world = ivrkit.World.for_student(student_id, course=COURSE)
    nullspace = robot == "coloured" and lighting == "fixed"
    with ivrkit.Sim(world=world, image_size=size, lighting=lighting, robot=robot) as sim:
        sim.set_joints(rng.uniform(_LOW, _HIGH) / 2)
        sim.step(float(rng.uniform(0, 30)))
        run = follow_target(sim, 1.5, nullspace=nullspace, keep_out=None if nullspace else 0,
                            progress=False)
        assert run.q.shape == (15, 4) and np.isfinite(run.q).all(), (
            f"expected 15 finite commands, got shape {run.q.shape}")
        for joints in ("joint1_moving", through_the_box(sim)):
            recording = record_motion(sim, 0.5, joints=joints, observe=every_entry_point(robot),
                                      progress=False)
            assert recording.observed["joints"].shape == (5, 3), recording


@pytest.mark.parametrize("student_id, size, nullspace", [("s2400001", 800, True),
                                                          ("s2400002", 400, False)])
def test_longer_loops_never_raise(student_id, size, nullspace):
    world = ivrkit.World.for_student(student_id, course=COURSE)
    with ivrkit.Sim(world=world, image_size=size) as sim:
        run = follow_target(sim, 8.0, nullspace=nullspace, keep_out=None if nullspace else 0,
                            progress=False)
    assert np.isfinite(run.q).all() and len(run.t) == 80, f"got {len(run.t)} ticks"
