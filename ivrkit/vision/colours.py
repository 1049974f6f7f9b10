"""Pixels to colours: which part of the world each pixel of a camera image shows.

Colour, not brightness, tells the parts apart. The varying light of the assignment sweeps the
ambient coefficient between 0.1 and 0.7, so one sphere's pixels range from nearly black to nearly
white, but their hue stays put. Each pixel is therefore converted to HSV once and classified by
hue, provided it is saturated enough to have one:

.. math::

    \\text{label}(u, v) = \\begin{cases}
        \\text{the band containing } H(u, v) & S(u, v) \\ge S_{\\min},\\ V(u, v) \\ge V_{\\min}\\\\
        \\text{dark (a link)} & S < S_{\\min},\\ V < V_{\\text{dark}}\\\\
        \\text{background} & \\text{otherwise}
    \\end{cases}

with the hue bands of :data:`HUE_BANDS` (OpenCV's hue runs 0–179). The orange target and box sit
between red (0) and yellow (30) at a hue of about 17, in a band of their own, so they are never
taken for either. Thresholds on hue and saturation rather than on RGB are what make this hold
from the darkest to the brightest light.

**Image size.** Every size in pixels in :mod:`ivrkit.vision` is written for the assignment's
800 px cameras (:data:`REFERENCE_SIZE`) and scaled to the image at hand by
:func:`image_scale`, :math:`s = H / 800`: the kit's cameras keep their 80° field of view at
any size, so the focal length :math:`f = (H/2) / \\tan 40°` and every disc a sphere of radius
R at distance D makes, :math:`f R / D` pixels across its radius, grow in proportion to H.
Lengths scale by s, areas by :math:`s^2`; tolerances that stand for the half-pixel steps of
a rasterised edge stay in pixels. The image's size is its ``shape``: nothing else is needed.

Conventions: images are ``(H, W, 3) uint8`` RGB; pixels ``uv`` with u to the right, v down,
pixel centres at integers.

>>> import numpy as np
>>> image = np.full((4, 6, 3), 255, np.uint8)
>>> image[1, 1] = (30, 30, 200)        # a dim blue
>>> image[2, 4] = (255, 153, 25)       # orange
>>> image[3, 0] = (20, 20, 20)         # a near-black link
>>> classify(image).labels_in(0, 0, 6, 4)
array([[0, 0, 0, 0, 0, 0],
       [0, 2, 0, 0, 0, 0],
       [0, 0, 0, 0, 5, 0],
       [6, 0, 0, 0, 0, 0]], dtype=uint8)
"""

from dataclasses import dataclass

import cv2
import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_choice, check_image

#: Hue bands ``(low, high)`` inclusive, OpenCV hue units (degrees / 2, 0–179); red wraps around.
HUE_BANDS = {
    "yellow": ((26, 36),),
    "blue": ((100, 140),),
    "green": ((45, 75),),
    "red": ((0, 6), (170, 179)),
    "orange": ((9, 24),),
}

#: The colours :func:`colour_mask` knows: the four joint spheres, then the target's and box's.
COLOURS = geometry.SPHERE_COLOURS + ("orange",)

#: A pixel needs at least this saturation and value (0–255) to count as coloured.
MIN_SATURATION = 100
MIN_VALUE = 15

#: Unsaturated pixels darker than this (0–255) are the near-black links, not the background.
#: The links are at most 24 bright at the original world's brightest ambient light (0.7); the
#: white base disc is at least 25 at its darkest (0.1). Brighter light raises it
#: (:func:`dark_value`).
DARK_VALUE = 25

#: In a light brighter than the original's, the black arm's lit side passes DARK_VALUE (26 at
#: 0.8, the brightest a student's world sweeps to): :func:`dark_value` then puts the threshold
#: this far above the median value of the arm's pixels, which rises with the light (about
#: 5 + 19 a at ambient a, with the arm's brightest about 6 above it; the base disc is about
#: 250 a, so far above).
DARK_MARGIN = 9

# The unsaturated pixels darker than this give the arm's median value.
_DARK_SAMPLE = 40

#: The image height (pixels) that the vision's pixel sizes are written for: the assignment's.
REFERENCE_SIZE = 800


