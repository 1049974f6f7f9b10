"""Tests of ivrkit.coursework.scenes: the hard scenes are what they say, checked on renders."""

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, trajectories
from ivrkit.camera import default_cameras
from ivrkit.coursework import scenes

CAMERAS = default_cameras()


def test_disc_radius_matches_the_rendered_disc():
    with ivrkit.Sim(image_size=800) as sim:
        sim.set_joints([0.0, 0.0, -np.pi / 2, 0.0])        # the arm away from the sphere
        sim.step(7.5)
        masks = sim.segmentation()
        target = sim.truth().target
    for mask, camera in zip(masks, CAMERAS):
        seen = scenes.seen_fraction(mask["target"], target, camera)
        assert 0.9 <= seen <= 1.02, f"a whole disc should fill its computed area: got {seen:.3f}"


def test_covering_joints_put_the_part_in_front_of_the_sphere():
    rng = np.random.default_rng(12)
    t = 17.0
    target = trajectories.target_position(t)
    with ivrkit.Sim(image_size=800) as sim:
        sim.step(t)
        for part, k in (("link3", 1), ("red", 1), ("link2", 0)):
            q = scenes.covering_joints(target, CAMERAS[k], rng, part=part, reach=(1.0, 2.0))
            limits = geometry.JOINT_LIMITS
            assert np.all((q >= limits[:, 0]) & (q <= limits[:, 1])), f"q {q} leaves the limits"
            assert scenes.covering(q, target, CAMERAS[k], part=part, reach=(1.0, 2.0))
            sim.set_joints(q)
            masks = sim.segmentation()[k]
            seen = scenes.seen_fraction(masks["target"], target, CAMERAS[k])
            assert seen < 0.85, (f"{part} reaching over the disc's centre should hide part of it, "
                                 f"{seen:.2f} seen")
            depth = scenes.cover_depth(q, target, CAMERAS[k], parts=(part,))
            assert 1.0 <= depth <= 2.0, f"cover depth {depth:.2f} outside the reach asked for"


def test_cover_depth_of_many_rows_is_each_row_alone():
    rng = np.random.default_rng(3)
    limits = geometry.JOINT_LIMITS
    q = rng.uniform(limits[:, 0], limits[:, 1], size=(6, 4))
    t = rng.uniform(0, 30, size=6)
    target = trajectories.target_position(t)
    many = scenes.cover_depth(q, target, CAMERAS[1])
    one = [scenes.cover_depth(qi, pi, CAMERAS[1]) for qi, pi in zip(q, target)]
    np.testing.assert_allclose(many, one)


def test_touching_times_show_the_box_beside_the_sphere():
    times = scenes.touching_times(CAMERAS[1])
    assert len(times) and len(scenes.touching_times(CAMERAS[0])) == 0
    gaps = scenes.box_gap(trajectories.target_position(times), trajectories.box_position(times),
                          CAMERAS[1])
    assert np.all(gaps <= 1.0), f"expected gaps <= 1 px at touching times, got up to {gaps.max()}"
    with ivrkit.Sim(image_size=800) as sim:
        sim.set_joints([0.0, 0.0, -np.pi / 2, 0.0])
        sim.step(float(times[len(times) // 2]))
        masks = sim.segmentation()[1]
    rows, columns = np.nonzero(masks["target"])
    grown = np.zeros_like(masks["target"])
    for dv in (-2, -1, 0, 1, 2):
        for du in (-2, -1, 0, 1, 2):
            grown[np.clip(rows + dv, 0, 799), np.clip(columns + du, 0, 799)] = True
    assert (grown & masks["box"]).any(), (
        "at a touching time the box's pixels should lie beside the sphere's")


def test_hard_scenes_are_sorted_and_of_the_kinds_asked_for():
    found = scenes.hard_scenes(np.random.default_rng(1), touching=1, covered=2, clear=1,
                               image_size=800)
    assert len(found) == 4
    assert [s.t for s in found] == sorted(s.t for s in found)
    kinds = [s.kind for s in found]
    assert kinds.count("touching") == 1 and kinds.count("clear") == 1
    assert sum(" in camera " in kind for kind in kinds) == 2
    for scene in found:
        assert scene.images[0].shape == (800, 800, 3) and len(scene.seen) == 2
        assert all(0.0 <= s <= 1.1 for s in scene.seen), scene
        if " in camera " in scene.kind:
            k = int(scene.kind[-1]) - 1
            assert scene.seen[k] < 0.9, f"{scene}: the covered camera should not see the whole disc"


@pytest.mark.parametrize("call, message", [
    (lambda: scenes.covering([0, 0, 0, 0], [0, 2, 6], CAMERAS[0], part="link1"),
     r"part must be one of \('link2', 'link3', 'green', 'red'\), got 'link1'"),
    (lambda: scenes.covering_joints([0.5, 2.5, 6.5], CAMERAS[0], np.random.default_rng(0),
                                    part="red", reach=(5.0, 6.0), tries=50),
     r"no configuration of 50 puts red \(5.0, 6.0\) disc radii into the target"),
    (lambda: scenes.hard_scenes(np.random.default_rng(0), touching=-1),
     r"touching"),
    (lambda: scenes.hard_scenes(np.random.default_rng(0), lighting="dim"),
     r"lighting"),
])
def test_bad_input_is_named(call, message):
    with pytest.raises(ValueError, match=message):
        call()
