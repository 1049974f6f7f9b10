"""The orange target sphere and the orange box: find them in the images, locate them in 3-D.

:mod:`ivrkit.vision.matching` says where the orange looks like the sphere and where like the box
(template matching). The template peak is only good to a pixel or so, so the sphere's centre is
then refined like a joint sphere's (:func:`ivrkit.vision.detection.sphere_centre`): the orange pixels
near the peak that are connected to it, minus any under the box template, are fitted by their
silhouette, which copes with the arm hiding part of the sphere. The box's centre is the centroid
of its connected orange, the sphere's part left out. Both are then triangulated from the two
cameras like the joint spheres (:func:`ivrkit.vision.reconstruction.triangulate`).

>>> import ivrkit
>>> with ivrkit.Sim(image_size=800) as sim:
...     image = sim.render()[0]
...     truth = sim.cameras[0].project(sim.truth().target)
>>> bool(np.linalg.norm(find_target(image) - truth) < 0.5)
True
"""

from dataclasses import dataclass

import cv2
import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_image
from ivrkit.vision.colours import _classify
from ivrkit.vision.detection import _sphere_circle, blob
from ivrkit.vision.matching import (TemplateMatch, _match, _scaled, _sphere_radius, nearby,
                                    template_masks)
from ivrkit.vision.reconstruction import _check_cameras, _check_images, _intersect_rays, _ray

#: Orange pixels up to SPHERE_REACH sphere radii from the sphere's template peak are its, if they
#: are connected to orange within CORE radii of the peak.
SPHERE_REACH = 1.4
CORE = 0.6



