"""The kit's stand-ins for the students' functions, with the students' signatures.

A later notebook reuses a student's earlier function through
:func:`ivrkit.coursework.student_stage`, and where that function is unfinished the kit's own
implementation of the same stage stands in. The stand-in must take what the student's function
takes and return what it returns; where the kit's public function differs (it returns more, or
takes its arguments differently), the adapter lives here, not in a notebook.

- :func:`fit_signal` — notebook 01's ``fit_signal``: a joint's amplitude and period from its
  recorded angles, by least squares over a search of the period;
- :func:`project_point` — notebook 01's ``project_point``: the pinhole model in the camera's
  frame (the kit's :meth:`ivrkit.Camera.project` is the renderer's matrices instead);
- :func:`closest_point` — notebook 02's ``closest_point``: the midpoint of two rays' closest
  approach, as :func:`ivrkit.vision.intersect_rays` computes it (without the gap);
- :func:`template_response` — notebook 04's ``template_response``: a template's correlation
  coefficient centred on every pixel of a mask, over the known pixels only (the score
  :func:`ivrkit.vision.match_templates` uses inside).

These are the instructors' answers to those exercises (the student kit does not hold this
module): a student's graded function that calls them
earns nothing. The notebooks' tests put them in place of the student's earlier functions, so
that each exercise is judged on its own.

>>> import numpy as np
>>> closest_point([0, 0, 0], [1, 0, 0], [1, -1, 1], [0, 1, 0])
array([1. , 0. , 0.5])
"""

import cv2
import numpy as np

from ivrkit.checks import check_array
from ivrkit.vision import intersect_rays

#: The periods :func:`fit_signal` searches, s (notebook 01 tells the students 5-100 s).
SIGNAL_PERIODS = (5.0, 100.0)


def fit_signal(t, q):
    """A joint's amplitude and period from its angles over time (notebook 01's exercise).

    The model is :math:`q(t) = a \\sin(2\\pi t / T)`. For a period :math:`T` the best
    amplitude is linear least squares, :math:`a = \\frac{s \\cdot q}{s \\cdot s}` with
    :math:`s = \\sin(2\\pi t / T)`; the period is the one whose best fit leaves the smallest
    squared residual, searched on a grid of frequencies over :data:`SIGNAL_PERIODS`, then on
    finer grids around the best.

    Parameters
    ----------
    t : (n,) float, seconds
    q : (n,) float, radians

    Returns
    -------
    amplitude : float, radians
        Signed: negative where the joint starts by turning the negative way.
    period : float, seconds

    Raises
    ------
    ValueError
        If ``t`` and ``q`` are not finite (n,) arrays of the same length, n >= 3.

    >>> t = np.linspace(0, 30, 301)
    >>> amplitude, period = fit_signal(t, -1.2 * np.sin(2 * np.pi * t / 17.0))
    >>> round(amplitude, 6), round(period, 6)
    (-1.2, 17.0)
    """
    t = check_array("t", t, (None,))
    q = check_array("q", q, t.shape)
    if len(t) < 3:
        raise ValueError(f"t must hold at least 3 times, got {len(t)}")
    low, high = 1 / SIGNAL_PERIODS[1], 1 / SIGNAL_PERIODS[0]
    frequencies = np.linspace(low, high, 4000)
    for _ in range(4):
        basis = np.sin(2 * np.pi * frequencies[:, None] * t)           # (m, n)
        amplitudes = basis @ q / np.maximum(np.sum(basis ** 2, axis=1), 1e-300)
        residuals = np.sum((q - amplitudes[:, None] * basis) ** 2, axis=1)
        best = int(np.argmin(residuals))
        frequency, amplitude = frequencies[best], amplitudes[best]
        step = frequencies[1] - frequencies[0]
        frequencies = np.linspace(max(frequency - step, low), min(frequency + step, high), 201)
    return float(amplitude), float(1 / frequency)


