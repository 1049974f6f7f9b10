"""Pixels to discs, without colour: the black robot's spheres as circles in its dark silhouette.

On the black robot (``ivrkit.Sim(robot="black")``, option 4.3) the spheres are as dark as the
links, so colour cannot tell them apart, and a link in front of a sphere no longer hides it:
sphere and links are one dark silhouette. What is left is shape and size.

The dark, unsaturated pixels are the arm (:func:`dark_mask`, as in :mod:`ivrkit.vision.colours`:
the varying light keeps them below ``DARK_VALUE``, or below :func:`dark_value` in a light
brighter than the original's, and the white base disc above it). A sphere of radius R at depth
z is a disc of radius :math:`f R / z` pixels, a link a band of half-width
:math:`f r / z`; the spheres (0.7, 0.6, 0.4, 0.3 m) are about twice as wide as the links they
join (0.35, 0.2, 0.1 m). The distance transform of the silhouette (``cv2.distanceTransform``)
is, at each pixel, the radius of the largest disc around it that fits inside:

.. math:: D(p) = \\min_{q \\notin \\text{silhouette}} \\lVert p - q \\rVert ,

so its local maxima are disc centres, with D the disc's radius, or points on a band's middle
line. :func:`find_black_spheres` keeps a maximum as a disc where

- the circle 1.5 px outside it is mostly background (:data:`MIN_ROUND`): all of it but the
  links' joins for a disc, two short arcs for a band; and
- D falls away from it (:data:`MAX_SHOULDERS`, :data:`MIN_DROP`): to 0.87 of the peak half a
  radius out and to the links' half-width one radius out for a disc, while along a band's middle
  line it stays at the peak;

then refines each disc by a circle fit (:func:`ivrkit.vision.detection.fit_circle`) to the
silhouette's outline near it, leaving out the outline against the orange target and box, which
may hide part of it. A dark piece the orange cuts off (a link's end beside the box) can pass
for a disc: it may as well be a sphere behind the box, and one image cannot tell them apart. Which sphere each disc is, one image cannot say:
:func:`ivrkit.vision.black.locate_black_spheres` names them in 3-D.

Conventions: images ``(H, W, 3) uint8`` RGB; pixels ``uv`` with u to the right, v down, pixel
centres at integers.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=800, robot="black") as sim:
...     sim.set_joints([0.0, 0.5, -0.4, 0.9])
...     discs = find_black_spheres(sim.render()[0])
...     truth = sim.truth()
>>> len(discs)                                              # all four spheres
4
>>> uv = sim.cameras[0].project(truth.spheres["green"])
>>> bool(np.min(np.linalg.norm(discs[:, :2] - uv, axis=1)) < 0.5)   # pixels
True
"""

import cv2
import numpy as np

from ivrkit.checks import check_image
from ivrkit.vision.colours import DARK_VALUE, MIN_SATURATION, coarse_step, dark_value, image_scale
from ivrkit.vision.detection import fit_circle

#: A disc needs at least this much of the circle 1.5 px outside it to be background (0–1).
MIN_ROUND = 0.4

#: Away from a disc's centre the silhouette's distance transform must drop: at half a radius
#: and at one radius (keys) to at most these fractions of the peak (values), and at one radius
#: by at least MIN_DROP pixels. A disc falls to 0.87 and then to its links' half-width (at most
#: 0.6 of a sphere's radius, more where two discs overlap); along a band's middle line it
#: stays at the peak, give or take the pixel steps of a slanting band's edges.
#: MIN_DROP, like the ring 1.5 px outside a disc and the outline bands of the circle fit, is
#: a pixel step of a rasterised edge, the same at every image size, so it is not scaled with
#: the image; the sizes of things (MIN_RADIUS, the coarse pass) are.
MAX_SHOULDERS = {0.5: 0.9, 1.0: 0.9}
MIN_DROP = 1.5

