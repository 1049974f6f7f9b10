"""2-D to 3-D: from a point's pixels in the two cameras to its position in the world.

Two ways, the report's first and its second:

*Naive orthogonal cameras* (:func:`naive_reconstruction`). Pretend each camera looks straight along
an axis without perspective, so a pixel offset is a world offset times a constant scale. Camera 1
looks along -x and gives (y, z), camera 2 looks along +y and gives (x, z):

.. math::

    y = s\\,(u_1 - u_1^0), \\quad x = s\\,(u_2 - u_2^0), \\quad
    z = -\\tfrac{s}{2}\\left[(v_1 - v_1^0) + (v_2 - v_2^0)\\right]

with :math:`(u^0, v^0)` the yellow sphere's pixel (the origin) and :math:`s` metres per pixel,
measured from the known 2.5 m between the yellow and the blue sphere. It breaks down as a point
comes nearer to one camera or leaves its axis: perspective makes near things bigger.

*Pinhole cameras and triangulation* (:func:`triangulate`). Each pixel is a ray
:math:`o + s\\,d` (:meth:`ivrkit.Camera.ray`). Two rays of the same point meet there; with noisy
pixels they pass close by, and the estimate is the midpoint of their closest approach
(:func:`intersect_rays`).

:func:`locate_spheres` runs the whole chain for the four joint spheres, including what to do when a
camera does not see a sphere (see there).

Conventions: world frame = robot base frame, metres; pixels ``uv`` with v down.

>>> import ivrkit, numpy as np
>>> cam1, cam2 = ivrkit.camera.default_cameras()
>>> p = np.array([1.0, -2.0, 6.0])
>>> triangulate(cam1.project(p), cam2.project(p), cam1, cam2).round(6)
array([ 1., -2.,  6.])
"""

import numpy as np

from ivrkit import geometry
from ivrkit.camera import Camera
from ivrkit.checks import check_array, check_image, check_number
from ivrkit.vision.colours import _BACKGROUND, _classify
from ivrkit.vision.detection import _find_spheres, _sphere_circle, blob, min_silhouette

#: For each sphere, the sphere it hangs from and the link length between their centres, m.
#: Used to place a sphere that only one camera sees.
PARENTS = {"yellow": ("blue", geometry.LINK_LENGTHS[0]),
           "blue": ("yellow", geometry.LINK_LENGTHS[0]),
           "green": ("blue", geometry.LINK_LENGTHS[1]),
           "red": ("green", geometry.LINK_LENGTHS[2])}

#: A partly hidden disc showing fewer pixels than this fraction of its full area is fitted with
#: the radius that its first 3-D estimate predicts (its silhouette alone is too short an arc).
MOSTLY_HIDDEN = 0.35

# The tolerances in metres below are an 800 px image's: a pixel there is about 3.8 cm at the
# arm's 18 m from a camera, and in an image of scale s (:func:`~ivrkit.vision.colours.image_scale`) 1/s times that,
# so they are divided by s (:func:`_metres`); the sphere centres' errors grow alike.

#: A sphere seen by one camera only is placed within this of one link length from its parent
#: (m, in an 800 px image), searching its ray in steps of RAY_STEP (m).
LINK_TOLERANCE = 0.05
RAY_STEP = 0.01

#: How well the parent's position fixes the link length of such a sphere, m (800 px).
LINK_PRECISION = 0.01

#: A sphere counts as hidden where this fraction of its disc would be covered (a few of its
#: pixels may peek out, too few to be found, and the disc's rim is uncertain by a pixel).
HIDDEN = 0.9

#: Two rays through a sphere's centres that pass further apart than this (m, in an 800 px
#: image) disagree: the sphere is left unlocated. (Over random configurations they pass within
#: 2.2 cm at 800 px.)
MAX_GAP = 0.04

#: A disc showing less than this fraction of itself is a sliver, too little to triangulate
#: with: the sphere is placed from the other camera and the link length instead.
BARELY_SEEN = 0.12


