"""Vision against the simulator's truth: spheres, joint angles, target and box (real renders).

The accuracy targets of issue 3, measured on 800 px images under both lightings:

- spheres over random joint configurations: median error <= 0.02 m, 95th percentile <= 0.10 m,
  at most 10 % unlocated;
- joint angles over the 30 s sinusoidal motion: RMSE <= 0.03 rad for q2, q3, q4, none above 0.15;
- the target over the same 30 s: RMSE <= 0.05 m per axis, the box never taken for it.
"""

import subprocess
import sys

import cv2
import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, kinematics, vision
from ivrkit.camera import default_cameras
from ivrkit.trajectories import sinusoidal_joints

from conftest import random_joints

ORANGE = (255, 153, 25)


def _render_configurations(lighting, seed, n=40):
    """``n`` random joint configurations (joint 1 too) at random times: images and truth."""
    rng = np.random.default_rng(seed)
    rows = []
    with ivrkit.Sim(image_size=800, lighting=lighting) as sim:
        for q in random_joints(rng, n):
            sim.set_joints(q)
            sim.step(rng.uniform(0.1, 1.5))
            rows.append((sim.render(), sim.truth()))
        cameras = sim.cameras
    return rows, cameras


def _record_motion(lighting, seconds=30.0, rate=10.0):
    """The sinusoidal motion of notebook 01, with vision run on every tick."""
    ticks = []
    with ivrkit.Sim(image_size=800, lighting=lighting) as sim:
        previous = None
        for _ in range(int(round(seconds * rate))):
            sim.command(sinusoidal_joints(sim.t))
            sim.step(1 / rate)
            images = sim.render()
            seen = vision.observe(images, sim.cameras, previous=previous)
            previous = seen.joints
            truth = sim.truth()
            pixels = [cam.project(np.array([truth.target, truth.box])) for cam in sim.cameras]
            ticks.append((seen, truth, pixels))
    return ticks


@pytest.fixture(scope="module", params=["fixed", "varying"])
def configurations(request):
    return _render_configurations(request.param, seed={"fixed": 3, "varying": 4}[request.param])


@pytest.fixture(scope="module", params=["fixed", "varying"])
def motion(request):
    # The varying light gets the full 30 s at 10 Hz; the fixed light the same 30 s at 5 Hz.
    return _record_motion(request.param, rate={"fixed": 5.0, "varying": 10.0}[request.param])


# -- geometry ------------------------------------------------------------------------------------


def test_triangulate_returns_projected_points(rng):
    cam1, cam2 = default_cameras(800)
    points = rng.uniform([-6, -6, -1], [6, 6, 10], size=(50, 3))
    recovered = vision.triangulate(cam1.project(points), cam2.project(points), cam1, cam2)
    error = np.abs(recovered - points).max()
    assert error < 1e-9, (f"expected project-then-triangulate to return the points, "
                          f"got {error:.2e} m off (tolerance 1e-9 m)")
    single = vision.triangulate(cam1.project(points[0]), cam2.project(points[0]), cam1, cam2)
    assert single.shape == (3,)


def test_intersect_rays_gap_and_parallel():
    point, gap = vision.intersect_rays([0, 0, 0], [1, 0, 0], [2, 3, -1], [0, 0, 1])
    assert np.allclose(point, [2, 1.5, 0]) and gap == pytest.approx(3.0), (
        f"expected the midpoint (2, 1.5, 0) and gap 3, got {point} and {gap}")
    with pytest.raises(ValueError, match="parallel"):
        vision.intersect_rays([0, 0, 0], [1, 0, 0], [0, 1, 0], [2, 0, 0])


def test_naive_reconstruction_is_exact_for_an_ideal_orthographic_view():
    scale = 0.04
    point = np.array([1.2, -0.8, 3.0])
    uv1 = np.array([400 + point[1] / scale, 500 - point[2] / scale])
    uv2 = np.array([400 + point[0] / scale, 500 - point[2] / scale])
    got = vision.naive_reconstruction(uv1, uv2, origin1=[400, 500], origin2=[400, 500],
                                      metres_per_pixel=scale)
    assert np.allclose(got, point), f"expected {point}, got {got}"


