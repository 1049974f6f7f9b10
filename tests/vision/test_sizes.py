"""Vision at every image size from 200 to 800 px, on real renders (issue 16).

The vision's sizes in pixels are written for 800 px images and scaled by the image's height
(:func:`ivrkit.vision.colours.image_scale`); the templates are resized to it. Here the same
motions and configurations are rendered at 200, 400, 600 and 800 px, under both lights, and
judged against the simulator's truth:

- spheres over seeded random configurations (joint 1 too): median error within half a pixel
  at the arm's 18 m from a camera, 95th percentile within 1.5 px there and issue 3's 0.10 m,
  at most 10 % unlocated;
- joint angles over 20 s of the sinusoidal motion: issue 3's bar at every size, RMSE <= 0.03
  rad and none above 0.15 rad;
- the target over the same 20 s, while it and the box move: RMSE <= 0.05 m per axis (0.1 m at
  200 px, see :func:`test_target_at_every_size_and_never_the_box`), located
  in at least 95 % of the ticks, the box never taken for it; the box within 0.1 m RMSE and
  unlocated in at most 10 % of the ticks (20 % at 200 px, see :func:`test_box_at_every_size`).

A pixel at 18 m is :math:`18 / f` metres, :math:`f = (H/2)/\\tan 40°`: 3.8 cm at 800 px,
15 cm at 200 px.
"""

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, vision
from ivrkit.camera import default_cameras
from ivrkit.trajectories import sinusoidal_joints
from ivrkit.vision import colours, matching

from conftest import random_joints

SIZES = (200, 400, 600, 800)
LIGHTS = ("fixed", "varying")

#: Seconds and ticks per second of the motion each size is judged over.
SECONDS, RATE = 20.0, 4.0


def _pixel_at_arm(size):
    """Metres one pixel spans at the arm's 18 m from a camera."""
    return 18.0 / default_cameras(size)[0].focal_length


@pytest.fixture(scope="module", params=[(s, light) for s in SIZES for light in LIGHTS],
                ids=lambda p: f"{p[0]}px-{p[1]}")
def motion(request):
    """20 s of the sinusoidal motion at one size and light: vision's and the truth's per tick."""
    size, lighting = request.param
    ticks = []
    with ivrkit.Sim(image_size=size, lighting=lighting) as sim:
        previous = None
        for _ in range(int(round(SECONDS * RATE))):
            sim.command(sinusoidal_joints(sim.t))
            sim.step(1 / RATE)
            seen = vision.observe(sim.render(), sim.cameras, previous=previous)
            previous = seen.joints
            truth = sim.truth()
            pixels = [camera.project(np.array([truth.target, truth.box])) for camera in sim.cameras]
            ticks.append((seen, truth, pixels))
    return size, lighting, ticks


@pytest.fixture(scope="module", params=[(s, light) for s in SIZES for light in LIGHTS],
                ids=lambda p: f"{p[0]}px-{p[1]}")
def configurations(request):
    """20 seeded random configurations at random times, located at one size and light."""
    size, lighting = request.param
    rng = np.random.default_rng({"fixed": 1601, "varying": 1602}[lighting])
    rows = []
    with ivrkit.Sim(image_size=size, lighting=lighting) as sim:
        for q in random_joints(rng, 20):
            sim.set_joints(q)
            sim.step(rng.uniform(0.1, 1.5))
            rows.append((vision.locate_spheres(sim.render(), sim.cameras), sim.truth()))
    return size, lighting, rows


def test_spheres_at_every_size(configurations):
    size, lighting, rows = configurations
    errors, unlocated = [], 0
    for located, truth in rows:
        for colour in geometry.SPHERE_COLOURS:
            if located[colour] is None:
                unlocated += 1
            else:
                errors.append(np.linalg.norm(located[colour] - truth.spheres[colour]))
    pixel = _pixel_at_arm(size)
    median, p95 = np.median(errors), np.percentile(errors, 95)
    where = f"{size} px, {lighting} light"
    assert median <= 0.5 * pixel, (
        f"{where}: median sphere error expected <= half a pixel at 18 m ({0.5 * pixel:.4f} m), "
        f"got {median:.4f} m")
    bound = min(1.5 * pixel, 0.10)
    assert p95 <= bound, (
        f"{where}: 95th percentile sphere error expected <= {bound:.4f} m, got {p95:.4f} m")
    total = 4 * len(rows)
    assert unlocated <= 0.10 * total, (
        f"{where}: unlocated spheres expected <= 10 % of {total}, got {unlocated}")


def test_joint_angles_at_every_size(motion):
    size, lighting, ticks = motion
    error = (np.array([seen.joints for seen, _, _ in ticks])
             - np.array([truth.joints[1:] for _, truth, _ in ticks]))
    rmse, worst = np.sqrt((error ** 2).mean(axis=0)), np.abs(error).max(axis=0)
    for i, name in enumerate(("q2", "q3", "q4")):
        assert rmse[i] <= 0.03, (
            f"{size} px, {lighting} light: {name} RMSE expected <= 0.03 rad, got {rmse[i]:.4f}")
        assert worst[i] <= 0.15, (
            f"{size} px, {lighting} light: {name} largest error expected <= 0.15 rad, "
            f"got {worst[i]:.3f}")