#: Discs smaller than this radius are not searched for, pixels in an 800 px image (in
#: proportion in others, but at least 2): red, the smallest sphere, is at least 5.3 px across
#: its radius at the far side of the workspace.
MIN_RADIUS = 4.0

# Sample angles around a candidate.
_ANGLES = np.linspace(0, 2 * np.pi, 48, endpoint=False)
_SHOULDER_ANGLES = np.linspace(0, 2 * np.pi, 96, endpoint=False)

# Pixels kept around the arm's bounding box, in coarse steps (:func:`coarse_step`: the coarse
# pass may miss up to a step less one at each side).
_MARGIN_STEPS = 2

# The outline pixels within a band (pixels) of a disc's circle are fitted, twice: first a wide
# band around the distance transform's circle, then a narrow one around the fitted circle.
_BANDS = ((2.5, 2), (1.5, 3))


def dark_mask(image):
    """Which pixels are the black arm: dark and unsaturated.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    (H, W) uint8
        255 on the arm, 0 elsewhere (OpenCV's mask convention).

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((3, 4, 3), 255, np.uint8)
    >>> image[1, 1] = (20, 20, 20)            # the arm
    >>> image[1, 2] = (25, 15, 2)             # dark orange: saturated, not the arm
    >>> dark_mask(image)
    array([[  0,   0,   0,   0],
           [  0, 255,   0,   0],
           [  0,   0,   0,   0]], dtype=uint8)
    """
    check_image("image", image)
    return _dark(cv2.cvtColor(image, cv2.COLOR_RGB2HSV))


def _dark(hsv):
    return cv2.inRange(hsv, (0, 0, 0), (180, MIN_SATURATION - 1, dark_value(hsv) - 1))


def find_black_spheres(image):
    """Find the discs of the black spheres in one camera image, unnamed.

    See the module docstring: local maxima of the silhouette's distance transform that are
    round (:data:`MIN_ROUND`), each refined by a circle fit to the outline around it.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    (n, 3) float
        One row per disc: ``u``, ``v`` of its centre and its radius, pixels; largest first.
        Which sphere each is, one image cannot say: :func:`locate_black_spheres` names them.

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((100, 100, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (40, 50), 12, (20, 20, 20), -1)       # a sphere
    >>> _ = cv2.line(image, (40, 50), (90, 50), (20, 20, 20), 7)    # and its link
    >>> find_black_spheres(image).round()
    array([[40., 50., 12.]])
    """
    check_image("image", image)
    return _find(image)


