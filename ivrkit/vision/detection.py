"""Pixels to 2-D: find the coloured spheres in one camera image.

The pixels of each colour come from :mod:`ivrkit.vision.colours` (HSV hue bands, robust to the
varying light).

A sphere's centre is where its disc's centre is. When nothing covers the sphere, the disc is
whole and the centroid of its pixels (their mean ``uv``) is the best estimate. When another
sphere, a link or the target covers part of it, that centroid slides away from the covered side,
so instead a circle is fitted to the disc's *silhouette*: the boundary edges where the sphere
meets the background, plus those edges against another part that lie on the circle (the sphere
is in front there). Edges that cut into the disc are where something in front hides it and are
left out. With an expected radius (from the 3-D estimate, see
:func:`ivrkit.vision.reconstruction.locate_spheres`) only the centre is fitted, which stays accurate
even when little of the silhouette is left.

Conventions: images are ``(H, W, 3) uint8`` RGB; pixels ``uv`` with u to the right, v down,
pixel centres at integers.

>>> import numpy as np, cv2
>>> image = np.full((100, 100, 3), 255, np.uint8)
>>> _ = cv2.circle(image, (30, 40), 10, (0, 0, 255), -1)   # a blue disc centred at u=30, v=40
>>> find_spheres(image)["blue"]
array([30., 40.])
>>> find_spheres(image)["red"] is None
True
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_array, check_choice, check_image, check_number
from ivrkit.vision.colours import _BACKGROUND, COLOURS, _classify

#: Fewer pixels than this of one colour count as not seen, in an 800 px image; in others in
#: proportion to the area (:func:`min_pixels`).
MIN_PIXELS = 4

#: A circle is fitted to a disc's silhouette without a known radius only if at least this
#: many of its edges are free, in an 800 px image; in others in proportion to the outline's
#: length (:func:`min_silhouette`).
MIN_SILHOUETTE = 8

#: Points whose mean squared distance from their best straight line is below this (pixels²) lie
#: along a line: no circle is fitted to them (:func:`is_straight`). Rasterised edges of a
#: curved outline stray from any line by half a pixel and more; those of a straight cut (the
#: image border, the box's side) by nothing.
STRAIGHT = 0.01


def min_pixels(scale):
    """The fewest pixels of a colour that count as seen in an image of :func:`image_scale`
    ``scale``: :data:`MIN_PIXELS` times the area's scale :math:`s^2`, and never fewer than 3
    (a circle needs three points).

    >>> min_pixels(1.0), min_pixels(0.5), min_pixels(2.0)
    (4, 3, 16)
    """
    return max(int(round(MIN_PIXELS * scale ** 2)), 3)


def min_silhouette(scale):
    """The fewest free edges a circle is fitted to without a known radius, in an image of
    :func:`image_scale` ``scale``: :data:`MIN_SILHOUETTE` times s (an outline's length grows
    as the disc's radius), and never fewer than 5.

    >>> min_silhouette(1.0), min_silhouette(0.5), min_silhouette(0.25)
    (8, 5, 5)
    """
    return max(int(round(MIN_SILHOUETTE * scale)), 5)


def is_straight(points):
    """Whether 2-D points are too few (under three) or lie too nearly on one line for a circle
    fit: their mean squared distance from their best line, the smaller eigenvalue of their
    covariance, is under :data:`STRAIGHT`.

    >>> is_straight([[0, 0], [1, 1], [2, 2], [3, 3]]), is_straight([[0, 0], [1, 1], [2, 0]])
    (True, False)
    """
    points = np.asarray(points, float)
    if len(points) < 3:
        return True
    offsets = points - points.mean(axis=0)
    a, c = (offsets ** 2).mean(axis=0)
    b = (offsets[:, 0] * offsets[:, 1]).mean()
    return bool((a + c) / 2 - np.hypot((a - c) / 2, b) < STRAIGHT)


# The four neighbours of a pixel as (du, dv).
_NEIGHBOURS = ((1, 0), (-1, 0), (0, 1), (0, -1))


@dataclass(frozen=True)
class Blob:
    """The pixels of one colour in one image, and the edges around them.

    Attributes
    ----------
    colour : str
    pixels : (n, 2) float, pixels
        ``uv`` of every pixel of the colour.
    edges : (m, 2) float, pixels
        Midpoints of the pixel edges between the blob and the rest of the image.
    free : (m,) bool
        True where the pixel beyond the edge is background: there the edge is the sphere's
        silhouette for certain. False where it is another part (which may be in front).
    scale : float
        The image's :func:`ivrkit.vision.colours.image_scale` (its height / 800).
    """

    colour: str
    pixels: np.ndarray
    edges: np.ndarray
    free: np.ndarray
    scale: float = 1.0

    @property
    def centroid(self):
        """``(2,)`` mean ``uv`` of the blob's pixels."""
        return self.pixels.mean(axis=0)

    def __repr__(self):
        return (f"Blob({self.colour!r}, {len(self.pixels)} pixels, "
                f"{int(self.free.sum())}/{len(self.edges)} free edges)")


def blob(labelled, colour, points=None):
    """Collect one colour's pixels of a :class:`LabelledImage` and the edges around them.

    Parameters
    ----------
    labelled : LabelledImage
    colour : str
        One of :data:`COLOURS`.
    points : (n, 2) int, optional
        A subset of the colour's pixels (for example one connected component); all of them by
        default.

    Returns
    -------
    Blob or None
        None if fewer than :func:`min_pixels` pixels have the colour (:data:`MIN_PIXELS` in an
        800 px image).

    >>> image = np.full((20, 20, 3), 255, np.uint8)
    >>> image[5:8, 5:9] = (0, 0, 255)
    >>> from ivrkit.vision.colours import classify
    >>> blob(classify(image), "blue")
    Blob('blue', 12 pixels, 14/14 free edges)
    """
    check_choice("colour", colour, COLOURS)
    points = labelled.pixels[colour] if points is None else np.asarray(points)
    if len(points) < min_pixels(labelled.scale):
        return None
    height, width = labelled.shape
    u0, v0 = max(points[:, 0].min() - 1, 0), max(points[:, 1].min() - 1, 0)
    u1, v1 = min(points[:, 0].max() + 2, width), min(points[:, 1].max() + 2, height)
    # Pad by one pixel of background so that edges at the image border count as free.
    labels = np.zeros((v1 - v0 + 2, u1 - u0 + 2), np.uint8)
    labels[1:-1, 1:-1] = labelled.labels_in(u0, v0, u1, v1)
    own = np.zeros(labels.shape, bool)
    own[points[:, 1] - v0 + 1, points[:, 0] - u0 + 1] = True
    h, w = labels.shape[0] - 2, labels.shape[1] - 2
    beyond = [(slice(1 + dv, h + 1 + dv), slice(1 + du, w + 1 + du)) for du, dv in _NEIGHBOURS]
    beyond_own = np.stack([own[b] for b in beyond])
    beyond_label = np.stack([labels[b] for b in beyond])
    direction, vv, uu = np.nonzero(own[1:-1, 1:-1] & ~beyond_own)
    half_steps = np.asarray(_NEIGHBOURS, float)[direction] / 2
    edges = np.column_stack([uu + u0, vv + v0]) + half_steps
    return Blob(colour=colour, pixels=points.astype(float), edges=edges,
                free=beyond_label[direction, vv, uu] == _BACKGROUND, scale=labelled.scale)


def fit_circle(points, *, radius=None, start=None, iterations=5):
    """Least-squares circle through 2-D points (the geometric fit).

    Minimises the distances of the points to the circle,

    .. math:: \\min_{c,\\,\\rho} \\sum_i \\left(\\lVert p_i - c \\rVert - \\rho\\right)^2,

    starting from the algebraic (Kåsa) fit and refining with Gauss–Newton. With ``radius`` given
    only the centre :math:`c` is fitted and :math:`\\rho` is held at it.

    Parameters
    ----------
    points : (n, 2) float, pixels
        At least three points not all on one line (:func:`is_straight`), unless ``start`` is
        given (then at least one).
    radius : float, optional, pixels
        Known radius.
    start : (2,) float, optional
        Initial centre; the algebraic fit's by default.
    iterations : int
        Gauss–Newton steps.

    Returns
    -------
    centre : (2,) float
    radius : float

    Raises
    ------
    ValueError
        If ``points`` is not ``(n, 2)`` and finite, or, without ``start``, lies along a line
        (no circle fits it).

    >>> angles = np.linspace(0, np.pi / 2, 20)     # a quarter circle
    >>> points = np.column_stack([5 + 3 * np.cos(angles), 7 + 3 * np.sin(angles)])
    >>> centre, rho = fit_circle(points)
    >>> centre.round(6), round(rho, 6)
    (array([5., 7.]), 3.0)
    >>> fit_circle([[0, 0], [1, 0], [2, 0]])
    Traceback (most recent call last):
    ...
    ValueError: points must not lie along one line (no circle fits them), got 3 points
    """
    points = check_array("points", points, (None, 2))
    if len(points) == 0:
        raise ValueError("points must hold at least one point, got none")
    if start is None:
        if is_straight(points):
            raise ValueError(f"points must not lie along one line (no circle fits them), got "
                             f"{len(points)} point{'s' * (len(points) != 1)}")
        # Kåsa: x^2 + y^2 + D x + E y + F = 0 is linear in D, E, F.
        design = np.column_stack([points, np.ones(len(points))])
        rhs = -(points ** 2).sum(axis=1)
        d, e, _ = np.linalg.solve(design.T @ design, design.T @ rhs)
        centre = np.array([-d / 2, -e / 2])
    else:
        centre = np.asarray(start, float).copy()
    for _ in range(iterations):
        offsets = points - centre
        distances = np.maximum(np.sqrt((offsets ** 2).sum(axis=1)), 1e-9)
        normals = offsets / distances[:, None]
        if radius is None:
            # With rho at its optimum (the mean distance) the residuals' gradient in the centre
            # is minus the normals' deviation from their mean.
            jac = normals.mean(axis=0) - normals
            residual = distances - distances.mean()
        else:
            jac = -normals
            residual = distances - radius
        normal_matrix = jac.T @ jac
        if abs(np.linalg.det(normal_matrix)) < 1e-12:
            break
        step = np.linalg.solve(normal_matrix, -jac.T @ residual)
        centre = centre + step
        if step @ step < 1e-8:
            break
    rho = np.sqrt(((points - centre) ** 2).sum(axis=1)).mean() if radius is None else radius
    return centre, float(rho)


def sphere_centre(blob, *, radius=None, tolerance=0.75):
    """Estimate the centre of a sphere's disc from its (possibly partly hidden) blob.

    1. If no edge of the blob touches another part, the disc is whole: return its centroid.
    2. Otherwise fit a circle (:func:`fit_circle`) to the free edges (against the background),
       then repeatedly add the edges against other parts that lie on that circle, within
       ``tolerance`` pixels or outside it (there the sphere is in front), and refit.
    3. If every edge ended up on the circle, nothing hides the sphere after all: return the
       centroid. Otherwise return the circle's centre.

    Free edges that lie along one line (:func:`is_straight`: the disc's only outline against
    the background is a straight cut, the image border or the box's side) fit no circle: the
    sphere counts as not found in this image.

    With ``radius`` the circle's radius is held at it; without, a fit that is unreliable (fewer
    silhouette edges than :func:`min_silhouette`, eight in an 800 px image, or a radius beyond
    twice the blob's enclosing circle) falls back to the centroid.

    Parameters
    ----------
    blob : Blob
    radius : float, optional, pixels
        Expected radius of the disc, for example from the sphere's estimated depth.
    tolerance : float, pixels
        How far inside the circle an edge may lie and still count as silhouette. It stands for
        the half-pixel steps of a rasterised outline, which are the same at every image size,
        so it is not scaled with the image.

    Returns
    -------
    centre : (2,) float or None, pixels
        None where the free edges lie along one line (not found).
    occluded : bool
        Whether part of the disc was judged hidden (the centre then comes from the circle fit).

    Raises
    ------
    ValueError
        If ``radius`` or ``tolerance`` is not a positive number.

    >>> import cv2
    >>> from ivrkit.vision.colours import classify
    >>> image = np.full((60, 60, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (30, 30), 12, (255, 0, 0), -1)    # red disc at (30, 30)
    >>> image[:, 33:] = 20                                       # a dark link hides its right part
    >>> b = blob(classify(image), "red")
    >>> b.centroid.round(1)                                      # pulled to the left
    array([26.3, 30. ])
    >>> centre, occluded = sphere_centre(b)
    >>> occluded, bool(np.allclose(centre, [30, 30], atol=0.5))
    (True, True)
    """
    if radius is not None:
        radius = check_number("radius", radius, low=0, low_open=True)
    tolerance = check_number("tolerance", tolerance, low=0, low_open=True)
    return _sphere_centre(blob, radius, tolerance)


def _sphere_centre(blob, radius, tolerance=0.75):
    centre, _, occluded = _sphere_circle(blob, radius, tolerance)
    return centre, occluded


def _sphere_circle(blob, radius, tolerance=0.75):
    """:func:`sphere_centre`, also returning the disc's radius (fitted, or from the area);
    ``(None, nan, True)`` where the free edges fit no circle."""
    whole = blob.centroid, float(np.sqrt(len(blob.pixels) / np.pi)), False
    edges, free = blob.edges, blob.free
    if free.all():
        return whole
    if radius is None and free.sum() < min_silhouette(blob.scale):
        # Too little silhouette to fit: the centroid, flagged as possibly hidden.
        return blob.centroid, whole[1], True
    if radius is None:
        if is_straight(edges[free]):
            return None, float("nan"), True
        fit = _KasaFit(edges)
        centre, rho = fit(free)
    else:
        centre, rho = fit_circle(edges[free] if free.any() else edges, radius=radius,
                                 start=blob.centroid)
    inliers = free
    for i in range(4):
        residual = np.sqrt(((edges - centre) ** 2).sum(axis=1)) - rho
        new = free | (residual > -tolerance)
        if i > 0 and np.array_equal(new, inliers):
            break
        inliers = new  # a superset of the free edges: never straighter than they are
        if radius is None:
            centre, rho = fit(inliers)
        elif inliers.any():  # else no edge is on the circle: the centre stays where it is
            centre, rho = fit_circle(edges[inliers], radius=radius, start=centre)
    if inliers.all():
        return whole
    if radius is None and not rho < np.ptp(blob.pixels, axis=0).max() + 1:
        return whole
    return centre, rho, True


class _KasaFit:
    """Algebraic circle fits to subsets of one point set, sharing the set-up.

    :math:`x^2 + y^2 + D x + E y + F = 0` is linear in D, E, F; the points are centred on their
    mean first, which keeps the 3x3 normal equations well conditioned. A subset must not be
    straight (:func:`is_straight`): its normal equations are singular.
    """

    def __init__(self, points):
        self.mean = points.mean(axis=0)
        centred = points - self.mean
        self.design = np.column_stack([centred, np.ones(len(points))])
        self.rhs = -(centred ** 2).sum(axis=1)

    def __call__(self, subset):
        design, rhs = self.design[subset], self.rhs[subset]
        d, e, f = np.linalg.solve(design.T @ design, design.T @ rhs)
        centre = np.array([-d / 2, -e / 2])
        return centre + self.mean, float(np.sqrt(max(centre @ centre - f, 0.0)))


def find_spheres(image, *, radii=None):
    """Find the four joint spheres in one camera image.

    Parameters
    ----------
    image : (H, W, 3) uint8, RGB
    radii : dict of str -> float, optional, pixels
        Expected disc radius per colour (from a 3-D estimate); colours left out are fitted
        without one. See :func:`sphere_centre` for how partly hidden spheres are handled.

    Returns
    -------
    dict of str -> (2,) float or None
        ``uv`` of each sphere's centre, or None where the sphere is not seen (fewer than
        :data:`MIN_PIXELS` of its pixels are visible).

    Raises
    ------
    TypeError, ValueError
        If ``image`` is not an ``(H, W, 3) uint8`` array or ``radii`` names an unknown colour.

    >>> import cv2
    >>> image = np.full((80, 80, 3), 255, np.uint8)
    >>> _ = cv2.circle(image, (20, 50), 8, (255, 255, 0), -1)
    >>> {c: None if uv is None else uv.tolist() for c, uv in find_spheres(image).items()}
    {'yellow': [20.0, 50.0], 'blue': None, 'green': None, 'red': None}
    """
    check_image("image", image)
    radii = _check_radii(radii)
    return _find_spheres(_classify(image), radii)[0]


def _check_radii(radii):
    radii = {} if radii is None else dict(radii)
    for colour, radius in radii.items():
        check_choice("radii key", colour, geometry.SPHERE_COLOURS)
        if radius is not None:
            radii[colour] = check_number(f"radii[{colour!r}]", radius, low=0, low_open=True)
    return radii


def _find_spheres(labelled, radii):
    """Centres and occlusion flags of the spheres in a labelled image."""
    centres, occluded = {}, {}
    for colour in geometry.SPHERE_COLOURS:
        found = blob(labelled, colour)
        if found is None:
            centres[colour], occluded[colour] = None, False
            continue
        centres[colour], occluded[colour] = _sphere_centre(found, radii.get(colour))
    return centres, occluded
