"""Template matching: where in an image the orange looks like the sphere, and where like the box.

Both targets are the same orange, so colour alone finds *orange things* and shape must say which
is which. As in the report, that is done by template matching (:func:`cv2.matchTemplate`) against
the two templates of ``templates/`` (:mod:`ivrkit.templates`), here on masks: the image's orange
pixels make a 0/1 mask :math:`M`, and each template's own orange mask :math:`T` slides over it.
The score at each place is the correlation coefficient of the two masks over the window,

.. math::

    r = \\frac{\\sum_W (T - \\bar T)(M - \\bar M)}
             {\\sqrt{\\sum_W (T - \\bar T)^2 \\, \\sum_W (M - \\bar M)^2}}
    \\in [-1, 1],

OpenCV's ``TM_CCOEFF_NORMED``, except that the sums run only over the window's *known* pixels
:math:`W`: orange or background. Where the arm passes in front, the orange may go on behind it,
so those pixels neither count for nor against a template (the sums come from
``TM_CCORR`` correlations and integral images). Masks rather than colours make the scores
independent of the light; each template is tried at two scales (:data:`SCALES`) because the
targets' distance from a camera varies by a third.

**Image size.** The templates were cut from 800 px images. For an image of another size the
stored masks are scaled by its :func:`~ivrkit.vision.colours.image_scale` :math:`s = H/800`
times each of :data:`SCALES` about their centre pixel (:func:`scaled_templates`, computed once
per image height), with ``cv2.warpAffine``'s bilinear interpolation and a threshold at one
half: each new pixel is orange if the stored mask is orange where the pixel's centre falls, to
a fraction of a pixel, which is how a render at that size colours a pixel. The scale is exact
in both directions and only the window is rounded to odd sides (``cv2.resize`` to rounded
sides would stretch a template's aspect by up to a pixel, which at 600 px made the box
template lose to the sphere's on the box). Scaling the one stored template, rather than
rendering one per size, keeps ``templates/`` the single source that the report's method
matches against. The distances in pixels below (:data:`NEARBY`, the
search margin) are scaled by s as well.

The sphere is at the best place where the sphere template beats the box template there and within
:data:`NEARBY` pixels around; the box likewise, away from the sphere.

>>> import numpy as np, cv2
>>> image = np.full((800, 800, 3), 255, np.uint8)    # sizes as at 800 px
>>> _ = cv2.circle(image, (70, 40), 11, (255, 153, 25), -1)          # an orange disc
>>> _ = cv2.rectangle(image, (20, 30), (31, 51), (255, 153, 25), -1)  # an orange box
>>> match = match_templates(image)
>>> match.sphere, match.box
(array([70., 40.]), array([26., 39.]))
"""

import functools
from dataclasses import dataclass

import cv2
import numpy as np

from ivrkit.checks import check_image, check_int
from ivrkit.data import TEMPLATE_MARGIN as MARGIN_PIXELS
from ivrkit.data import load_templates
from ivrkit.vision.colours import _BACKGROUND, _classify, image_scale
from ivrkit.vision.detection import min_pixels

#: A template must score at least this (correlation coefficient, at most 1) to count as found.
MIN_SCORE = 0.3

#: Template scales tried. The sphere is 14.5–20.6 m from a camera and its template was cut at
#: 17.5 m (scales 0.85–1.2); the box is 14–21.7 m away and its template was cut at 16 m
#: (scales 0.74–1.14).
SCALES = {"sphere": (0.85, 1.15), "box": (0.75, 1.0)}

#: A template placement needs this fraction of its window seen (not hidden by another part),
#: and this fraction of its orange found orange (the end effector in front of the target can
#: leave only a ring of it).
MIN_KNOWN = 0.3
MIN_FOUND = 0.2

#: How near (pixels, in an 800 px image; :func:`nearby` in others) the other template's score
#: counts when deciding which template wins.
NEARBY = 6