def dark_value(hsv):
    """Return the value (0–255) below which an unsaturated pixel is the black arm, in this light.

    :data:`DARK_VALUE`, or, where the light is brighter than the original world's,
    :data:`DARK_MARGIN` above the median value of the unsaturated pixels darker than 40 (the
    arm's, which rise with the light).

    Parameters
    ----------
    hsv : (H, W, 3) uint8
        An image in OpenCV's HSV (``cv2.cvtColor(image, cv2.COLOR_RGB2HSV)``), or a part of it
        that holds the arm.

    Returns
    -------
    int

    Raises
    ------
    TypeError, ValueError
        If ``hsv`` is not an ``(H, W, 3) uint8`` array.

    >>> hsv = np.zeros((2, 2, 3), np.uint8)
    >>> hsv[..., 2] = 14                    # the arm at ambient light 0.5
    >>> dark_value(hsv)
    25
    >>> hsv[..., 2] = 20                    # at 0.8, its lit side up to 26
    >>> dark_value(hsv)
    29
    """
    check_image("hsv", hsv)
    value = hsv[..., 2][(hsv[..., 1] < MIN_SATURATION) & (hsv[..., 2] < _DARK_SAMPLE)]
    if value.size == 0:
        return DARK_VALUE
    return max(DARK_VALUE, int(np.median(value)) + DARK_MARGIN)


def image_scale(shape):
    """How many pixels of an image make one pixel of an 800 px image of the same camera.

    .. math:: s = \\frac{H}{800} = \\frac{f_H}{f_{800}}, \\qquad f_H = \\frac{H/2}{\\tan 40°}

    The kit's cameras have the same 80° field of view at every size, so a sphere's disc,
    :math:`f R / D` pixels across its radius, is s times as large as at 800 px.

    Parameters
    ----------
    shape : tuple of int
        An image's ``shape``, ``(H, W)`` or ``(H, W, 3)``.

    Returns
    -------
    float

    >>> image_scale((400, 400, 3)), image_scale((800, 800))
    (0.5, 1.0)
    """
    return shape[0] / REFERENCE_SIZE


# Labels of the classified image: 0 background, 1.. the COLOURS, then dark and unknown hues.
_BACKGROUND = 0
_LABELS = {colour: i + 1 for i, colour in enumerate(COLOURS)}
_DARK = len(COLOURS) + 1
_OTHER_HUE = len(COLOURS) + 2

_HUE_LUT = np.full(256, _OTHER_HUE, np.uint8)
for _colour, _bands in HUE_BANDS.items():
    for _low, _high in _bands:
        _HUE_LUT[_low:_high + 1] = _LABELS[_colour]

@dataclass(frozen=True)
class LabelledImage:
    """One image, labelled once: every pixel's label, and the coloured pixels by colour.

    Build it with :func:`classify`; the detectors take a LabelledImage so that a pipeline
    converts each image to HSV only once, and only around the coloured parts: a
    quarter-resolution pass finds the box that holds every coloured pixel, and only that box
    is converted at full resolution.

    Attributes
    ----------
    shape : (int, int)
        ``(H, W)`` of the image.
    offset : (int, int)
        ``(u0, v0)``, the top-left pixel of the region of interest.
    labels : (h, w) uint8
        Label of each pixel of the region ``[v0:v0 + h, u0:u0 + w]``: 0 background, 1–5 the
        :data:`COLOURS` in order, 6 dark (a link), 7 a hue outside every band.
    pixels : dict of str -> (n, 2) int
        ``uv`` of the pixels of each colour of :data:`COLOURS`.
    """

    shape: tuple
    offset: tuple
    labels: np.ndarray
    pixels: dict

    @property
    def scale(self):
        """The image's :func:`image_scale`: its pixels per pixel of an 800 px image."""
        return image_scale(self.shape)

    def labels_in(self, u0, v0, u1, v1):
        """Labels of the pixels ``[v0:v1, u0:u1]``; outside the region of interest, background."""
        out = np.zeros((v1 - v0, u1 - u0), np.uint8)
        ou, ov = self.offset
        h, w = self.labels.shape
        a0, a1 = max(u0, ou), min(u1, ou + w)
        b0, b1 = max(v0, ov), min(v1, ov + h)
        if a1 > a0 and b1 > b0:
            out[b0 - v0:b1 - v0, a0 - u0:a1 - u0] = self.labels[b0 - ov:b1 - ov, a0 - ou:a1 - ou]
        return out

    def __repr__(self):
        counts = ", ".join(f"{c}={len(p)}" for c, p in self.pixels.items())
        return f"LabelledImage({self.shape[1]}x{self.shape[0]}, {counts})"


