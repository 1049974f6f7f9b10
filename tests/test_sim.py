"""The simulated world: determinism, isolation, motors, trajectories, lighting, bad input."""

from xml.etree import ElementTree

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, trajectories
from conftest import random_joints


def run_script(q_list, image_size=96, lighting="varying"):
    with ivrkit.Sim(image_size=image_size, lighting=lighting) as sim:
        images = []
        for q in q_list:
            sim.command(q)
            sim.step(0.25)
            images.append(sim.render())
        return images, sim.truth()


def test_same_calls_give_the_same_pixels_and_numbers(rng):
    q_list = random_joints(rng, 4)
    images_a, truth_a = run_script(q_list)
    images_b, truth_b = run_script(q_list)
    for pair_a, pair_b in zip(images_a, images_b):
        for a, b in zip(pair_a, pair_b):
            assert np.array_equal(a, b), "the same calls rendered different pixels"
    assert np.array_equal(truth_a.joints, truth_b.joints)


def test_two_sims_in_one_process_do_not_interfere(rng):
    q = random_joints(rng, 1)[0]
    with ivrkit.Sim(image_size=64) as a, ivrkit.Sim(image_size=64) as b:
        a.set_joints(q)
        a.step(0.5)
        b.step(1.0)
        np.testing.assert_allclose(b.truth().joints, 0, atol=1e-3)
        np.testing.assert_allclose(a.truth().joints, q, atol=1e-3)
        assert (a.t, b.t) == (0.5, 1.0)


def test_zero_configuration_puts_the_end_effector_at_9_m_up():
    with ivrkit.Sim(image_size=64) as sim:
        truth = sim.truth()
    np.testing.assert_allclose(truth.end_effector, [0, 0, 9], atol=1e-9)
    np.testing.assert_allclose(truth.spheres["blue"], [0, 0, 2.5], atol=1e-9)
    np.testing.assert_allclose(truth.spheres["green"], [0, 0, 6.0], atol=1e-9)
    np.testing.assert_allclose(truth.spheres["yellow"], [0, 0, 0], atol=1e-12)


def test_set_joints_places_and_holds_the_arm(rng):
    with ivrkit.Sim(image_size=64) as sim:
        for q in random_joints(rng, 5):
            sim.set_joints(q)
            np.testing.assert_allclose(sim.truth().joints, q, atol=1e-9)
            sim.step(1.0)
            drift = np.abs(sim.truth().joints - q).max()
            assert drift < 0.01, f"held joints drifted {drift:.4f} rad in 1 s (tol 0.01)"


def test_motors_reach_a_command_with_a_little_lag():
    q = np.array([0.5, -0.6, 0.4, 0.7])
    with ivrkit.Sim(image_size=64) as sim:
        sim.command(q)
        sim.step(0.05)
        early = np.abs(sim.truth().joints - q)
        sim.step(1.95)
        late = np.abs(sim.truth().joints - q)
    assert early.max() > 0.1, f"the arm reached its command in 50 ms (lag {early.max():.3f} rad)"
    assert late.max() < 0.01, f"after 2 s the arm is still {late.max():.3f} rad off (tol 0.01)"


def test_targets_follow_their_trajectories_in_sim_time():
    with ivrkit.Sim(image_size=64) as sim:
        sim.step(3.7)
        truth = sim.truth()
    np.testing.assert_allclose(truth.target, trajectories.target_position(3.7))
    np.testing.assert_allclose(truth.box, trajectories.box_position(3.7))


def test_the_target_is_rendered_where_its_trajectory_puts_it():
    with ivrkit.Sim(image_size=400) as sim:
        for seconds in (0.0, 5.0, 11.0):
            sim.step(seconds)
            truth = sim.truth()
            for cam, masks in zip(sim.cameras, sim.segmentation()):
                v, u = np.nonzero(masks["target"])
                np.testing.assert_allclose([u.mean(), v.mean()], cam.project(truth.target),
                                           atol=1.0)


def test_varying_light_sweeps_the_ambient_brightness():
    with ivrkit.Sim(image_size=200, lighting="varying") as sim:
        brightness = []
        for _ in range(10):
            sim.step(1.0)
            masks = sim.segmentation()[0]
            image = sim.render()[0]
            brightness.append(image[masks["yellow"]].astype(float).mean())
    assert max(brightness) - min(brightness) > 40, f"yellow brightness barely varied: {brightness}"
    with ivrkit.Sim(image_size=200, lighting="fixed") as sim:
        yellow = sim.segmentation()[0]["yellow"]
        first = sim.render()[0][yellow]
        sim.step(2.5)  # the target moves on, the yellow sphere stays, and so must its shading
        assert np.array_equal(first, sim.render()[0][yellow]), "fixed lighting changed the image"


def test_segmentation_covers_every_part_of_the_scene():
    with ivrkit.Sim(image_size=200) as sim:
        sim.set_joints([0.3, 0.4, -0.5, 0.6])
        for masks in sim.segmentation():
            for part in ("yellow", "blue", "green", "red", "link1", "link2", "link3",
                         "target", "box"):
                assert masks[part].any(), f"{part} has no pixels"
            assert not (masks["green"] & masks["link3"]).any()