# -- spheres -------------------------------------------------------------------------------------


def test_sphere_accuracy_over_random_configurations(configurations):
    rows, cameras = configurations
    errors, unlocated = [], 0
    for images, truth in rows:
        located = vision.locate_spheres(images, cameras)
        for colour in geometry.SPHERE_COLOURS:
            if located[colour] is None:
                unlocated += 1
            else:
                errors.append(np.linalg.norm(located[colour] - truth.spheres[colour]))
    total = 4 * len(rows)
    median, p95 = np.median(errors), np.percentile(errors, 95)
    assert median <= 0.02, f"median sphere error: expected <= 0.02 m, got {median:.4f} m"
    assert p95 <= 0.10, f"95th percentile sphere error: expected <= 0.10 m, got {p95:.4f} m"
    assert unlocated <= 0.10 * total, (
        f"unlocated spheres: expected <= 10 % of {total}, got {unlocated}")


def test_pinhole_beats_naive(configurations):
    rows, cameras = configurations
    naive, pinhole = [], []
    for images, truth in rows[:20]:
        n, p = vision.locate_spheres_naive(images), vision.locate_spheres(images, cameras)
        naive.append(np.linalg.norm(n["red"] - truth.spheres["red"]))
        pinhole.append(np.linalg.norm(p["red"] - truth.spheres["red"]))
    assert np.median(pinhole) < 0.2 * np.median(naive), (
        f"expected pinhole median red error < 0.2 x naive's {np.median(naive):.3f} m, "
        f"got {np.median(pinhole):.3f} m")


def test_find_spheres_matches_the_projection_under_both_lights(configurations):
    rows, cameras = configurations
    images, truth = rows[0]
    for image, camera in zip(images, cameras):
        for colour, uv in vision.find_spheres(image).items():
            if uv is None:
                continue
            error = np.linalg.norm(uv - camera.project(truth.spheres[colour]))
            assert error < 1.0, f"{colour} centre: expected within 1 px, got {error:.2f} px"


def _hidden_behind(cam, behind, front):
    """Joint angles (q1 = q3 = 0) that hide sphere ``behind`` best behind ``front`` in ``cam``,
    and the margin (px) by which its disc lies inside the front one's."""
    g = np.linspace(-1.5, 1.5, 61)
    q = np.array(np.meshgrid([0.0], g, [0.0], g, indexing="ij")).reshape(4, -1).T
    points = kinematics.joint_positions(q)
    depth_b, depth_f = (cam.to_camera(points[c])[:, 2] for c in (behind, front))
    margin = (cam.focal_length * (geometry.SPHERE_RADII[front] / depth_f
                                  - geometry.SPHERE_RADII[behind] / depth_b)
              - np.linalg.norm(cam.project(points[behind]) - cam.project(points[front]), axis=1))
    margin[depth_b < depth_f] = -np.inf
    best = int(np.argmax(margin))
    return q[best], margin[best]


@pytest.mark.parametrize("behind, front", [("red", "blue"), ("red", "green")])
def test_sphere_hidden_in_one_camera_is_placed_from_the_other(behind, front):
    with ivrkit.Sim(image_size=800) as sim:
        q, margin = _hidden_behind(sim.cameras[1], behind, front)
        assert margin > 1, f"nothing hides {behind} behind {front} (margin {margin:.1f} px)"
        sim.set_joints(q)
        images, truth = sim.render(), sim.truth()
        assert vision.find_spheres(images[1])[behind] is None
        located = vision.locate_spheres(images, sim.cameras)
    error = np.linalg.norm(located[behind] - truth.spheres[behind])
    assert error < 0.1, f"{behind} hidden in camera 2: expected within 0.1 m, got {error:.3f} m"


