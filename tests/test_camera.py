"""The cameras: the simulator's projection, rays, and agreement with pybullet's renderer."""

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


def test_the_simulators_projection_is_the_pinhole_of_the_cameras_frame(rng):
    """``project`` (the renderer's matrices, NDC, viewport) lands where the pinhole model of the
    camera's frame says, within 1e-6 px, for cameras anywhere, of any size and field of view."""
    for _ in range(20):
        direction = rng.normal(size=3) * [1, 1, 0.3]
        cam = Camera(position=direction / np.linalg.norm(direction) * rng.uniform(5, 20),
                     look_at=rng.uniform(-3, 3, size=3), width=int(rng.integers(64, 1200)),
                     height=int(rng.integers(64, 1200)), fov=rng.uniform(20, 120))
        points = rng.uniform(-8, 10, size=(100, 3))
        xyz = (points - cam.position) @ cam.rotation.T
        front = xyz[:, 2] > 0
        pinhole = cam.principal_point + cam.focal_length * xyz[front, :2] / xyz[front, 2:]
        np.testing.assert_allclose(cam.project(points[front]), pinhole, rtol=0, atol=1e-6)
        np.testing.assert_allclose(cam.to_camera(points), xyz, rtol=0, atol=1e-9)
        assert np.isnan(cam.project(points[~front])).all()


def test_points_behind_the_camera_project_to_nan():
    cam = default_cameras(800)[0]
    assert np.all(np.isnan(cam.project([30.0, 0.0, 5.5])))


#: What the "Pixels" convention of docs/design.md states, at 800 px: the centroid of a fully visible
#: sphere's rendered pixels against Camera.project of its centre, and against the centre of the
#: outline Camera.project predicts for it; (median, max) in pixels, each at most this. Measured
#: with this test's method over 300 random configurations at random times (1281 spheres): median
#: 0.124 and max 0.253 px to the centre, 0.038 and 0.201 px to the outline.
CENTROID_TO_CENTRE_PX = (0.13, 0.26)
CENTROID_TO_OUTLINE_PX = (0.04, 0.21)


def _outline(cam, centre, radius, n=360):
    """The sphere's outline as ``cam.project`` draws it, and the centre of the area it encloses.

    The outline is the projection of the circle where the camera's rays graze the sphere. Off
    the optical axis it is an ellipse whose centre lies a little farther out than the projected
    centre of the sphere (perspective), which is why a centroid is not a projected centre.

    Returns
    -------
    outline : (n, 2) float, pixels
    area_centre : (2,) float, pixels
    """
    offset = centre - np.asarray(cam.position)
    distance = np.linalg.norm(offset)
    axis = offset / distance
    side = np.cross(axis, [0.0, 0.0, 1.0])
    side /= np.linalg.norm(side)
    across = np.cross(axis, side)
    angle = np.linspace(0, 2 * np.pi, n, endpoint=False)[:, None]
    touch = (np.asarray(cam.position) + axis * (distance - radius ** 2 / distance)
             + radius * np.sqrt(1 - (radius / distance) ** 2)
             * (np.cos(angle) * side + np.sin(angle) * across))
    uv = cam.project(touch)
    u, v = uv.T
    u1, v1 = np.roll(u, -1), np.roll(v, -1)
    cross = u * v1 - u1 * v  # the shoelace formula: area and centroid of the polygon
    area = cross.sum() / 2
    return uv, np.array([((u + u1) * cross).sum(), ((v + v1) * cross).sum()]) / (6 * area)