#: Template centres are tried over the orange's bounding box grown by this many pixels (in an
#: 800 px image; in proportion, but at least one, in others).
_CENTRE_MARGIN = 2


def nearby(scale):
    """:data:`NEARBY` in an image of :func:`~ivrkit.vision.colours.image_scale` ``scale``,
    pixels: scaled, rounded, at least one.

    >>> nearby(1.0), nearby(0.5), nearby(0.25)
    (6, 3, 2)
    """
    return max(int(round(NEARBY * scale)), 1)


@functools.lru_cache(maxsize=1)
def template_masks():
    """The orange masks of the two templates, as float32 0/1 arrays.

    Returns
    -------
    dict of str -> (h, w) float32
        ``"sphere"`` and ``"box"``.

    >>> {name: mask.shape for name, mask in template_masks().items()}
    {'sphere': (29, 29), 'box': (31, 19)}
    """
    masks = {}
    for name, image in load_templates().items():
        mask = np.zeros(image.shape[:2], np.float32)
        points = _classify(np.ascontiguousarray(image)).pixels["orange"]
        mask[points[:, 1], points[:, 0]] = 1.0
        masks[name] = mask
    return masks


def _scaled(mask, factor):
    """A 0/1 mask scaled by ``factor`` about its centre pixel, in an odd-sized window.

    Each new pixel samples the mask (bilinearly) where its centre falls and is orange if that
    is more than one half, as a render at that scale colours a pixel by what lies at its centre.
    The scale is exact in both directions; only the window is rounded (to odd sides, so that its
    centre is a pixel).
    """
    h, w = (max(int(round(n * factor)) // 2 * 2 + 1, 3) for n in mask.shape)
    rows, columns = mask.shape
    warp = np.float32([[factor, 0, (w - 1) / 2 - factor * (columns - 1) / 2],
                       [0, factor, (h - 1) / 2 - factor * (rows - 1) / 2]])
    scaled = cv2.warpAffine(mask, warp, (w, h), flags=cv2.INTER_LINEAR,
                            borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    return (scaled > 0.5).astype(np.float32)


def scaled_templates(height):
    """The template masks as :func:`match_templates` tries them in images ``height`` px high.

    Each stored (800 px) mask is resized by :math:`s \\cdot` each of its :data:`SCALES`, with
    :math:`s = H / 800` (see the module docstring); computed once per height.

    Parameters
    ----------
    height : int, pixels
        The images' height.

    Returns
    -------
    dict of str -> list of (h, w) float32
        ``"sphere"`` and ``"box"``: one 0/1 mask of odd sides per scale of :data:`SCALES`.

    Raises
    ------
    ValueError
        If ``height`` is not a positive integer.

    >>> [mask.shape for mask in scaled_templates(800)["sphere"]]
    [(25, 25), (33, 33)]
    >>> [mask.shape for mask in scaled_templates(400)["sphere"]]
    [(13, 13), (17, 17)]
    """
    return _scaled_templates(check_int("height", height, low=1))


@functools.lru_cache(maxsize=8)
def _scaled_templates(height):
    scale = image_scale((height,))
    return {name: [_scaled(mask, scale * factor) for factor in SCALES[name]]
            for name, mask in template_masks().items()}


@functools.lru_cache(maxsize=8)
def _nearby_kernel(scale):
    reach = nearby(scale)
    return cv2.getStructuringElement(cv2.MORPH_RECT, (2 * reach + 1,) * 2)


def _sphere_radius(scale=1.0):
    """Radius of the template sphere's disc in an image of ``scale``, pixels."""
    return scale * (template_masks()["sphere"].shape[0] / 2 - MARGIN_PIXELS)


@dataclass(frozen=True)
class TemplateMatch:
    """What template matching saw in one image (for pictures, and the detectors' inside).

    Attributes
    ----------
    offset : (int, int)
        ``(u0, v0)``: the image pixel at the top-left of the region the arrays below cover.
    mask : (h, w) bool
        The orange pixels of the region, full resolution.
    sphere_response, box_response : (h, w) float
        Each template's score (best over its :data:`SCALES`, -1 to 1) centred on each pixel.
    sphere, box : (2,) float or None, pixels
        Template peaks: where that template wins over the other and scores best, or None.
    sphere_score, box_score : float
        The scores there (NaN if none).
    sphere_scale, box_scale : float
        The template scale of :data:`SCALES` that scored best there (NaN if none).
    image_scale : float
        The image's :func:`~ivrkit.vision.colours.image_scale`: the templates were resized by
        it times ``sphere_scale`` or ``box_scale``.
    """

    offset: tuple
    mask: np.ndarray
    sphere_response: np.ndarray
    box_response: np.ndarray
    sphere: np.ndarray
    box: np.ndarray
    sphere_score: float
    box_score: float
    sphere_scale: float
    box_scale: float
    image_scale: float = 1.0

    def __repr__(self):
        def where(uv):
            return "None" if uv is None else f"({uv[0]:.0f}, {uv[1]:.0f})"
        return (f"TemplateMatch(sphere={where(self.sphere)} score {self.sphere_score:.2f}, "
                f"box={where(self.box)} score {self.box_score:.2f})")


def match_templates(image):
    """Match both templates against the orange pixels of an image.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB

    Returns
    -------
    TemplateMatch or None
        None if the image has no orange.

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array.

    >>> image = np.full((800, 800, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (70, 40), 11, (255, 153, 25), -1)          # an orange disc
    >>> _ = cv2.rectangle(image, (20, 30), (31, 51), (255, 153, 25), -1)  # an orange box
    >>> match_templates(image)
    TemplateMatch(sphere=(70, 40) score 0.83, box=(26, 39) score 0.74)
    """
    check_image("image", image)
    return _match(_classify(image))


def _match(labelled):
    points = labelled.pixels["orange"]
    if len(points) < min_pixels(labelled.scale):
        return None
    scale = labelled.scale
    height, width = labelled.shape
    templates = _scaled_templates(height)
    half = np.max([t.shape for scaled in templates.values() for t in scaled], axis=0) // 2
    margin = max(int(round(_CENTRE_MARGIN * scale)), 1)
    # Template centres: over the orange's bounding box. Pixels: that, plus half a template.
    u0 = max(points[:, 0].min() - margin, 0)
    v0 = max(points[:, 1].min() - margin, 0)
    u1 = min(points[:, 0].max() + margin + 1, width)
    v1 = min(points[:, 1].max() + margin + 1, height)
    hv, hu = int(half[0]), int(half[1])
    orange = np.zeros((v1 - v0 + 2 * hv, u1 - u0 + 2 * hu), np.float32)
    orange[points[:, 1] - v0 + hv, points[:, 0] - u0 + hu] = 1.0
    # Known pixels: orange or background. Where another part is in front the orange may go on
    # behind it, so those pixels take no part in the score.
    known = labelled.labels_in(u0 - hu, v0 - hv, u1 + hu, v1 + hv) == _BACKGROUND
    known = np.maximum(known.astype(np.float32), orange)
    responses, scales = _responses(orange, known, templates, (hv, hu))
    sphere_map, box_map = responses["sphere"], responses["box"]
    # A template wins at a place if it beats the other template there and anywhere within
    # NEARBY: just off the box's centre the sphere template can beat the box template, but it
    # cannot beat the box template's peak a few pixels away.
    kernel = _nearby_kernel(scale)
    sphere_wins = sphere_map > cv2.dilate(box_map, kernel)
    box_wins = box_map > cv2.dilate(sphere_map, kernel)
    sphere, sphere_score, sphere_scale = _peak(np.where(sphere_wins, sphere_map, -1.0),
                                               scales["sphere"], (u0, v0))
    if sphere is not None:
        # The box cannot sit where the sphere is.
        reach = _sphere_radius(scale) * sphere_scale
        cv2.circle(box_wins.view(np.uint8), (int(sphere[0] - u0), int(sphere[1] - v0)),
                   int(np.ceil(reach)), 0, -1)
    box, box_score, box_scale = _peak(np.where(box_wins, box_map, -1.0), scales["box"], (u0, v0))
    return TemplateMatch(offset=(u0, v0), mask=orange[hv:-hv or None, hu:-hu or None] > 0,
                         sphere_response=sphere_map, box_response=box_map, sphere=sphere, box=box,
                         sphere_score=sphere_score, box_score=box_score,
                         sphere_scale=sphere_scale, box_scale=box_scale, image_scale=scale)


def _responses(orange, known, templates, half):
    """Best score over the scales, and the scale giving it, of each template centred on every
    pixel of the inner region (``half`` = (rows, columns) of margin around it)."""
    # Usually nothing is in front of the orange; then every window is fully known.
    sums = cv2.integral(orange), None if known.all() else cv2.integral(known)
    responses, scales = {}, {}
    for name, scaled in templates.items():
        for scale, template in zip(SCALES[name], scaled):
            score = _masked_correlation(orange, known, sums, template, half)
            if name not in responses:
                responses[name], scales[name] = score, np.full(score.shape, scale)
            else:
                better = score > responses[name]
                responses[name] = np.where(better, score, responses[name])
                scales[name] = np.where(better, scale, scales[name])
    return responses, scales


def _masked_correlation(orange, known, sums, template, half):
    """Correlation coefficient of ``template`` with the 0/1 ``orange`` mask, counting only the
    ``known`` pixels, for the template centred on every pixel of the inner region.

    With :math:`W` the known pixels of a window, :math:`n = \\sum W`, :math:`a = \\sum W T`,
    :math:`b = \\sum W M = \\sum M` and :math:`c = \\sum M T` (all 0/1, so squares are
    themselves):

    .. math:: r = \\frac{n c - a b}{\\sqrt{(n a - a^2)(n b - b^2)}}
    """
    th, tw = template.shape
    dv, du = half[0] - th // 2, half[1] - tw // 2
    rows, columns = slice(dv, orange.shape[0] - dv), slice(du, orange.shape[1] - du)
    c = cv2.matchTemplate(orange[rows, columns], template, cv2.TM_CCORR)
    h, w = c.shape
    b = _window_sums(sums[0], dv, du, th, tw, h, w)
    if sums[1] is None:
        n, a = float(th * tw), float(template.sum())
    else:
        a = cv2.matchTemplate(known[rows, columns], template, cv2.TM_CCORR)
        n = _window_sums(sums[1], dv, du, th, tw, h, w)
    spread = np.maximum(n * a - a * a, 0) * np.maximum(n * b - b * b, 0)
    with np.errstate(invalid="ignore", divide="ignore"):
        score = (n * c - a * b) / np.sqrt(spread)
    # Too little of the window seen, or too little of the template's orange found: no match.
    enough = (n >= MIN_KNOWN * th * tw) & (c >= MIN_FOUND * template.sum()) & (spread > 0)
    return np.where(enough, score, 0.0)


def _window_sums(integral, dv, du, th, tw, h, w):
    """Sums over the ``th`` x ``tw`` windows with top-left corners at (dv.., du..)."""
    return (integral[dv + th:dv + th + h, du + tw:du + tw + w]
            - integral[dv:dv + h, du + tw:du + tw + w]
            - integral[dv + th:dv + th + h, du:du + w]
            + integral[dv:dv + h, du:du + w]).astype(np.float32)


def _peak(response, scales, offset):
    """Best place of a response map as an image pixel, its score and scale."""
    _, score, _, (i, j) = cv2.minMaxLoc(response)
    if score < MIN_SCORE:
        return None, float("nan"), float("nan")
    return np.array([offset[0] + i, offset[1] + j], float), float(score), float(scales[j, i])