def test_a_closed_sim_refuses_every_call():
    sim = ivrkit.Sim(image_size=64)
    sim.close()
    sim.close()  # twice is fine
    assert sim.closed and "closed" in repr(sim)
    for call in (lambda: sim.t, sim.render, sim.truth, sim.segmentation, lambda: sim.step(0.1),
                 lambda: sim.command(np.zeros(4)), lambda: sim.set_joints(np.zeros(4))):
        with pytest.raises(ValueError, match="sim is closed"):
            call()


@pytest.mark.parametrize("call, error, message", [
    (lambda s: s.command([0, 0, 0]), ValueError, r"q must have shape \(4,\), got \(3,\)"),
    (lambda s: s.command([0, np.nan, 0, 0]), ValueError, r"q must be finite, got q\[1\]=nan"),
    (lambda s: s.command([0, 3.0, 0, 0]), ValueError,
     r"q\[1\]=3.0 is outside joint 2's limits \[-1.571, 1.571\]"),
    (lambda s: s.set_joints([4.0, 0, 0, 0]), ValueError, r"q\[0\]=4.0 is outside joint 1's limits"),
    (lambda s: s.set_joints("zero"), TypeError, r"q must be an array of numbers"),
    (lambda s: s.step(-1), ValueError, r"seconds must be >= 0, got -1"),
    (lambda s: s.step(np.inf), ValueError, r"seconds must be finite"),
    (lambda s: s.step("1"), TypeError, r"seconds must be a real number, got str"),
])
def test_bad_input_is_refused(small_sim, call, error, message):
    with pytest.raises(error, match=message):
        call(small_sim)


@pytest.mark.parametrize("kwargs, error, message", [
    ({"lighting": "dim"}, ValueError, r"lighting must be one of \('fixed', 'varying'\), got 'dim'"),
    ({"image_size": 8}, ValueError, r"image_size must be in \[16, 4096\], got 8"),
    ({"image_size": 80.0}, TypeError, r"image_size must be an integer, got float"),
    ({"max_torque": (1, 1, 1, -1)}, ValueError, r"max_torque must be positive"),
    ({"gravity": 0}, TypeError, r"unexpected keyword argument 'gravity'"),
    ({"robot": "grey"}, ValueError, r"robot must be one of \('coloured', 'black'\), got 'grey'"),
])
def test_bad_parameters_are_refused(kwargs, error, message):
    with pytest.raises(error, match=message):
        ivrkit.Sim(**kwargs)


def test_truth_has_a_short_repr():
    with ivrkit.Sim(image_size=64) as sim:
        assert repr(sim.truth()).startswith("Truth(t=0.000, joints=[")
        assert repr(sim) == "Sim(image_size=64, lighting='fixed', t=0.000)"
    with ivrkit.Sim(image_size=64, robot="black") as sim:
        assert repr(sim) == "Sim(image_size=64, lighting='fixed', robot='black', t=0.000)"


def test_urdf_joint_limits_match_the_world():
    import pybullet
    client = pybullet.connect(pybullet.DIRECT)
    try:
        robot = pybullet.loadURDF(ivrkit.data.urdf_path("robot"), physicsClientId=client)
        limits = [pybullet.getJointInfo(robot, j, physicsClientId=client)[8:10] for j in range(4)]
    finally:
        pybullet.disconnect(client)
    np.testing.assert_allclose(limits, geometry.JOINT_LIMITS)


def _geometry(path):
    """Every element of a URDF but its materials, as (tag, attributes) in document order."""
    tree = ElementTree.parse(path)
    return [(element.tag, element.attrib) for element in tree.iter()
            if element.tag not in ("material", "color", "robot")]


def test_the_black_robot_is_the_coloured_one_in_black(rng):
    assert _geometry(ivrkit.data.urdf_path("robot_black")) == _geometry(
        ivrkit.data.urdf_path("robot"))
    q = random_joints(rng, 1)[0]
    with ivrkit.Sim(image_size=200, robot="black", lighting="varying") as black, \
            ivrkit.Sim(image_size=200, lighting="varying") as coloured:
        for sim in (black, coloured):
            sim.set_joints(q)
            sim.step(2.5)                               # the brightest ambient light
        np.testing.assert_array_equal(black.truth().joints, coloured.truth().joints)
        for image, masks in zip(black.render(), black.segmentation()):
            arm = np.zeros(image.shape[:2], bool)
            for part in geometry.SPHERE_COLOURS + ("link1", "link2", "link3"):
                arm |= masks[part]
            brightest = int(image[arm].max())
            assert brightest < 25, f"expected the black arm below 25, got {brightest}"


def test_the_black_robots_segmentation_names_its_parts_as_the_coloured_one(rng):
    for q in random_joints(rng, 3):
        masks = {}
        for robot in ("coloured", "black"):
            with ivrkit.Sim(image_size=400, robot=robot) as sim:
                sim.set_joints(q)
                masks[robot] = sim.segmentation()
        for camera in (0, 1):
            for part, mask in masks["coloured"][camera].items():
                differ = int((mask != masks["black"][camera][part]).sum())
                # Only pixels on the seam where link 3 leaves the green sphere may differ.
                assert differ <= max(3, 0.03 * mask.sum()), (
                    f"{part}, camera {camera + 1}, q = {q}: expected the same pixels as the "
                    f"coloured robot's (tolerance 3 %), got {differ} of {mask.sum()} different")