def _box_footprint(match, points):
    """Which of ``points`` lie under the box template placed at the box peak (grown 1 px)."""
    if match.box is None:
        return np.zeros(len(points), bool)
    # Grown by a pixel, the half-pixel steps of the rasterised outline, at any image size.
    footprint = cv2.dilate(_scaled(template_masks()["box"], match.image_scale * match.box_scale),
                           np.ones((3, 3), np.uint8))
    th, tw = footprint.shape
    local = np.round(points - match.box).astype(int) + np.array([tw // 2, th // 2])
    inside = (local[:, 0] >= 0) & (local[:, 0] < tw) & (local[:, 1] >= 0) & (local[:, 1] < th)
    result = np.zeros(len(points), bool)
    result[inside] = footprint[local[inside, 1], local[inside, 0]] > 0
    return result


def _pieces(labelled, match):
    """The orange pixels of the match region and the connected piece each belongs to."""
    u0, v0 = match.offset
    height, width = match.mask.shape
    points = labelled.pixels["orange"]
    points = points[(points[:, 0] < u0 + width) & (points[:, 1] < v0 + height)]
    _, pieces = cv2.connectedComponents(match.mask.astype(np.uint8), connectivity=8)
    return points, pieces[points[:, 1] - v0, points[:, 0] - u0]


def _near_piece(points, piece, centre, core):
    """Which points are in a piece that comes within ``core`` pixels of ``centre``."""
    distance2 = ((points - centre) ** 2).sum(axis=1)
    return np.isin(piece, np.unique(piece[distance2 <= core ** 2])), distance2


def _sphere_pixels(points, piece, match):
    """The orange pixels that belong to the sphere found by ``match``.

    Those within reach of the template peak, in a connected piece of orange that comes near the
    peak (so that a bit of box beside the sphere is left out), and not under the box template
    placed at the box peak.
    """
    radius = _sphere_radius(match.image_scale) * match.sphere_scale
    keep, distance2 = _near_piece(points, piece, match.sphere, CORE * radius)
    keep &= distance2 <= (SPHERE_REACH * radius) ** 2
    return points[keep & ~_box_footprint(match, points)]


def _box_pixels(points, piece, match):
    """The orange pixels that belong to the box found by ``match``: its connected piece, minus
    whatever lies within the sphere's reach."""
    keep, _ = _near_piece(points, piece, match.box, nearby(match.image_scale))
    if match.sphere is not None:
        reach = SPHERE_REACH * _sphere_radius(match.image_scale) * match.sphere_scale
        keep &= ((points - match.sphere) ** 2).sum(axis=1) > reach ** 2
    return points[keep]


@dataclass(frozen=True)
class _Orange:
    """What one image shows of the target and the box."""

    target: np.ndarray        # (2,) uv or None
    target_radius: float      # disc radius, pixels (NaN if not found)
    box: np.ndarray           # (2,) uv or None
    match: TemplateMatch      # or None without orange


def _detect(labelled):
    """Target and box in one labelled image."""
    match = _match(labelled)
    if match is None:
        return _Orange(None, float("nan"), None, None)
    points, piece = _pieces(labelled, match)
    target, radius = None, float("nan")
    if match.sphere is not None:
        found = blob(labelled, "orange", _sphere_pixels(points, piece, match))
        if found is not None:
            target, radius, _ = _sphere_circle(found, None)
        if target is None:  # too few pixels, or a disc whose outline fits no circle
            target, radius = match.sphere, _sphere_radius(match.image_scale) * match.sphere_scale
    box = None
    if match.box is not None:
        box_points = _box_pixels(points, piece, match)
        box = box_points.mean(axis=0) if len(box_points) else match.box
    return _Orange(target, radius, box, match)


def find_target(image):
    """Find the orange target sphere in one image, never the box.

    Colour threshold, then template matching (:func:`match_templates`), then the centre refined by
    a silhouette circle fit (see the module docstring).

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    (2,) float or None
        ``uv`` of the sphere's centre, or None if no orange matches the sphere template better
        than the box template.

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((800, 800, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (70, 40), 11, (255, 153, 25), -1)          # an orange disc
    >>> _ = cv2.rectangle(image, (20, 30), (31, 51), (255, 153, 25), -1)  # an orange box
    >>> find_target(image)
    array([70., 40.])
    """
    check_image("image", image)
    return _detect(_classify(image)).target


def find_box(image):
    """Find the orange box in one image, never the sphere.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    (2,) float or None
        ``uv`` of the centroid of the box's pixels, or None if no orange matches the box
        template better than the sphere template.

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((800, 800, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (70, 40), 11, (255, 153, 25), -1)
    >>> _ = cv2.rectangle(image, (20, 30), (31, 51), (255, 153, 25), -1)
    >>> find_box(image)
    array([25.5, 40.5])
    """
    check_image("image", image)
    return _detect(_classify(image)).box


def _locate_target(detections, cameras):
    """Triangulate the target; seen by one camera only, go along its ray to the distance at which
    a sphere of the target's radius makes a disc of the radius seen."""
    seen = [k for k in (0, 1) if detections[k].target is not None]
    if len(seen) == 2:
        rays = [_ray(camera, d.target) for camera, d in zip(cameras, detections)]
        return _intersect_rays(*rays[0], *rays[1])[0][0]
    if len(seen) == 1:
        camera, found = cameras[seen[0]], detections[seen[0]]
        origin, direction = _ray(camera, found.target)
        distance = geometry.TARGET_RADIUS / np.sin(np.arctan(found.target_radius
                                                          / camera.focal_length))
        return origin[0] + distance * direction[0]
    return None


def _locate_box(detections, cameras):
    """Triangulate the box's two centroids (None unless both cameras see it)."""
    if detections[0].box is None or detections[1].box is None:
        return None
    rays = [_ray(camera, d.box) for camera, d in zip(cameras, detections)]
    return _intersect_rays(*rays[0], *rays[1])[0][0]


def locate_target(images, cameras):
    """Locate the orange target sphere in the world from the two camera images.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)

    Returns
    -------
    (3,) float or None, metres
        The triangulated centre (:func:`ivrkit.vision.reconstruction.triangulate`), or None unless both
        cameras find the sphere.

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a pair of valid images and cameras.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800) as sim:
    ...     error = locate_target(sim.render(), sim.cameras) - sim.truth().target
    >>> bool(np.linalg.norm(error) < 0.02)
    True
    """
    images, cameras = _check_images(images), _check_cameras(cameras)
    return _locate_target([_detect(_classify(image)) for image in images], cameras)


def locate_box(images, cameras):
    """Locate the orange box in the world from the two camera images.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)

    Returns
    -------
    (3,) float or None, metres
        The triangulated centroid, or None unless both cameras find the box.

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a pair of valid images and cameras.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800) as sim:
    ...     error = locate_box(sim.render(), sim.cameras) - sim.truth().box
    >>> bool(np.linalg.norm(error) < 0.1)
    True
    """
    images, cameras = _check_images(images), _check_cameras(cameras)
    return _locate_box([_detect(_classify(image)) for image in images], cameras)