def intersect_rays(origin1, direction1, origin2, direction2):
    """The point midway between two rays where they pass closest, and how far apart they are.

    With :math:`w = o_1 - o_2`, the closest points :math:`o_1 + s\\,d_1` and :math:`o_2 + t\\,d_2`
    make the joining segment perpendicular to both rays:

    .. math::

        \\begin{pmatrix} d_1\\cdot d_1 & -d_1\\cdot d_2 \\\\ d_1\\cdot d_2 & -d_2\\cdot d_2
        \\end{pmatrix} \\begin{pmatrix} s \\\\ t \\end{pmatrix}
        = -\\begin{pmatrix} d_1\\cdot w \\\\ d_2\\cdot w \\end{pmatrix}

    Parameters
    ----------
    origin1, direction1, origin2, direction2 : (3,) or (n, 3) float
        The rays; directions need not be unit vectors.

    Returns
    -------
    point : (3,) or (n, 3) float
        Midpoint of the shortest segment between the rays.
    gap : float or (n,) float
        Length of that segment (0 if the rays meet).

    Raises
    ------
    ValueError
        If an input has the wrong shape or is not finite, or two rays are parallel.

    >>> point, gap = intersect_rays([0, 0, 0], [1, 0, 0], [1, -1, 1], [0, 1, 0])
    >>> point, float(gap)
    (array([1. , 0. , 0.5]), 1.0)
    """
    single = np.ndim(origin1) == 1
    arrays = [check_array(name, value, (3,) if single else (None, 3))
              for name, value in (("origin1", origin1), ("direction1", direction1),
                                  ("origin2", origin2), ("direction2", direction2))]
    o1, d1, o2, d2 = (a[None] if single else a for a in arrays)
    point, gap = _intersect_rays(o1, d1, o2, d2)
    return (point[0], float(gap[0])) if single else (point, gap)


def _intersect_rays(o1, d1, o2, d2):
    w = o1 - o2
    a, b, c = (d1 * d1).sum(1), (d1 * d2).sum(1), (d2 * d2).sum(1)
    d, e = (d1 * w).sum(1), (d2 * w).sum(1)
    denominator = a * c - b * b
    if np.any(np.abs(denominator) < 1e-12 * a * c):
        raise ValueError("the two rays are parallel: they have no single closest point")
    s = (b * e - c * d) / denominator
    t = (a * e - b * d) / denominator
    p1, p2 = o1 + s[:, None] * d1, o2 + t[:, None] * d2
    return (p1 + p2) / 2, np.linalg.norm(p1 - p2, axis=1)


def triangulate(uv1, uv2, cam1, cam2):
    """Recover a world point from its pixel in each of two pinhole cameras.

    Parameters
    ----------
    uv1, uv2 : (2,) or (n, 2) float, pixels
        The point in camera 1's and camera 2's image.
    cam1, cam2 : Camera

    Returns
    -------
    (3,) or (n, 3) float, metres
        The midpoint of the closest approach of the two rays (:func:`intersect_rays`).

    Raises
    ------
    TypeError
        If a camera is not an :class:`ivrkit.Camera`.
    ValueError
        If a pixel array has the wrong shape or is not finite.

    >>> from ivrkit.camera import default_cameras
    >>> cam1, cam2 = default_cameras()
    >>> point = triangulate([399.5, 399.5], [399.5, 399.5], cam1, cam2)   # both image centres
    >>> point.round(9) + 0.0   # to a nanometre (and no -0.)
    array([0. , 0. , 5.5])
    """
    for name, cam in (("cam1", cam1), ("cam2", cam2)):
        _check_camera(name, cam)
    single = np.ndim(uv1) == 1
    shape = (2,) if single else (None, 2)
    uv1, uv2 = check_array("uv1", uv1, shape), check_array("uv2", uv2, shape)
    if uv1.shape != uv2.shape:
        raise ValueError(f"uv1 and uv2 must have the same shape, got {uv1.shape} and {uv2.shape}")
    o1, d1 = cam1.ray(np.atleast_2d(uv1))
    o2, d2 = cam2.ray(np.atleast_2d(uv2))
    point, _ = _intersect_rays(o1, d1, o2, d2)
    return point[0] if single else point


