"""Per-student worlds: seeded and deterministic, the original reproduced, every invariant held,
and the reference vision working in each world (avoidance that matters in the real loop, with
vision, is tests/test_world_problems.py's)."""

import functools

import numpy as np
import pytest

import ivrkit
from ivrkit import trajectories, vision
from ivrkit.world import REPORT_CONFIGURATIONS, World

COURSE = "ivr-test"
#: The worlds every invariant is checked in (parametrised, so pytest-xdist can split them).
STUDENTS = [f"s{2000000 + k}" for k in range(20)]


@functools.lru_cache(maxsize=None)
def world_of(student_id):
    return World.for_student(student_id, course=COURSE)


def test_the_same_student_and_course_give_the_same_world():
    one, two = World.for_student("s1", course=COURSE), World.for_student("s1", course=COURSE)
    assert one == two and one.key == two.key, f"expected equal worlds, got {one} and {two}"
    assert one.name == "s1@ivr-test"


def test_two_students_or_two_courses_give_different_worlds():
    one, two = world_of(STUDENTS[0]), world_of(STUDENTS[1])
    other_course = World.for_student(STUDENTS[0], course="ivr-other")
    t = np.linspace(0, 60, 61)
    for a, b in ((one, two), (one, other_course)):
        assert a.key != b.key
        for name in ("sinusoidal_joints", "joint1_moving", "target_position", "box_position"):
            assert not np.allclose(getattr(a, name)(t), getattr(b, name)(t)), (
                f"{a.name} and {b.name} share {name}")
        assert not np.allclose(a.configurations, b.configurations)


def test_the_original_world_is_the_trajectories_exactly(rng):
    world = World.original()
    t = np.concatenate([[0.0], rng.uniform(0, 120, 200)])
    for name in ("sinusoidal_joints", "joint1_moving", "target_position", "box_position",
                 "ambient_light"):
        np.testing.assert_array_equal(getattr(world, name)(t), getattr(trajectories, name)(t),
                                      err_msg=name)
    assert world.configurations == REPORT_CONFIGURATIONS
    assert world == World.original() and world.name == "original"


def test_the_near_box_variant_changes_only_the_box():
    original, near = World.original(), World.original(box="near")
    assert near.box_position != original.box_position
    for name in ("sinusoidal_joints", "joint1_moving", "target_position", "ambient_light",
                 "configurations"):
        assert getattr(near, name) == getattr(original, name), name
    found = {i.name: i for i in near.check() if i.name.startswith("box:")}
    assert all(i.holds for i in found.values()), f"expected the near box to matter, got {found}"


def test_a_world_comes_back_from_its_numbers_unchanged():
    import json
    for world in (World.original(), world_of(STUDENTS[0])):
        back = World.from_dict(json.loads(json.dumps(world.to_dict())))
        assert back == world and (back.key, back.name) == (world.key, world.name)
        t = np.linspace(0, 60, 31)
        np.testing.assert_array_equal(back.target_position(t), world.target_position(t))


@pytest.mark.parametrize("call, error, message", [
    (lambda: World.from_dict([1, 2]), TypeError, "numbers must be a dict"),
    (lambda: World.from_dict(dict(World.original().to_dict(), box_position=None)), TypeError,
     r"numbers must be a World\.to_dict\(\)"),
    (lambda: World.from_dict({k: v for k, v in World.original().to_dict().items()
                              if k != "ambient_light"}), TypeError,
     r"numbers must be a World\.to_dict\(\).*ambient_light"),
    (lambda: World.for_student(1234567, course=COURSE), TypeError,
     "student_id must be a string, got int"),
    (lambda: World.for_student("", course=COURSE), ValueError,
     "student_id must be a non-empty string without spaces at its ends, got ''"),
    (lambda: World.for_student("s1", course=None), TypeError,
     "course must be a string, got NoneType"),
    (lambda: World.for_student("s1", course="ivr "), ValueError, "course must be a non-empty"),
    (lambda: World.original(box="far"), ValueError,
     r"box must be one of \('report', 'near'\), got 'far'"),
])
def test_bad_input_names_the_parameter(call, error, message):
    with pytest.raises(error, match=message):
        call()


@pytest.mark.parametrize("student_id", STUDENTS)
def test_every_invariant_holds_in_a_generated_world(student_id):
    world = world_of(student_id)
    broken = [i for i in world.check() if not i.holds]
    assert broken == [], f"{world}: expected every invariant to hold, got {broken}"


@pytest.mark.parametrize("student_id", ["original"] + STUDENTS)
def test_the_reference_vision_finds_the_angles_and_the_target(student_id):
    world = World.original() if student_id == "original" else world_of(student_id)
    with ivrkit.Sim(world=world) as sim:
        for t in (5.0, 12.5):
            sim.set_joints(world.sinusoidal_joints(t))
            sim.step(t - sim.t)
            images, truth = sim.render(), sim.truth()
            spheres = vision.locate_spheres(images, sim.cameras)
            error = np.abs(vision.joint_angles(spheres) - truth.joints[1:])
            assert error.max() <= 0.15, (
                f"{world} at t = {t}: expected joint errors <= 0.15 rad, got {error}")
            target = vision.locate_target(images, sim.cameras)
            assert target is not None, f"{world} at t = {t}: the target was not located"
            miss = np.linalg.norm(target - truth.target)
            assert miss <= 0.3, f"{world} at t = {t}: target {miss:.3f} m off (tolerance 0.3)"
