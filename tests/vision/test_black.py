"""Option 4.3, black joints: spheres found and named without colour, then q2..q4 (real renders).

The accuracy asked of it, on 800 px images of ``Sim(robot="black")`` under both lightings: every
joint within 0.15 rad of the truth at every tick (the original's bar), RMSE <= 0.03 rad per
joint; over random configurations the spheres as well located as the coloured robot's. The
bench (``python -m ivrkit bench --only options``) runs the motions over 30 s at 10 Hz.
"""

import cv2
import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, trajectories, vision
from ivrkit.camera import default_cameras
from ivrkit.vision import silhouette
from ivrkit.world.invariants import LIGHT_RANGE

from conftest import random_joints

MAX_ERROR = 0.15
MAX_RMSE = 0.03
DARK = (20, 20, 20)
ORANGE = (255, 153, 25)


# -- discs in one image ----------------------------------------------------------------------------


def _white(size=120):
    return np.full((size, size, 3), 255, np.uint8)


def test_a_disc_is_found_where_its_links_join_it():
    image = _white()
    cv2.circle(image, (50, 60), 14, DARK, -1)
    cv2.line(image, (50, 60), (110, 20), DARK, 9)        # a link, 0.3 of the disc's width...
    cv2.line(image, (50, 60), (5, 110), DARK, 14)        # ...and one half as wide as it
    discs = vision.find_black_spheres(image)
    assert len(discs) == 1, f"expected one disc, got {discs}"
    error = np.linalg.norm(discs[0, :2] - (50, 60))
    assert error < 0.5, f"centre: expected (50, 60) within 0.5 px, got {discs[0, :2]}"
    assert abs(discs[0, 2] - 14.5) < 1.0, f"radius: expected 14.5 +- 1 px, got {discs[0, 2]}"


@pytest.mark.parametrize("draw", [
    lambda image: cv2.line(image, (10, 20), (110, 90), DARK, 11),                  # a band
    lambda image: (cv2.line(image, (10, 60), (110, 60), DARK, 11),                 # two crossing
                   cv2.line(image, (60, 5), (60, 115), DARK, 11)),
    lambda image: cv2.line(image, (10, 100), (115, 95), DARK, 7),                  # a thin slope
])
def test_bands_are_not_discs(draw):
    image = _white()
    draw(image)
    discs = vision.find_black_spheres(image)
    assert len(discs) == 0, f"expected no disc on links alone, got {discs}"


def test_a_disc_partly_behind_the_orange_target_keeps_its_centre():
    image = _white()
    cv2.circle(image, (60, 60), 16, DARK, -1)
    cv2.circle(image, (78, 52), 12, ORANGE, -1)           # the target, in front
    discs = vision.find_black_spheres(image)
    assert len(discs) == 1, f"expected one disc, got {discs}"
    error = np.linalg.norm(discs[0, :2] - (60, 60))
    assert error < 0.6, f"centre: expected (60, 60) within 0.6 px, got {discs[0, :2]}"


def test_the_dark_mask_is_the_arm_and_nothing_orange():
    image = _white(8)
    image[1, 1] = DARK
    image[2, 2] = (25, 15, 2)                            # orange in the darkest light
    image[3, 3] = (40, 40, 40)                           # the base disc in the darkest light
    mask = vision.dark_mask(image)
    assert mask.dtype == np.uint8 and mask[1, 1] == 255 and mask.sum() == 255


# -- on real renders -------------------------------------------------------------------------------


def _black_configurations(lighting, seed, n=20):
    """``n`` random configurations of joints 2-4 (joint 1 at 0): images and truth."""
    rng = np.random.default_rng(seed)
    rows = []
    with ivrkit.Sim(image_size=800, lighting=lighting, robot="black") as sim:
        for q in random_joints(rng, n):
            q[0] = 0.0
            sim.set_joints(q)
            sim.step(rng.uniform(0.1, 1.5))
            rows.append((sim.render(), sim.truth()))
        cameras = sim.cameras
    return rows, cameras


@pytest.fixture(scope="module", params=["fixed", "varying"])
def configurations(request):
    return _black_configurations(request.param, seed={"fixed": 5, "varying": 6}[request.param])



@pytest.mark.parametrize("ambient", [0.1, 0.5, LIGHT_RANGE[1]])
def test_the_arm_is_dark_in_every_worlds_light(ambient):
    # A student's world sweeps the light up to 0.8, brighter than the original's 0.7, where the
    # arm's lit side passes DARK_VALUE: the mask still holds all of the arm and nothing else.
    q = [0.0, 0.5, -0.4, 0.9]
    with ivrkit.Sim(image_size=800, robot="black", ambient=ambient) as sim:
        sim.set_joints(q)
        images, masks, truth = sim.render(), sim.segmentation(), sim.truth()
        cameras = sim.cameras
    for image, parts, camera in zip(images, masks, cameras):
        arm = np.zeros(image.shape[:2], np.uint8)
        for name in (*geometry.SPHERE_COLOURS, "link1", "link2", "link3"):
            arm[parts[name]] = 1
        inside = cv2.erode(arm, np.ones((3, 3), np.uint8)).astype(bool)
        outside = ~cv2.dilate(arm, np.ones((3, 3), np.uint8)).astype(bool)
        dark = vision.dark_mask(image) > 0
        assert dark[inside].all(), (
            f"ambient {ambient}: {int((~dark[inside]).sum())} of the arm's pixels are not in the mask")
        assert not dark[outside].any(), (
            f"ambient {ambient}: {int(dark[outside].sum())} pixels off the arm are in the mask")
        discs = vision.find_black_spheres(image)
        for colour, centre in truth.spheres.items():
            error = np.min(np.linalg.norm(discs[:, :2] - camera.project(centre), axis=1))
            assert error < 1.0, f"ambient {ambient}: {colour} centre {error:.2f} px off, expected < 1"