def naive_reconstruction(uv1, uv2, *, origin1, origin2, metres_per_pixel):
    """Recover a world point as if both cameras were orthographic (the report's first attempt).

    Camera 1 gives y (from u) and z (from v), camera 2 gives x (from u) and z again; z is their
    mean (see the module docstring for the formula).

    Parameters
    ----------
    uv1, uv2 : (2,) or (n, 2) float, pixels
        The point in camera 1's and camera 2's image.
    origin1, origin2 : (2,) float, pixels
        Where the world origin (the yellow sphere) is in each image.
    metres_per_pixel : float
        The scale, for example 2.5 m over the yellow-to-blue pixel distance
        (:func:`naive_scale`).

    Returns
    -------
    (3,) or (n, 3) float, metres

    Raises
    ------
    ValueError
        On wrong shapes, non-finite values or a non-positive scale.

    >>> naive_reconstruction([420, 300], [380, 300], origin1=[400, 500], origin2=[400, 500],
    ...                      metres_per_pixel=0.04)
    array([-0.8,  0.8,  8. ])
    """
    single = np.ndim(uv1) == 1
    shape = (2,) if single else (None, 2)
    uv1, uv2 = check_array("uv1", uv1, shape), check_array("uv2", uv2, shape)
    origin1, origin2 = check_array("origin1", origin1, (2,)), check_array("origin2", origin2, (2,))
    scale = check_number("metres_per_pixel", metres_per_pixel, low=0, low_open=True)
    d1, d2 = np.atleast_2d(uv1) - origin1, np.atleast_2d(uv2) - origin2
    point = np.column_stack([d2[:, 0], d1[:, 0], -(d1[:, 1] + d2[:, 1]) / 2]) * scale
    return point[0] if single else point


def naive_scale(uv_yellow, uv_blue):
    """Metres per pixel from the yellow and blue spheres' pixels, 2.5 m apart in the world.

    .. math::

        s = \\frac{2.5\\ \\mathrm{m}}{\\lVert uv_{\\mathrm{blue}} - uv_{\\mathrm{yellow}}\\rVert}

    Parameters
    ----------
    uv_yellow, uv_blue : (2,) float, pixels

    Returns
    -------
    float, metres per pixel

    Raises
    ------
    ValueError
        If the two pixels coincide or are not finite ``(2,)`` arrays.

    >>> naive_scale([400, 500], [400, 450])
    0.05
    """
    distance = np.linalg.norm(check_array("uv_blue", uv_blue, (2,))
                              - check_array("uv_yellow", uv_yellow, (2,)))
    if distance == 0:
        raise ValueError("uv_yellow and uv_blue must differ, got the same pixel for both")
    return geometry.LINK_LENGTHS[0] / float(distance)


def locate_spheres_naive(images):
    """Locate the four joint spheres with the naive orthogonal-camera model.

    The yellow sphere's pixels are the origin and the yellow-to-blue distance gives the scale in
    each image; every sphere then goes through :func:`naive_reconstruction`. Cameras are not used:
    that is the point, and the flaw, of the method.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB

    Returns
    -------
    dict of str -> (3,) float or None, metres
        None for a sphere missing from either image (or everything, if yellow or blue is).

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=200) as sim:
    ...     spheres = locate_spheres_naive(sim.render())
    >>> spheres["red"].round(1)              # truly (0, 0, 9): perspective shrinks it
    array([0. , 0. , 8.9])
    """
    labelled_images = [_classify(image) for image in _check_images(images)]
    centres = [_find_spheres(labelled, {})[0] for labelled in labelled_images]
    if any(c[name] is None for c in centres for name in ("yellow", "blue")):
        return dict.fromkeys(geometry.SPHERE_COLOURS)
    scale = np.mean([naive_scale(c["yellow"], c["blue"]) for c in centres])
    result = {}
    for colour in geometry.SPHERE_COLOURS:
        uv1, uv2 = centres[0][colour], centres[1][colour]
        result[colour] = None if uv1 is None or uv2 is None else naive_reconstruction(
            uv1, uv2, origin1=centres[0]["yellow"], origin2=centres[1]["yellow"],
            metres_per_pixel=scale)
    return result