def test_sphere_centre_of_a_partly_covered_disc():
    image = np.full((80, 80, 3), 255, np.uint8)
    cv2.circle(image, (40, 40), 14, (0, 0, 255), -1)        # blue, behind
    cv2.circle(image, (52, 48), 10, (0, 255, 0), -1)        # green, in front
    cv2.line(image, (0, 20), (80, 30), (20, 20, 20), 4)     # a dark link across both
    found = vision.find_spheres(image)
    blob = vision.blob(vision.classify(image), "blue")
    for colour, truth in (("blue", (40, 40)), ("green", (52, 48))):
        error = np.linalg.norm(found[colour] - truth)
        assert error < 0.6, f"{colour}: expected within 0.6 px of {truth}, got {found[colour]}"
    assert np.linalg.norm(blob.centroid - (40, 40)) > 1.5, "the test should hide enough of blue"


# Sphere centres outside a 200 px image whose discs the border cuts; the rest of each outline is
# against a dark link, so only the border's straight edges are free (two of them made the circle
# fit's normal equations singular, numpy's LinAlgError, before).
CUT_BY_THE_BORDER = [(-5, 60), (-6, 61), (-4, 60), (100, 205), (205, 30), (40, -6)]


def _cut_by_the_border(centre, colour):
    image = np.full((200, 200, 3), 20, np.uint8)                 # a dark link fills the view
    cv2.circle(image, centre, 14, colour, -1)
    return image


@pytest.mark.parametrize("centre", CUT_BY_THE_BORDER)
def test_a_disc_whose_only_free_outline_is_the_border_is_not_found(centre):
    image = _cut_by_the_border(centre, (255, 0, 0))               # red
    red = vision.blob(vision.classify(image), "red")
    assert red is not None and not red.free.all(), "the test should show a cut red disc"
    found = vision.find_spheres(image)["red"]
    assert found is None, f"red centred at {centre}: expected not found, got {found}"
    assert vision.sphere_centre(red)[0] is None
    cameras = default_cameras(200)
    seen = vision.observe((image, image), cameras)
    assert seen.end_effector is None, f"expected red unlocated, got {seen.end_effector}"
    assert vision.locate_spheres((image, image), cameras)["red"] is None
    orange = _cut_by_the_border(centre, ORANGE)
    for function in (vision.locate_target, vision.locate_box, vision.observe):
        function((orange, orange), cameras)                        # never raises
    vision.find_target(orange)


def test_fit_circle_says_why_it_fits_no_circle():
    with pytest.raises(ValueError, match=r"points must not lie along one line \(no circle fits "
                                         r"them\), got 4 points"):
        vision.fit_circle([[0.5, 1], [0.5, 2], [0.5, 3], [0.5, 7]])
    with pytest.raises(ValueError, match="points must have shape"):
        vision.fit_circle([1.0, 2.0])
    centre, radius = vision.fit_circle([[0.5, 1], [0.5, 2], [0.5, 3]], radius=2.0,
                                       start=[2.0, 2.0])
    assert np.all(np.isfinite(centre)), f"expected a finite centre, got {centre}"


# -- joint angles --------------------------------------------------------------------------------


def test_joint_angles_over_the_sinusoidal_motion(motion):
    estimate = np.array([seen.joints for seen, _, _ in motion])
    truth = np.array([t.joints[1:] for _, t, _ in motion])
    error = estimate - truth
    rmse, worst = np.sqrt((error ** 2).mean(axis=0)), np.abs(error).max(axis=0)
    for i, name in enumerate(("q2", "q3", "q4")):
        assert rmse[i] <= 0.03, f"{name} RMSE: expected <= 0.03 rad, got {rmse[i]:.4f} rad"
        assert worst[i] <= 0.15, f"{name} largest error: expected <= 0.15 rad, got {worst[i]:.3f}"


# -- target and box ------------------------------------------------------------------------------