def project_point(camera, point):
    """The pixel where a world point lands in a camera's image (notebook 01's exercise).

    The point in the camera's frame, :math:`(x, y, z) = R\\,(P - C)` with :math:`R`'s rows the
    camera's right, down and forward; then similar triangles,
    :math:`(u, v) = (c_u, c_v) + f\\,(x / z,\\ y / z)`.

    Parameters
    ----------
    camera : ivrkit.Camera
    point : (3,) float, metres, world frame

    Returns
    -------
    (2,) float, pixels

    >>> from ivrkit import Camera
    >>> project_point(Camera(), [0, 1, 5.5]).round(2)
    array([425.98, 399.5 ])
    """
    x, y, z = camera.rotation @ (check_array("point", point, (3,)) - np.asarray(camera.position))
    return np.asarray(camera.principal_point) + camera.focal_length * np.array([x / z, y / z])


def closest_point(origin1, direction1, origin2, direction2):
    """The midpoint of the shortest segment between two rays (notebook 02's exercise).

    Parameters
    ----------
    origin1, direction1, origin2, direction2 : (3,) float
        The rays :math:`o_1 + s\\,d_1` and :math:`o_2 + t\\,d_2`; directions need not be unit.

    Returns
    -------
    (3,) float, metres

    Raises
    ------
    ValueError
        If an input is not a finite (3,) vector, or the rays are parallel.

    >>> closest_point([0, 0, 0], [0, 0, 1], [1, 0, 2], [-1, 0, 0])
    array([0., 0., 2.])
    """
    return intersect_rays(origin1, direction1, origin2, direction2)[0]


def template_response(mask, template, known=None):
    """A template's correlation coefficient with a mask, centred on every pixel (notebook 04).

    The score of the template :math:`T` centred on pixel :math:`(u, v)` is the correlation
    coefficient of :math:`T` and the window :math:`M` of the mask under it, over the window's
    known pixels :math:`W` only. For 0/1 masks, with :math:`n = \\sum W`, :math:`a = \\sum W T`,
    :math:`b = \\sum W M` and :math:`c = \\sum W M T`,

    .. math:: R = \\frac{n c - a b}{\\sqrt{(n a - a^2)(n b - b^2)}}

    and 0 where the denominator is 0. Without ``known`` every pixel counts, and this is OpenCV's
    ``TM_CCOEFF_NORMED`` with the template centred on each pixel.

    Parameters
    ----------
    mask : (H, W) bool or 0/1
        Zero outside its edges.
    template : (h, w) bool or 0/1, h and w odd
    known : (H, W) bool or 0/1, optional
        The pixels that count (the mask's are always known); None: all of them.

    Returns
    -------
    (H, W) float, in [-1, 1]

    Raises
    ------
    ValueError
        If the shapes do not fit, or the template's sides are not odd.

    >>> disc = np.zeros((9, 9), np.uint8)
    >>> disc[2:7, 3:6] = 1
    >>> response = template_response(disc, disc[1:8, 2:7])
    >>> np.unravel_index(np.argmax(response), response.shape), float(response.max())
    ((np.int64(4), np.int64(4)), 1.0)
    """
    mask = check_array("mask", mask, (None, None)).astype(np.float32)
    template = check_array("template", template, (None, None)).astype(np.float32)
    h, w = template.shape
    if h % 2 == 0 or w % 2 == 0:
        raise ValueError(f"template must have odd sides, got shape {template.shape}")
    if known is None:
        known = np.ones_like(mask)
    else:
        known = check_array("known", known, mask.shape).astype(np.float32)
        known = np.maximum(known, mask)

    def window_sums(image, kernel):
        padded = cv2.copyMakeBorder(image, h // 2, h // 2, w // 2, w // 2,
                                    cv2.BORDER_CONSTANT, value=0)
        # Sums of 0/1 values are whole: rounding keeps round-off from inventing spread.
        return np.rint(cv2.matchTemplate(padded, kernel, cv2.TM_CCORR)).astype(np.float64)

    ones = np.ones_like(template)
    n, a = window_sums(known, ones), window_sums(known, template)
    b, c = window_sums(mask, ones), window_sums(mask, template)
    spread = (n * a - a * a) * (n * b - b * b)
    with np.errstate(invalid="ignore", divide="ignore"):
        score = (n * c - a * b) / np.sqrt(spread)
    return np.where(spread > 0, score, 0.0)