def locate_spheres(images, cameras):
    """Locate the four joint spheres in the world from the two camera images.

    Each image's sphere centres come from :func:`ivrkit.vision.detection.find_spheres` (partly hidden
    discs are fitted by their silhouette). Then, from the base out, per sphere:

    - seen by both cameras: :func:`triangulate` the two pixels. A disc that shows less than
      :data:`MOSTLY_HIDDEN` of itself, or too little silhouette, is fitted again with the
      radius its first 3-D estimate predicts, and triangulated again; one that shows only a
      sliver (less than :data:`BARELY_SEEN`) is treated as seen by the other camera only,
      on the side where the sliver is. If the two rays still pass more than :data:`MAX_GAP`
      apart, the cameras disagree (the end effector half inside the orange sphere shows a
      ragged patch, not a disc) and the sphere is left unlocated;
    - seen by one camera only: the sphere lies on that camera's ray *and* one link length
      from the sphere it hangs from (:data:`PARENTS`: green 3.5 m from blue, red 3 m from
      green, yellow and blue 2.5 m apart), if that one is located. The ray meets that sphere of
      radius L in up to two places; the other camera did not see the sphere, so it must be
      hidden there behind something: of the places along the ray where it would be, the one
      nearest the link length is taken (see :func:`_hidden_on_ray`). Where the ray only grazes
      that sphere (link 3 across the view) the depth is uncertain by up to ~0.1 m;
    - seen by neither, or no located parent: None.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)
        The cameras that took them, e.g. ``sim.cameras``.

    Returns
    -------
    dict of str -> (3,) float or None, metres
        Keys ``"yellow"``, ``"blue"``, ``"green"``, ``"red"``.

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a pair of valid images and cameras.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=400) as sim:
    ...     sim.set_joints([0, 0.5, -0.3, 0.8])
    ...     spheres = locate_spheres(sim.render(), sim.cameras)
    ...     truth = sim.truth().spheres
    >>> bool(np.linalg.norm(spheres["red"] - truth["red"]) < 0.05)
    True
    """
    images = _check_images(images)
    cameras = _check_cameras(cameras)
    labelled_images = [_classify(image) for image in images]
    return _locate_spheres(labelled_images, cameras)[0]


def _sphere_discs(labelled):
    """One labelled image's sphere blobs and their circles, by colour (one view's work)."""
    blobs = {colour: blob(labelled, colour) for colour in geometry.SPHERE_COLOURS}
    return blobs, {colour: None if b is None else _sphere_circle(b, None)
                   for colour, b in blobs.items()}