def test_target_over_the_motion_and_never_the_box(motion):
    target = np.array([np.full(3, np.nan) if s.target is None else s.target for s, _, _ in motion])
    truth = np.array([t.target for _, t, _ in motion])
    box = np.array([t.box for _, t, _ in motion])
    error = target - truth
    rmse = np.sqrt(np.nanmean(error ** 2, axis=0))
    for i, axis in enumerate("xyz"):
        assert rmse[i] <= 0.05, f"target {axis} RMSE: expected <= 0.05 m, got {rmse[i]:.4f} m"
    seen = ~np.isnan(target[:, 0])
    assert seen.mean() >= 0.95, f"target located: expected >= 95 % of ticks, got {seen.mean():.0%}"
    to_box = np.linalg.norm(target[seen] - box[seen], axis=1)
    to_target = np.linalg.norm(error[seen], axis=1)
    assert np.all(to_target < to_box), "the box was taken for the target"
    for seen_now, _, pixels in motion:
        for k in (0, 1):
            uv = seen_now.pixels[k]["target"]
            if uv is not None:
                to_sphere, to_the_box = np.linalg.norm(pixels[k] - uv, axis=1)
                assert to_sphere < to_the_box, (
                    f"camera {k + 1}: target pixel {uv} nearer the box than the sphere")


def test_box_over_the_motion(motion):
    box = np.array([np.full(3, np.nan) if s.box is None else s.box for s, _, _ in motion])
    error = box - np.array([t.box for _, t, _ in motion])
    rmse = np.sqrt(np.nanmean(error ** 2, axis=0))
    assert np.all(rmse <= 0.1), f"box RMSE per axis: expected <= 0.1 m, got {rmse.round(4)}"
    assert np.isnan(box[:, 0]).mean() <= 0.1


def test_target_with_the_end_effector_on_it(rng):
    # The control loop's situation: the red sphere in front of, beside or half inside the target.
    q = random_joints(rng, 100_000)
    red = kinematics.joint_positions(q)["red"]
    cases = 0
    with ivrkit.Sim(image_size=800, lighting="varying") as sim:
        for t in np.linspace(0.5, 29.5, 12):
            sim.step(t - sim.t)
            goal = ivrkit.trajectories.target_position(sim.t) + rng.normal(scale=0.15, size=3)
            distance = np.linalg.norm(red - goal, axis=1)
            if distance.min() > 0.2:
                continue
            sim.set_joints(q[np.argmin(distance)])
            seen, truth = vision.observe(sim.render(), sim.cameras), sim.truth()
            cases += 1
            assert seen.target is not None, f"t = {sim.t:.1f} s: target not located"
            error = np.linalg.norm(seen.target - truth.target)
            assert error < 0.03, (f"t = {sim.t:.1f} s: target expected within 0.03 m, "
                                  f"got {error:.3f} m")
            if seen.spheres["red"] is not None:
                error = np.linalg.norm(seen.spheres["red"] - truth.spheres["red"])
                assert error < 0.12, (f"t = {sim.t:.1f} s: red expected within 0.12 m or None, "
                                      f"got {error:.3f} m")
    assert cases >= 6, f"expected at least 6 configurations near the target, found {cases}"


def test_sphere_and_box_told_apart_when_they_touch():
    image = np.full((800, 800, 3), 255, np.uint8)
    cv2.circle(image, (50, 60), 11, ORANGE, -1)
    cv2.rectangle(image, (61, 44), (72, 66), ORANGE, -1)    # touching the disc's right side
    target, box = vision.find_target(image), vision.find_box(image)
    assert np.linalg.norm(target - (50, 60)) < 1.0, f"expected the sphere at (50, 60), got {target}"
    assert np.linalg.norm(box - (66.5, 55)) < 3.0, f"expected the box at (66.5, 55), got {box}"


def test_target_partly_hidden_by_the_arm():
    image = np.full((800, 800, 3), 255, np.uint8)
    cv2.circle(image, (60, 60), 11, ORANGE, -1)
    cv2.rectangle(image, (20, 30), (31, 52), ORANGE, -1)    # the box, away from it
    cv2.circle(image, (68, 66), 9, (255, 0, 0), -1)          # the red sphere in front
    cv2.line(image, (68, 66), (110, 110), (20, 20, 20), 4)
    target = vision.find_target(image)
    assert np.linalg.norm(target - (60, 60)) < 1.0, f"expected (60, 60), got {target}"


def test_no_orange_no_target():
    image = np.full((50, 50, 3), 255, np.uint8)
    assert vision.find_target(image) is None and vision.find_box(image) is None
    assert vision.match_templates(image) is None