def test_target_at_every_size_and_never_the_box(motion):
    size, lighting, ticks = motion
    where = f"{size} px, {lighting} light"
    target = np.array([np.full(3, np.nan) if s.target is None else s.target for s, _, _ in ticks])
    truth = np.array([t.target for _, t, _ in ticks])
    box = np.array([t.box for _, t, _ in ticks])
    seen = ~np.isnan(target[:, 0])
    assert seen.mean() >= 0.95, f"{where}: target located in >= 95 % of ticks, got {seen.mean():.0%}"
    error = target[seen] - truth[seen]
    rmse = np.sqrt((error ** 2).mean(axis=0))
    # At 200 px the sphere is a 5 px disc: where it touches the box in one camera (t near 0
    # and 30 s) that camera can miss it, and the other places it along its ray from a disc
    # radius of 2.7 px, good to a fifth: half a metre. Those ticks cost 0.05-0.08 m of RMSE
    # over the 30 s, so at 200 px the bound is two thirds of a pixel at 18 m (0.1 m).
    bound = 0.05 if size >= 400 else 0.1
    for i, axis in enumerate("xyz"):
        assert rmse[i] <= bound, (
            f"{where}: target {axis} RMSE expected <= {bound} m, got {rmse[i]:.4f}")
    to_box = np.linalg.norm(target[seen] - box[seen], axis=1)
    assert np.all(np.linalg.norm(error, axis=1) < to_box), f"{where}: the box was taken for the target"
    for seen_now, truth_now, pixels in ticks:
        for k in (0, 1):
            uv = seen_now.pixels[k]["target"]
            if uv is not None:
                to_sphere, to_the_box = np.linalg.norm(pixels[k] - uv, axis=1)
                assert to_sphere < to_the_box, (
                    f"{where}, t = {truth_now.t:.2f} s, camera {k + 1}: target pixel "
                    f"{np.round(uv, 1)} nearer the box than the sphere")


def test_box_at_every_size(motion):
    size, lighting, ticks = motion
    box = np.array([np.full(3, np.nan) if s.box is None else s.box for s, _, _ in ticks])
    error = box - np.array([t.box for _, t, _ in ticks])
    rmse = np.sqrt(np.nanmean(error ** 2, axis=0))
    assert np.all(rmse <= 0.1), (
        f"{size} px, {lighting} light: box RMSE per axis expected <= 0.1 m, got {rmse.round(4)}")
    # At 200 px the box is a 4 x 6 px patch and the sphere a 5 px disc: a pixel's difference
    # tells them apart, and where the box's even width straddles the odd templates' centre
    # the sphere template can score higher on it; the box is then left unlocated (never the
    # sphere taken for it). Issue 3's 10 % holds from 400 px up.
    allowed = 0.1 if size >= 400 else 0.2
    lost = np.isnan(box[:, 0]).mean()
    assert lost <= allowed, (
        f"{size} px, {lighting} light: box unlocated expected in <= {allowed:.0%} of ticks, "
        f"got {lost:.0%}")


@pytest.mark.parametrize("size", SIZES)
def test_templates_scale_with_the_image(size):
    # The stored sphere template's disc (cut from an 800 px image, f R / D pixels across its
    # radius to a pixel, see test_templates.py) comes out s times each of SCALES as large.
    scale = colours.image_scale((size, size, 3))
    stored = matching.template_masks()["sphere"]
    stored_radius = (np.ptp(np.nonzero(stored.any(axis=1))[0]) + 1) / 2
    for factor, mask in zip(matching.SCALES["sphere"], matching.scaled_templates(size)["sphere"]):
        assert mask.shape[0] % 2 == 1 and mask.shape[1] % 2 == 1, f"{size} px: odd sides expected"
        rows, columns = np.nonzero(mask)
        radius = (np.ptp(rows) + 1) / 2
        expected = factor * scale * stored_radius
        assert radius == pytest.approx(expected, abs=1.0), (
            f"{size} px, scale {factor}: template disc radius expected {expected:.2f} px "
            f"within 1 px, got {radius:.1f}")
        centre = (np.array(mask.shape) - 1) / 2
        offset = np.abs([rows.mean() - centre[0], columns.mean() - centre[1]]).max()
        assert offset < 0.5, f"{size} px, scale {factor}: disc off centre by {offset:.2f} px"
    assert matching.scaled_templates(size) is matching.scaled_templates(size), "cached per size"
    assert matching.nearby(scale) >= 1


def test_find_target_agrees_across_sizes():
    # The same scene at 400 and at 800 px: the 800 px pixel u is 2 u + 0.5 of the 400 px one
    # (pixel centres at integers), and each is within a pixel of the sphere's projection.
    found = {}
    for size in (400, 800):
        with ivrkit.Sim(image_size=size) as sim:
            sim.set_joints([0.0, 0.4, -0.3, 0.6])
            sim.step(4.0)
            images, truth = sim.render(), sim.truth()
            found[size] = [vision.find_target(image) for image in images]
            for k, camera in enumerate(sim.cameras):
                error = np.linalg.norm(found[size][k] - camera.project(truth.target))
                assert error < 1.0, (f"{size} px, camera {k + 1}: target expected within 1 px "
                                     f"of its projection, got {error:.2f} px")
    for k in (0, 1):
        difference = np.linalg.norm(2 * found[400][k] + 0.5 - found[800][k])
        assert difference < 2.0, (f"camera {k + 1}: 400 px result doubled expected within 2 px "
                                  f"of the 800 px one, got {difference:.2f} px")


def test_image_scale_is_the_focal_lengths_ratio():
    for size in SIZES:
        cam = default_cameras(size)[0]
        assert colours.image_scale((size, size, 3)) == pytest.approx(
            cam.focal_length / default_cameras(800)[0].focal_length)