def _locate_spheres(labelled_images, cameras, discs=None):
    """Sphere positions and, per camera, their pixel centres for labelled images.

    ``discs``: each image's :func:`_sphere_discs`, if they are made already.
    """
    if discs is None:
        discs = [_sphere_discs(labelled) for labelled in labelled_images]
    blobs, circles = [d[0] for d in discs], [d[1] for d in discs]
    uv = [{colour: None if c is None else c[0] for colour, c in camera.items()}
          for camera in circles]
    scale = labelled_images[0].scale
    located = {}
    # From the base out, so that a sphere's parent is placed before it.
    for colour in geometry.SPHERE_COLOURS:
        parent, length = PARENTS[colour]
        anchor = located.get(parent)
        seen = [k for k in (0, 1) if uv[k][colour] is not None]
        if len(seen) == 1 and anchor is not None:
            k = seen[0]
            located[colour] = _hidden_on_ray(cameras[k], uv[k][colour], anchor, length,
                                             labelled_images[1 - k], cameras[1 - k], colour,
                                             scale)
            continue
        if len(seen) < 2:
            located[colour] = None
            continue
        point = _triangulate_pair(uv, colour, cameras)
        radius = [_disc_radius(camera, point, geometry.SPHERE_RADII[colour]) for camera in cameras]
        shown = [len(blobs[k][colour].pixels) / (np.pi * radius[k] ** 2) for k in (0, 1)]
        worst = int(np.argmin(shown))
        if shown[worst] < BARELY_SEEN and shown[1 - worst] > 0.5 and anchor is not None:
            # A sliver: place the sphere from the other camera and the link length, on the
            # side where the sliver is.
            sliver = blobs[worst][colour].centroid
            point = _on_ray_at_distance(
                cameras[1 - worst], uv[1 - worst][colour], anchor, length,
                lambda p: -np.linalg.norm(cameras[worst].project(p) - sliver))
        else:
            # A disc that may be partly hidden and shows little silhouette is fitted again
            # with the radius that the first 3-D estimate predicts.
            for k in (0, 1):
                b, (_, _, hidden) = blobs[k][colour], circles[k][colour]
                if hidden and (shown[k] < MOSTLY_HIDDEN or b.free.sum() < min_silhouette(b.scale)):
                    uv[k][colour] = _sphere_circle(b, radius[k])[0]
            point, gap = _triangulate_pair(uv, colour, cameras, gap=True)
            if gap > _metres(MAX_GAP, scale):
                # The two rays miss each other: at least one centre is not the sphere's (say the
                # end effector half inside the orange sphere). Better unlocated than wrong.
                point = None
        located[colour] = point
    return located, uv


def _triangulate_pair(uv, colour, cameras, *, gap=False):
    o1, d1 = _ray(cameras[0], uv[0][colour])
    o2, d2 = _ray(cameras[1], uv[1][colour])
    point, distance = _intersect_rays(o1, d1, o2, d2)
    return (point[0], float(distance[0])) if gap else point[0]


def _ray(camera, uv):
    """:meth:`Camera.ray` for one checked pixel, as ``(1, 3)`` origin and direction."""
    direction = np.append((uv - camera.principal_point) / camera.focal_length, 1.0)
    direction = direction @ camera.rotation
    return np.asarray(camera.position)[None], (direction / np.linalg.norm(direction))[None]


def _disc_radius(camera, point, radius):
    """Radius in pixels of the disc a sphere of ``radius`` at ``point`` makes in ``camera``."""
    distance = np.linalg.norm(point - np.asarray(camera.position))
    return camera.focal_length * np.tan(np.arcsin(min(radius / distance, 0.99)))


def _on_ray_at_distance(camera, uv, anchor, length, score):
    """The point on ``camera``'s ray through ``uv`` at ``length`` from ``anchor``; of the two
    such points, the one ``score`` likes better. A ray that misses gives its closest point."""
    origin, direction = camera.ray(uv)
    offset = origin - anchor
    # |offset + s d|^2 = L^2  ->  s^2 + 2 (d.offset) s + |offset|^2 - L^2 = 0
    half_b = direction @ offset
    discriminant = half_b ** 2 - (offset @ offset - length ** 2)
    if discriminant <= 0:
        return origin - half_b * direction
    roots = -half_b + np.array([-1.0, 1.0]) * np.sqrt(discriminant)
    candidates = [origin + s * direction for s in roots if s > 0]
    if not candidates:
        return origin - half_b * direction
    return max(candidates, key=score)