def _hidden_by_link(cam, centre, radius, start, end, link_radius):
    """Whether a link cylinder from ``start`` to ``end`` hides any of the sphere from ``cam``.

    A link leaves its sphere at the rim, where the segmentation cannot tell a link in front of the
    sphere from one behind it; geometry can: some point of the cylinder outside the sphere lies on
    a ray to the sphere, nearer than the sphere. The renderer draws the sphere as a mesh inside
    the true sphere, so "nearer" allows a tenth of the radius, and the cylinder is sampled every
    5 mm along its axis (a link can hide a sliver only a centimetre long).
    """
    length = np.linalg.norm(end - start)
    axis = (end - start) / length
    side = np.cross(axis, [0.3, 0.5, 0.8])
    side /= np.linalg.norm(side)
    across = np.cross(axis, side)
    along = np.append(np.arange(0, length, 0.005), length)[:, None, None]
    angle = np.linspace(0, 2 * np.pi, 64, endpoint=False)[None, :, None]
    surface = (start + along * axis
               + link_radius * (np.cos(angle) * side + np.sin(angle) * across)).reshape(-1, 3)
    surface = surface[np.linalg.norm(surface - centre, axis=1) > radius]
    rays = surface - np.asarray(cam.position)
    depth = np.linalg.norm(rays, axis=1)
    to_centre = centre - np.asarray(cam.position)
    b = (rays / depth[:, None]) @ to_centre
    discriminant = b ** 2 - (to_centre @ to_centre - radius ** 2)
    meets_sphere = discriminant > 0
    entry = b - np.sqrt(np.where(meets_sphere, discriminant, 0.0))
    return bool(np.any(meets_sphere & (depth < entry + 0.1 * radius)))


def _links(spheres):
    """Each sphere's own link cylinders: mask name -> (start, end, radius), from robot.urdf."""
    yellow, blue, green, red = (spheres[colour] for colour in ivrkit.geometry.SPHERE_COLOURS)
    radii = ivrkit.geometry.LINK_RADII
    link1 = (np.array([0.0, 0.0, 0.9]), blue, radii[0])  # its visible part starts at z = 0.9
    link2, link3 = (blue, green, radii[1]), (green, red, radii[2])
    return {"yellow": {"link1": link1}, "blue": {"link1": link1, "link2": link2},
            "green": {"link2": link2, "link3": link3}, "red": {"link3": link3}, "target": {}}


def test_projection_agrees_with_the_renderer_as_the_design_page_states(rng):
    """Rendered sphere centroids against ``Camera.project``, at docs/design.md's figures.

    Over 30 random configurations (the target moving along its path), every sphere that is fully
    visible: nothing else drawn within 2 px of its outline, no link of its own in front of it, and
    the outline inside the image. The pixels are the renderer's own (``Sim.segmentation``).
    """
    radii = dict(ivrkit.geometry.SPHERE_RADII, target=ivrkit.geometry.TARGET_RADIUS)
    to_centre, to_outline, names = [], [], []
    with ivrkit.Sim(image_size=800) as sim:
        size = sim.config.image_size
        rows, columns = np.mgrid[:size, :size]
        for q in random_joints(rng, 30):
            sim.set_joints(q)
            sim.step(1.0)
            truth = sim.truth()
            centres = dict(truth.spheres, target=truth.target)
            links = _links(truth.spheres)
            for cam, masks in zip(sim.cameras, sim.segmentation()):
                for name, centre in centres.items():
                    outline, outline_centre = _outline(cam, centre, radii[name])
                    if outline.min() < 2 or outline.max() > size - 3:
                        continue
                    reach = np.linalg.norm(outline - outline_centre, axis=1).max() + 2
                    near = np.hypot(columns - outline_centre[0], rows - outline_centre[1]) < reach
                    others = [mask for part, mask in masks.items()
                              if part != name and part not in links[name]]
                    if np.any(np.logical_or.reduce(others) & near):
                        continue
                    if any(_hidden_by_link(cam, centre, radii[name], *link)
                           for link in links[name].values()):
                        continue
                    v, u = np.nonzero(masks[name])
                    centroid = np.array([u.mean(), v.mean()])
                    to_centre.append(np.linalg.norm(centroid - cam.project(centre)))
                    to_outline.append(np.linalg.norm(centroid - outline_centre))
                    names.append(name)
    arm = sum(name in ("green", "red") for name in names)
    assert len(names) >= 100 and arm >= 10, (
        f"expected >= 100 fully visible spheres, >= 10 of them on the moving arm; got "
        f"{len(names)}, {arm} on the arm")
    for what, errors, (median, largest) in (
            ("Camera.project of its centre", to_centre, CENTROID_TO_CENTRE_PX),
            ("the centre of its projected outline", to_outline, CENTROID_TO_OUTLINE_PX)):
        errors = np.array(errors)
        assert np.median(errors) <= median and errors.max() <= largest, (
            f"centroid of a fully visible sphere vs {what}: expected median <= {median} px and "
            f"max <= {largest} px (docs/design.md), got median {np.median(errors):.3f} px, max "
            f"{errors.max():.3f} px over {len(errors)} spheres")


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