def test_observe_agrees_with_the_separate_functions(configurations):
    rows, cameras = configurations
    images, _ = rows[1]
    seen = vision.observe(images, cameras)
    spheres = vision.locate_spheres(images, cameras)
    for colour in geometry.SPHERE_COLOURS:
        assert (seen.spheres[colour] is None) == (spheres[colour] is None)
        if spheres[colour] is not None:
            assert np.allclose(seen.spheres[colour], spheres[colour])
    assert np.allclose(seen.joints, vision.joint_angles(spheres))
    assert np.allclose(seen.target, vision.locate_target(images, cameras))
    assert np.allclose(seen.box, vision.locate_box(images, cameras))
    assert "Observation(" in repr(seen)


# -- bad input -----------------------------------------------------------------------------------


@pytest.fixture
def pair():
    image = np.full((60, 60, 3), 255, np.uint8)
    return (image, image.copy()), default_cameras(60)


@pytest.mark.parametrize("function", [vision.find_spheres, vision.find_target, vision.find_box,
                                      vision.classify, vision.match_templates])
def test_images_must_be_uint8_rgb(function):
    with pytest.raises(TypeError, match="image must have dtype uint8, got float64"):
        function(np.zeros((10, 10, 3)))
    with pytest.raises(ValueError, match=r"image must have shape \(H, W, 3\), got \(10, 10\)"):
        function(np.zeros((10, 10), np.uint8))


@pytest.mark.parametrize("function", [vision.locate_spheres, vision.locate_target,
                                      vision.locate_box, vision.observe])
def test_pairs_are_checked(function, pair):
    images, cameras = pair
    with pytest.raises(ValueError, match="images must be a pair"):
        function(images[:1], cameras)
    with pytest.raises(ValueError, match=r"images must be a pair \(image1, image2\), got an array"):
        function(np.stack(images), cameras)
    with pytest.raises(TypeError, match=r"images\[1\] must have dtype uint8"):
        function((images[0], images[1].astype(float)), cameras)
    with pytest.raises(ValueError, match="cameras must be a pair"):
        function(images, cameras * 2)
    with pytest.raises(TypeError, match=r"cameras\[0\] must be an ivrkit.Camera, got str"):
        function(images, ("cam1", cameras[1]))


def test_unknown_colours_and_bad_arguments(pair):
    image = pair[0][0]
    with pytest.raises(ValueError, match="colour must be one of .*got 'purple'"):
        vision.colour_mask(image, "purple")
    with pytest.raises(ValueError, match="radii key must be one of .*got 'orange'"):
        vision.find_spheres(image, radii={"orange": 5.0})
    with pytest.raises(ValueError, match="spheres key must be one of .*got 'purple'"):
        vision.joint_angles({"purple": np.zeros(3)})
    with pytest.raises(TypeError, match="spheres must be a dict"):
        vision.joint_angles([np.zeros(3)])
    with pytest.raises(ValueError, match=r"spheres\['green'\] must have shape \(3,\), got \(2,\)"):
        vision.joint_angles({"green": np.zeros(2)})
    with pytest.raises(ValueError, match=r"previous must have shape \(3,\), got \(4,\)"):
        vision.joint_angles({}, previous=np.zeros(4))
    with pytest.raises(ValueError, match="method must be one of .*got 'magic'"):
        vision.joint_angles({}, method="magic")
    with pytest.raises(ValueError, match=r"uv1 must have shape \(2,\), got \(3,\)"):
        vision.triangulate([1, 2, 3], [1, 2], *default_cameras())
    with pytest.raises(TypeError, match="cam2 must be an ivrkit.Camera"):
        vision.triangulate([1, 2], [1, 2], default_cameras()[0], None)
    with pytest.raises(ValueError, match="metres_per_pixel must be > 0, got 0"):
        vision.naive_reconstruction([1, 2], [1, 2], origin1=[0, 0], origin2=[0, 0],
                                    metres_per_pixel=0)


def test_import_does_not_pull_in_matplotlib():
    code = "import sys, ivrkit.vision; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", "importing ivrkit.vision imported matplotlib"
