"""The pinhole camera: projection, rays, and agreement with pybullet's renderer."""

import numpy as np
import pytest

import ivrkit
from ivrkit.camera import Camera, default_cameras
from conftest import random_joints


def test_the_cameras_see_the_planes_the_spec_says(rng):
    cam1, cam2 = default_cameras(800)
    centre = np.array([0.0, 0.0, 5.5])
    step = 0.5
    # camera 1: u grows with +y, v grows with -z; camera 2: u grows with +x
    du1 = cam1.project(centre + [0, step, 0]) - cam1.project(centre)
    dv1 = cam1.project(centre + [0, 0, step]) - cam1.project(centre)
    du2 = cam2.project(centre + [step, 0, 0]) - cam2.project(centre)
    expected = cam1.focal_length * step / 18
    np.testing.assert_allclose(du1, [expected, 0], atol=1e-9)
    np.testing.assert_allclose(dv1, [0, -expected], atol=1e-9)
    np.testing.assert_allclose(du2, [expected, 0], atol=1e-9)


def test_focal_length_is_400_over_tan_40_degrees():
    cam = default_cameras(800)[0]
    assert cam.focal_length == pytest.approx(400 / np.tan(np.radians(40)), rel=1e-12)
    np.testing.assert_allclose(cam.principal_point, [399.5, 399.5])


def test_ray_through_a_projected_point_passes_through_the_point(rng):
    for cam in default_cameras(400):
        points = rng.uniform(-6, 9, size=(50, 3))
        origins, directions = cam.ray(cam.project(points))
        offsets = points - origins
        along = np.sum(offsets * directions, axis=1, keepdims=True)
        miss = np.linalg.norm(offsets - along * directions, axis=1)
        assert miss.max() < 1e-9, f"rays miss their points by up to {miss.max():.2e} m (tol 1e-9)"
        np.testing.assert_allclose(np.linalg.norm(directions, axis=1), 1.0)


def test_two_rays_triangulate_the_point(rng):
    cam1, cam2 = default_cameras(800)
    for point in rng.uniform(-5, 8, size=(20, 3)):
        (o1, d1), (o2, d2) = cam1.ray(cam1.project(point)), cam2.ray(cam2.project(point))
        # closest points of the two lines, from the normal equations
        a = np.array([[d1 @ d1, -d1 @ d2], [d1 @ d2, -d2 @ d2]])
        s, u = np.linalg.solve(a, [(o2 - o1) @ d1, (o2 - o1) @ d2])
        midpoint = (o1 + s * d1 + o2 + u * d2) / 2
        np.testing.assert_allclose(midpoint, point, atol=1e-9)


def test_points_behind_the_camera_project_to_nan():
    cam = default_cameras(800)[0]
    assert np.all(np.isnan(cam.project([30.0, 0.0, 5.5])))


def test_projection_agrees_with_the_renderer_within_one_pixel(rng):
    """Every unoccluded sphere's pixel centroid lies within 1 px of its projected centre."""
    checked = 0
    with ivrkit.Sim(image_size=800) as sim:
        for q in random_joints(rng, 8):
            sim.set_joints(q)
            sim.step(0.1)
            truth = sim.truth()
            centres = dict(truth.spheres, target=truth.target)
            radii = dict(ivrkit.world.SPHERE_RADII, target=ivrkit.world.TARGET_RADIUS)
            for cam, masks in zip(sim.cameras, sim.segmentation()):
                for name, centre in centres.items():
                    v, u = np.nonzero(masks[name])
                    distance = np.linalg.norm(centre - cam.position)
                    full_area = np.pi * (radii[name] * cam.focal_length / distance) ** 2
                    if len(u) < 0.9 * full_area:  # the renderer's sphere meshes cover ~94% of the disc
                        continue  # partly hidden: its centroid is not its centre
                    error = np.hypot(u.mean() - cam.project(centre)[0],
                                     v.mean() - cam.project(centre)[1])
                    assert error <= 1.0, f"{name}: centroid {error:.2f} px from projection (tol 1)"
                    checked += 1
    assert checked >= 30, f"only {checked} unoccluded spheres were checked (expected >= 30)"


@pytest.mark.parametrize("kwargs, error, message", [
    ({"position": (1, 2)}, ValueError, r"position must have shape \(3,\), got \(2,\)"),
    ({"position": (np.nan, 0, 0)}, ValueError, r"position must be finite"),
    ({"up": (-1, 0, 0)}, ValueError, r"up must not be parallel"),
    ({"fov": 0}, ValueError, r"fov must be > 0, got 0"),
    ({"width": 0}, ValueError, r"width must be >= 1, got 0"),
    ({"width": 10.5}, TypeError, r"width must be an integer, got float"),
    ({"look_at": (18, 0, 5.5)}, ValueError, r"look_at must differ from position"),
])
def test_bad_camera_parameters_are_refused(kwargs, error, message):
    with pytest.raises(error, match=message):
        Camera(**kwargs)


@pytest.mark.parametrize("call, error, message", [
    (lambda cam: cam.project([1, 2]), ValueError, r"points must have shape \(3,\) or \(n, 3\), got \(2,\)"),
    (lambda cam: cam.project([[1, 2, np.inf]]), ValueError, r"points must be finite"),
    (lambda cam: cam.project("abc"), TypeError, r"points must be an array of numbers"),
    (lambda cam: cam.ray([1, 2, 3]), ValueError, r"uv must have shape \(2,\) or \(n, 2\), got \(3,\)"),
    (lambda cam: cam.ray([np.nan, 2]), ValueError, r"uv must be finite, got uv\[0\]=nan"),
    (lambda cam: default_cameras(8), ValueError, r"image_size must be in \[16, 4096\], got 8"),
])
def test_bad_camera_input_is_refused(call, error, message):
    with pytest.raises(error, match=message):
        call(default_cameras(100)[0])