def test_sphere_accuracy_over_random_configurations(configurations):
    rows, cameras = configurations
    errors, unlocated = [], 0
    for images, truth in rows:
        located = vision.locate_black_spheres(images, cameras)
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


def test_discs_land_on_the_projected_spheres(configurations):
    rows, cameras = configurations
    for images, truth in rows[:5]:
        for image, camera in zip(images, cameras):
            discs = vision.find_black_spheres(image)
            for colour in ("yellow", "blue"):     # never covered: they do not move
                uv = camera.project(truth.spheres[colour])
                error = np.min(np.linalg.norm(discs[:, :2] - uv, axis=1))
                assert error < 1.0, f"{colour} centre: expected within 1 px, got {error:.2f} px"


def test_green_in_front_of_blue_is_placed_from_the_other_camera():
    # Link 2 pointing at camera 1: green sits in front of blue there, inside blue's disc.
    q = np.array([0.0, -0.2, 1.45, 1.0])
    with ivrkit.Sim(image_size=800, robot="black") as sim:
        sim.set_joints(q)
        images, truth = sim.render(), sim.truth()
        uv = sim.cameras[0].project(truth.spheres["green"])
        discs = vision.find_black_spheres(images[0])
        assert np.min(np.linalg.norm(discs[:, :2] - uv, axis=1)) > 3, (
            "the test needs green merged with blue in camera 1")
        located = vision.locate_black_spheres(images, sim.cameras)
    error = np.linalg.norm(located["green"] - truth.spheres["green"])
    assert error < 0.1, f"green: expected within 0.1 m, got {error:.3f} m"
    angles = vision.joint_angles(located)
    assert np.abs(angles - q[1:]).max() < 0.05, f"expected {q[1:]}, got {angles} (tol 0.05)"


#: (motion, lighting, start time s, seconds), each at 5 Hz: task 2.1's motion from the start
#: (fixed light) and through q3 -> -pi/2 at t = 27 s (varying light, from a start in mid-motion),
#: and two seeded random motions of joints 2-4 of other amplitudes and periods.
RUNS = [("sinusoidal", "fixed", 0.0, 12.0), ("sinusoidal", "varying", 18.0, 12.0),
        (41, "fixed", 0.0, 12.0), (42, "varying", 0.0, 12.0)]
RATE = 5.0


def _record(motion, lighting, start, seconds, rate=RATE):
    """Run ``motion`` from its pose at ``start`` with vision on the black robot every tick."""
    signal = trajectories.sinusoidal_joints if motion == "sinusoidal" else (
        trajectories.random_sinusoids(motion, joint1=False))
    errors = []
    with ivrkit.Sim(image_size=800, lighting=lighting, robot="black") as sim:
        sim.set_joints(signal(start))
        spheres, angles = None, signal(start)[1:]
        for _ in range(int(round(seconds * rate))):
            sim.command(signal(start + sim.t))
            sim.step(1 / rate)
            spheres = vision.locate_black_spheres(sim.render(), sim.cameras, previous=spheres)
            angles = vision.joint_angles(spheres, previous=angles)
            errors.append(angles - sim.truth().joints[1:])
    return np.array(errors)


@pytest.fixture(scope="module", params=RUNS, ids=lambda run: f"{run[0]}-{run[1]}-from-{run[2]:g}s")
def motion(request):
    return request.param, _record(*request.param)


def test_joint_angles_over_a_motion(motion):
    run, error = motion
    worst, rmse = np.abs(error).max(axis=0), np.sqrt((error ** 2).mean(axis=0))
    for j in range(3):
        when = run[2] + (np.argmax(np.abs(error[:, j])) + 1) / RATE
        assert worst[j] <= MAX_ERROR, (
            f"{run}: joint {j + 2} worst error: expected <= {MAX_ERROR} rad, got "
            f"{worst[j]:.3f} rad at t = {when:.1f} s")
        assert rmse[j] <= MAX_RMSE, (
            f"{run}: joint {j + 2} RMSE: expected <= {MAX_RMSE} rad, got {rmse[j]:.4f} rad")


# -- bad input -------------------------------------------------------------------------------------


@pytest.mark.parametrize("call, error, message", [
    (lambda: vision.find_black_spheres(np.zeros((4, 4, 3))), TypeError,
     r"image must have dtype uint8, got float64"),
    (lambda: vision.locate_black_spheres(_white(), default_cameras(120)), ValueError,
     r"images must be a pair \(image1, image2\), got an array of shape \(120, 120, 3\)"),
    (lambda: vision.locate_black_spheres((_white(), _white()), default_cameras(120),
                                         previous={"purple": None}), ValueError,
     r"previous key must be one of \('yellow', 'blue', 'green', 'red'\), got 'purple'"),
    (lambda: vision.locate_black_spheres((_white(), _white()), default_cameras(120),
                                         previous={"red": [0, 0]}), ValueError,
     r"previous\['red'\] must have shape \(3,\), got \(2,\)"),
    (lambda: vision.locate_black_spheres((_white(), _white()), default_cameras(120),
                                         joint1=4.0), ValueError,
     r"joint1 must be <= 3.14159\d*, got 4.0"),
])
def test_bad_input_is_refused(call, error, message):
    with pytest.raises(error, match=message):
        call()


def test_nothing_dark_finds_nothing():
    assert silhouette.find_black_spheres(_white()).shape == (0, 3)
    located = vision.locate_black_spheres((_white(), _white()), default_cameras(120))
    assert located == dict.fromkeys(geometry.SPHERE_COLOURS)