def classify(image):
    """Sort the coloured pixels of an RGB image by hue band (one HSV conversion).

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    LabelledImage

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((20, 20, 3), 255, np.uint8)
    >>> image[5:8, 5:9] = (255, 153, 25)                  # orange
    >>> classify(image).pixels["orange"].shape
    (12, 2)
    """
    check_image("image", image)
    return _classify(image)


# The coarse pass samples every _COARSE-th pixel of an 800 px image (every s * _COARSE-th
# of others, so that it always sees the same details of the world, and is never finer than
# every pixel); the margin (full-resolution pixels) around what it finds covers coloured
# slivers that fall between its samples.
_COARSE = 4


def coarse_step(shape):
    """The sampling step of the coarse passes that find where the robot is, pixels.

    Every 4th pixel of an 800 px image, every ``4 s``-th of others (:func:`image_scale`),
    rounded, and every pixel of an image too small to sample more coarsely.

    >>> coarse_step((800, 800, 3)), coarse_step((400, 400, 3)), coarse_step((200, 200, 3))
    (4, 2, 1)
    """
    step = max(int(round(_COARSE * image_scale(shape))), 1)
    return step if min(shape[:2]) >= 8 * step else 1


def _classify(image):
    height, width = image.shape[:2]
    lower, upper = (0, MIN_SATURATION, MIN_VALUE), (180, 255, 255)
    step = coarse_step(image.shape)
    margin = 2 * step
    small = image if step == 1 else cv2.resize(image, (width // step, height // step),
                                               interpolation=cv2.INTER_NEAREST)
    u, v, w, h = cv2.boundingRect(cv2.inRange(cv2.cvtColor(small, cv2.COLOR_RGB2HSV), lower, upper))
    if w == 0:
        u0, v0, u1, v1 = 0, 0, width, height          # nothing found coarsely: look at all
    else:
        u0, v0 = max(step * u - margin, 0), max(step * v - margin, 0)
        u1 = min(step * (u + w) + margin, width)
        v1 = min(step * (v + h) + margin, height)
    labels = _labels(cv2.cvtColor(image[v0:v1, u0:u1], cv2.COLOR_RGB2HSV))
    pixels = {}
    for colour, label in _LABELS.items():
        points = cv2.findNonZero((labels == label).view(np.uint8))
        points = np.zeros((0, 2), np.int32) if points is None else points.reshape(-1, 2)
        pixels[colour] = points + np.array([u0, v0], np.int32)
    return LabelledImage(shape=(height, width), offset=(u0, v0), labels=labels, pixels=pixels)


def _labels(hsv):
    """Label every pixel of an HSV image: background, one of the colours, dark, other hue."""
    coloured = cv2.inRange(hsv, (0, MIN_SATURATION, MIN_VALUE), (180, 255, 255)) > 0
    dark = cv2.inRange(hsv, (0, 0, 0), (180, 255, DARK_VALUE - 1)) > 0
    hue = cv2.LUT(np.ascontiguousarray(hsv[..., 0]), _HUE_LUT)
    return np.where(coloured, hue, np.where(dark, _DARK, _BACKGROUND).astype(np.uint8))


def colour_mask(image, colour):
    """Return which pixels of ``image`` have ``colour``.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB
    colour : {"yellow", "blue", "green", "red", "orange"}

    Returns
    -------
    (H, W) bool

    Raises
    ------
    TypeError, ValueError
        For a bad image or an unknown colour.

    >>> image = np.full((4, 4, 3), 255, np.uint8)
    >>> image[1, 2] = (0, 200, 0)
    >>> np.argwhere(colour_mask(image, "green"))   # rows are (v, u)
    array([[1, 2]])
    """
    check_image("image", image)
    check_choice("colour", colour, COLOURS)
    mask = np.zeros(image.shape[:2], bool)
    points = _classify(image).pixels[colour]
    mask[points[:, 1], points[:, 0]] = True
    return mask