def _find(image):
    """The ``(n, 3)`` discs of an image (see :func:`find_black_spheres`)."""
    height, width = image.shape[:2]
    # A coarse pass (every 4th pixel at 800 px) finds the arm's box; only that box is
    # converted to HSV.
    step = coarse_step(image.shape)
    margin = _MARGIN_STEPS * step
    small = image if step == 1 else cv2.resize(image, (width // step, height // step),
                                               interpolation=cv2.INTER_NEAREST)
    u, v, w, h = cv2.boundingRect(cv2.inRange(small, (0, 0, 0), (DARK_VALUE - 1,) * 3))
    if w == 0:
        return np.zeros((0, 3))
    u0, v0 = max(step * u - margin, 0), max(step * v - margin, 0)
    u1 = min(step * (u + w) + margin, width)
    v1 = min(step * (v + h) + margin, height)
    hsv = cv2.cvtColor(image[v0:v1, u0:u1], cv2.COLOR_RGB2HSV)
    # Framed in background, so that the distance transform and the outline see the image
    # border as background.
    roi = cv2.copyMakeBorder(_dark(hsv), 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    coloured = cv2.inRange(hsv, (0, MIN_SATURATION, 0), (180, 255, 255))
    coloured = cv2.copyMakeBorder(coloured, 1, 1, 1, 1, cv2.BORDER_CONSTANT, value=0)
    distance = cv2.distanceTransform(roi, cv2.DIST_L2, cv2.DIST_MASK_PRECISE)
    smallest = max(MIN_RADIUS * image_scale(image.shape), 2.0)
    peaks = (distance >= smallest) & (distance >= cv2.dilate(distance, np.ones((3, 3))))
    rows, cols = np.nonzero(peaks)
    radii = distance[rows, cols]
    order = np.argsort(-radii, kind="stable")
    rows, cols, radii = rows[order], cols[order], radii[order]
    keep = _roundness(roi, cols, rows, radii) >= MIN_ROUND
    for reach, most in MAX_SHOULDERS.items():
        keep &= _shoulder(distance, cols, rows, radii, reach) <= most * radii
    keep &= _shoulder(distance, cols, rows, radii, 1.0) <= radii - MIN_DROP
    outline = _outline(roi, coloured)
    discs = []
    for col, row, radius in zip(cols[keep], rows[keep], radii[keep]):
        if any(np.hypot(col - c, row - r) < max(rc, radius) for c, r, rc in discs):
            continue  # a weaker maximum inside a disc already found
        discs.append((float(col), float(row), float(radius)))
    found = [_refine_disc(outline, np.array([c, r]), rc) for c, r, rc in discs]
    found = np.array([disc for disc in found if disc is not None]).reshape(-1, 3)
    found[:, :2] += (u0 - 1, v0 - 1)
    return found[np.argsort(-found[:, 2], kind="stable")]


def _roundness(mask, cols, rows, radii):
    """Fraction of background on the circle 1.5 px outside each candidate's disc."""
    if len(cols) == 0:
        return np.zeros(0)
    reach = radii[:, None] + 1.5
    uu = np.rint(cols[:, None] + reach * np.cos(_ANGLES)).astype(int)
    vv = np.rint(rows[:, None] + reach * np.sin(_ANGLES)).astype(int)
    inside = (uu >= 0) & (vv >= 0) & (uu < mask.shape[1]) & (vv < mask.shape[0])
    dark = np.zeros(uu.shape, bool)
    dark[inside] = mask[vv[inside], uu[inside]] > 0
    return 1.0 - dark.mean(axis=1)


def _shoulder(distance, cols, rows, radii, reach):
    """The largest distance-transform value ``reach`` radii from each candidate (bilinear)."""
    if len(cols) == 0:
        return np.zeros(0)
    ring = reach * radii[:, None]
    uu = (cols[:, None] + ring * np.cos(_SHOULDER_ANGLES)).astype(np.float32)
    vv = (rows[:, None] + ring * np.sin(_SHOULDER_ANGLES)).astype(np.float32)
    return cv2.remap(distance, uu, vv, cv2.INTER_LINEAR).max(axis=1)


def _outline(mask, coloured):
    """``(m, 2)`` outline pixels of a mask, minus those next to coloured pixels (the target
    or the box, which may hide part of a sphere: there the outline is not the sphere's)."""
    contours, _ = cv2.findContours(mask, cv2.RETR_LIST, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return np.zeros((0, 2))
    points = np.concatenate([c.reshape(-1, 2) for c in contours])
    near_colour = cv2.dilate(coloured, np.ones((5, 5), np.uint8))
    return points[near_colour[points[:, 1], points[:, 0]] == 0].astype(float)


def _refine_disc(outline, centre, radius):
    """Fit a circle to the outline points near the disc ``(centre, radius)``; None if too few."""
    for band, iterations in _BANDS:
        # Outline pixels are the silhouette's outermost pixels: its edge is half a pixel out.
        offsets = np.linalg.norm(outline - centre, axis=1) - (radius - 0.5)
        near = outline[np.abs(offsets) < band]
        if len(near) < 8:
            return None
        centre, fitted = fit_circle(near, start=centre, iterations=iterations)
        radius = fitted + 0.5
    return np.array([centre[0], centre[1], radius])