def _hidden_on_ray(camera, uv, anchor, length, other_labelled, other_camera, colour, scale=1.0):
    """Place a sphere that only ``camera`` sees: on its ray, one link length (within
    :data:`LINK_TOLERANCE`) from ``anchor``, and hidden from the other camera.

    The ray is sampled every :data:`RAY_STEP` metres where the link length allows; of the
    stretches where the other camera would see the sphere covered (:data:`HIDDEN`), the
    one nearest the exact link length wins, and the middle of its samples within
    :data:`LINK_PRECISION` of the best is the estimate (both tolerances for an image of
    ``scale``, :func:`_metres`). Where the ray crosses the sphere of
    radius ``length`` that is the crossing; where it grazes it (link 3 across the camera's view),
    the link length hardly fixes the depth and the stretch that hides the sphere does.
    """
    origin, direction = camera.ray(uv)
    offset = origin - anchor
    half_b, c = direction @ offset, offset @ offset
    tolerance = _metres(LINK_TOLERANCE, scale)
    outer = half_b ** 2 - (c - (length + tolerance) ** 2)
    if outer <= 0:
        return origin - half_b * direction
    s = np.arange(-half_b - np.sqrt(outer), -half_b + np.sqrt(outer), RAY_STEP)
    points = origin + s[:, None] * direction
    misfit = np.abs(np.linalg.norm(points - anchor, axis=1) - length)
    keep = (misfit <= tolerance) & (s > 0)
    if not keep.any():
        return origin - half_b * direction
    s, points, misfit = s[keep], points[keep], misfit[keep]
    hidden = np.array([_hidden_fraction(other_labelled, other_camera, p, colour) for p in points])
    best = hidden >= min(HIDDEN, hidden.max() - 0.02)
    # Contiguous stretches of the best samples (a gap in s splits them).
    breaks = np.nonzero(np.diff(np.nonzero(best)[0]) > 1)[0] + 1
    stretches = np.split(np.nonzero(best)[0], breaks)
    chosen = min(stretches, key=lambda run: misfit[run].min())
    # Within it, the samples as near the link length as the parent's own error allows; their
    # middle (just the best one, unless the ray grazes).
    chosen = chosen[misfit[chosen] <= misfit[chosen].min() + _metres(LINK_PRECISION, scale)]
    return points[chosen[len(chosen) // 2]]


def _hidden_fraction(labelled, camera, point, colour):
    """Fraction of the disc where ``colour``'s sphere at ``point`` would appear that shows
    something else."""
    radius = geometry.SPHERE_RADII[colour]
    uv = camera.project(point)
    depth = camera.to_camera(point)[2]
    if not np.all(np.isfinite(uv)) or depth <= radius:
        return 0.0
    rho = max(camera.focal_length * radius / depth, 1.0)
    height, width = labelled.shape
    u0, v0 = int(max(np.floor(uv[0] - rho), 0)), int(max(np.floor(uv[1] - rho), 0))
    u1, v1 = int(min(np.ceil(uv[0] + rho) + 1, width)), int(min(np.ceil(uv[1] + rho) + 1, height))
    if u1 <= u0 or v1 <= v0:
        return 0.0
    vv, uu = np.mgrid[v0:v1, u0:u1]
    inside = (uu - uv[0]) ** 2 + (vv - uv[1]) ** 2 <= rho ** 2
    covered = labelled.labels_in(u0, v0, u1, v1) != _BACKGROUND
    return float(covered[inside].mean()) if inside.any() else 0.0


def _metres(tolerance, scale):
    """A tolerance in metres written for 800 px images, for an image of ``scale``: a pixel's
    width at a given distance is 1/s times an 800 px image's. Never tighter than at 800 px:
    beyond that the errors are no longer mostly the pixels'."""
    return tolerance / min(scale, 1.0)


def _check_camera(name, camera):
    if not isinstance(camera, Camera):
        raise TypeError(f"{name} must be an ivrkit.Camera, got {type(camera).__name__}")
    return camera


def _check_cameras(cameras):
    if not isinstance(cameras, (tuple, list)) or len(cameras) != 2:
        got = f"{type(cameras).__name__} of length {len(cameras)}" if hasattr(
            cameras, "__len__") else type(cameras).__name__
        raise ValueError(f"cameras must be a pair (cam1, cam2), got {got}")
    return tuple(_check_camera(f"cameras[{k}]", cam) for k, cam in enumerate(cameras))


def _check_images(images):
    if isinstance(images, np.ndarray) or not isinstance(images, (tuple, list)) or len(images) != 2:
        shape = getattr(images, "shape", None)
        got = f"an array of shape {shape}" if shape is not None else (
            f"{type(images).__name__} of length {len(images)}" if hasattr(images, "__len__")
            else type(images).__name__)
        raise ValueError(f"images must be a pair (image1, image2), got {got}")
    return tuple(check_image(f"images[{k}]", image) for k, image in enumerate(images))
