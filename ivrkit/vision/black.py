"""Black joints (option 4.3): the joint spheres located and named without colour, by the chain.

The discs that :func:`ivrkit.vision.silhouette.find_black_spheres` finds in each image are
unnamed. Paired across the two cameras where their rays meet (within :data:`MAX_GAP`), they give
3-D points, each with a radius in metres (a disc of r pixels at distance D from the camera is a
sphere of radius :math:`D\\,r/\\sqrt{f^2 + r^2}`). The chain's geometry names them:

- yellow is at the origin and blue 2.5 m above it (:data:`FIXED`: joint 1 turns about the line
  through both);
- green is 3.5 m from blue;
- red is 3 m from green, and never nearer than 4.6 m to blue (:data:`RED_FROM_BLUE`,
  |q4| <= π/2), so it is never taken for green;
- with joint 1's angle known (option 4.3 keeps it at 0), link 3 also lies in the plane joint 4
  turns it in (see :func:`locate_black_spheres`);
- the radii, 0.7, 0.6, 0.4 and 0.3 m, back this up.

Each misfit counts in a score (:data:`LENGTH_SCALE`, :data:`RADIUS_SCALE`) and refuses a
candidate past its tolerance (:data:`LENGTH_TOLERANCE`, :data:`RADIUS_TOLERANCE`). A sphere that
one camera cannot single out (it lies inside a larger part of the silhouette there: green in
front of blue, red behind green) is searched for along the other camera's ray, one link length
from its parent, where the first camera would see it inside the silhouette (or behind the
orange target), by the same score.

q2, q3, q4 then come from :func:`ivrkit.vision.joint_angles`, as for the coloured robot.

Conventions: world frame = robot base frame, metres; pixels ``uv`` with v down.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=800, robot="black") as sim:
...     sim.set_joints([0.0, 0.5, -0.4, 0.9])
...     spheres = locate_black_spheres(sim.render(), sim.cameras)
...     truth = sim.truth()
>>> max(float(np.linalg.norm(spheres[c] - truth.spheres[c])) for c in spheres) < 0.03
True
>>> ivrkit.vision.joint_angles(spheres).round(2)
array([ 0.5, -0.4,  0.9])
"""

import cv2
import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_array, check_number
from ivrkit.vision.colours import MIN_SATURATION, dark_value, image_scale
from ivrkit.vision.reconstruction import _check_cameras, _check_images, _intersect_rays
from ivrkit.vision.silhouette import _find

#: Two discs whose rays pass further apart than this (m, in an 800 px image; divided by the
#: image's :func:`~ivrkit.vision.colours.image_scale` below 800 px, where a pixel is wider)
#: are not the same sphere.
MAX_GAP = 0.06

#: How far a sphere's place in the chain (m) and its radius (m) may stray from the chain's
#: before a candidate is refused.
LENGTH_TOLERANCE = 0.12
RADIUS_TOLERANCE = 0.12

#: The scales of those misfits in a candidate's score (m).
LENGTH_SCALE = 0.03
RADIUS_SCALE = 0.05

#: The spheres' known places in the world: joint 1 turns about the line through both.
FIXED = {"yellow": np.zeros(3), "blue": np.array([0.0, 0.0, geometry.LINK_LENGTHS[0]])}

#: Red is at least this far from blue, m: :math:`\\sqrt{3.5^2 + 3^2}` with |q4| <= π/2.
RED_FROM_BLUE = float(np.hypot(geometry.LINK_LENGTHS[1], geometry.LINK_LENGTHS[2]))

# How far a sphere is expected to have moved since the last tick, m (it only breaks ties).
_PREVIOUS_SCALE = 0.5

# A sphere searched for along one camera's ray must be at least this much inside the other
# camera's silhouette there (0-1), else that camera would have seen it; what it lacks of being
# wholly inside counts in its score at this scale.
_HIDDEN = 0.5
_HIDDEN_SCALE = 0.2

# The step along a ray, m, and the samples of a disc's rim and half-rim.
_RAY_STEP = 0.01
_RIM = np.column_stack([np.cos(np.linspace(0, 2 * np.pi, 48, endpoint=False)),
                        np.sin(np.linspace(0, 2 * np.pi, 48, endpoint=False))])


def locate_black_spheres(images, cameras, *, previous=None, joint1=0.0):
    """Locate and name the black robot's four joint spheres from the two camera images.

    The discs of :func:`ivrkit.vision.silhouette.find_black_spheres` in both images are paired
    into 3-D points where their rays meet, and named by the chain's geometry (see the module
    docstring); a sphere that only one camera singles out is searched for along that camera's
    ray.

    Parameters
    ----------
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)
        The cameras that took them, e.g. ``sim.cameras``.
    previous : dict of str -> (3,) float or None, optional
        The last tick's result; where two placements fit the chain equally well, the one
        nearer the sphere's previous position is taken.
    joint1 : float or None, radians
        Joint 1's angle where it is known (option 4.3's motion keeps it at 0, the default).
        Link 3 then turns in a known plane: joint 4's axis
        :math:`a = R_z(q_1)R_x(q_2)R_y(q_3)\\,\\hat x` is :math:`x_1 = R_z(q_1)\\,\\hat x`
        made perpendicular to link 2's direction d, so

        .. math:: (x_1 - (x_1 \\cdot d)\\, d) \\cdot (r - g) = 0 ,

        which places a sphere that one camera cannot single out even where that camera's ray
        grazes the sphere of places one link length from its parent. (The left side is scaled
        by :math:`\\lVert x_1 \\times d \\rVert`, which fades the condition out where link 2
        points along :math:`x_1`, q3 = ±π/2, and the plane is unknown.) None assumes nothing
        about joint 1.

    Returns
    -------
    dict of str -> (3,) float or None, metres
        Keys ``"yellow"``, ``"blue"``, ``"green"``, ``"red"``, as
        :func:`ivrkit.vision.locate_spheres` returns them; None where a sphere was not found.

    Raises
    ------
    TypeError, ValueError
        If ``images`` or ``cameras`` is not a pair of valid images and cameras,
        ``previous`` is not a dict of sphere colours to ``(3,)`` arrays or None, or
        ``joint1`` is not a number within joint 1's limits.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800, robot="black", lighting="varying") as sim:
    ...     sim.set_joints([0.0, -0.3, 0.7, -1.2])
    ...     sim.step(2.5)                                       # the brightest light
    ...     spheres = locate_black_spheres(sim.render(), sim.cameras)
    ...     truth = sim.truth()
    >>> max(float(np.linalg.norm(spheres[c] - truth.spheres[c])) for c in spheres) < 0.05
    True
    """
    images = _check_images(images)
    cameras = _check_cameras(cameras)
    previous = _check_previous(previous)
    if joint1 is not None:
        joint1 = check_number("joint1", joint1, low=-np.pi, high=np.pi)
    return _locate([(_find(image), image) for image in images], cameras, previous, joint1)


def _check_previous(previous):
    if previous is None:
        return dict.fromkeys(geometry.SPHERE_COLOURS)
    if not isinstance(previous, dict):
        raise TypeError(f"previous must be a dict colour -> (3,) position or None, "
                        f"got {type(previous).__name__}")
    checked = dict.fromkeys(geometry.SPHERE_COLOURS)
    for colour, position in previous.items():
        if colour not in geometry.SPHERE_COLOURS:
            raise ValueError(f"previous key must be one of {geometry.SPHERE_COLOURS!r}, "
                             f"got {colour!r}")
        checked[colour] = None if position is None else check_array(
            f"previous[{colour!r}]", position, (3,))
    return checked


class _Candidates:
    """The discs of both cameras as rays and metres: what naming the spheres works with."""

    def __init__(self, found, cameras):
        self.cameras = cameras
        self.discs = [discs for discs, _ in found]
        self.images = [image for _, image in found]
        self.rays = [camera.ray(discs[:, :2]) if len(discs) else (np.zeros((0, 3)),) * 2
                     for camera, discs in zip(cameras, self.discs)]
        self.used = [set(), set()]
        self._dark_values = [None, None]
        n1, n2 = len(self.discs[0]), len(self.discs[1])
        max_gap = MAX_GAP / min(image_scale(self.images[0].shape), 1.0)
        self.pairs = []
        if n1 and n2:
            (o1, d1), (o2, d2) = self.rays
            i, j = np.meshgrid(np.arange(n1), np.arange(n2), indexing="ij")
            i, j = i.ravel(), j.ravel()
            points, gaps = _intersect_rays(o1[i], d1[i], o2[j], d2[j])
            for a, b, point, gap in zip(i, j, points, gaps):
                if gap < max_gap:
                    radius = (self.radius(0, a, point) + self.radius(1, b, point)) / 2
                    self.pairs.append((int(a), int(b), point, radius))

    def radius(self, k, index, points):
        """The sphere radius (m) that camera k's disc ``index`` would have at ``points``."""
        r = self.discs[k][index, 2]
        distance = np.linalg.norm(points - np.asarray(self.cameras[k].position), axis=-1)
        return distance * r / np.hypot(self.cameras[k].focal_length, r)

    def free_pairs(self):
        return [p for p in self.pairs if p[0] not in self.used[0] and p[1] not in self.used[1]]

    def take(self, pair):
        self.used[0].add(pair[0])
        self.used[1].add(pair[1])
        return pair[2]

    def hidden(self, k, point, colour):
        """Fraction of the disc where camera k would see ``colour``'s sphere at ``point`` that
        shows the dark arm or the orange target or box (which may be in front of it)."""
        camera, image = self.cameras[k], self.images[k]
        uv = camera.project(point)
        depth = camera.to_camera(point)[2]
        radius = geometry.SPHERE_RADII[colour]
        if not np.all(np.isfinite(uv)) or depth <= radius:
            return 0.0
        rho = max(camera.focal_length * radius / depth - 1.0, 1.0)
        samples = np.vstack([uv, uv + rho * _RIM, uv + rho / 2 * _RIM])
        uu, vv = np.rint(samples).astype(int).T
        if uu.min() < 0 or vv.min() < 0 or uu.max() >= image.shape[1] or vv.max() >= image.shape[0]:
            return 0.0
        hsv = cv2.cvtColor(image[vv, uu][None], cv2.COLOR_RGB2HSV)[0]
        if self._dark_values[k] is None:     # the arm's threshold in this image's light
            self._dark_values[k] = dark_value(cv2.cvtColor(image, cv2.COLOR_RGB2HSV))
        covered = (hsv[:, 2] < self._dark_values[k]) | (hsv[:, 1] >= MIN_SATURATION)
        return float(covered.mean())


def _locate(found, cameras, previous, joint1):
    candidates = _Candidates(found, cameras)
    located = {}
    for colour in ("yellow", "blue"):
        located[colour] = _best_pair(candidates, colour, lambda p, c=colour: np.linalg.norm(
            p - FIXED[c], axis=-1), previous[colour])
    blue = FIXED["blue"] if located["blue"] is None else located["blue"]
    length2, length3 = geometry.LINK_LENGTHS[1:]
    located["green"] = _best_pair(candidates, "green", lambda p: np.linalg.norm(
        p - blue, axis=-1) - length2, previous["green"])
    green = located["green"]
    if green is not None:
        def red_misfit(points):
            misfit = [np.linalg.norm(points - green, axis=-1) - length3]
            if joint1 is not None:
                misfit.append(_off_plane(green - blue, points - green, joint1))
            return misfit
    else:
        def red_misfit(points):
            return np.maximum(RED_FROM_BLUE - np.linalg.norm(points - blue, axis=-1), 0.0)
    located["red"] = _best_pair(candidates, "red", red_misfit, previous["red"])
    red = located["red"]
    if green is None:
        def green_misfit(points):
            misfit = [np.linalg.norm(points - blue, axis=-1) - length2]
            if red is not None:
                misfit.append(np.linalg.norm(red - points, axis=-1) - length3)
                if joint1 is not None:
                    misfit.append(_off_plane(points - blue, red - points, joint1))
            return misfit
        located["green"] = _on_one_ray(candidates, "green", blue, length2, green_misfit,
                                       previous["green"])
    if red is None and located["green"] is not None:
        located["red"] = _on_one_ray(candidates, "red", located["green"], length3, red_misfit,
                                     previous["red"])
    return {colour: located[colour] for colour in geometry.SPHERE_COLOURS}


def _off_plane(link2, link3, joint1):
    """How far link 3 leaves the plane joint 4 turns it in, scaled by how well that plane is
    known (see :func:`locate_black_spheres`); ``(n,)`` metres for ``(n, 3)`` links."""
    d = link2 / np.linalg.norm(link2, axis=-1, keepdims=True)
    x = np.array([np.cos(joint1), np.sin(joint1), 0.0])
    return link3 @ x - (d @ x) * np.einsum("...i,...i->...", d, link3)


def _score(misfits, radii, colour, points, previous):
    """Scores of candidate places: the chain's misfits, the radius, the distance moved."""
    score = sum((np.asarray(m) / LENGTH_SCALE) ** 2 for m in misfits)
    score = score + ((radii - geometry.SPHERE_RADII[colour]) / RADIUS_SCALE) ** 2
    if previous is not None:
        score = score + (np.linalg.norm(points - previous, axis=-1) / _PREVIOUS_SCALE) ** 2
    return score


def _acceptable(misfits, radii, colour):
    ok = np.abs(radii - geometry.SPHERE_RADII[colour]) <= RADIUS_TOLERANCE
    for misfit in misfits:
        ok &= np.abs(misfit) <= LENGTH_TOLERANCE
    return ok


def _as_list(misfit):
    return list(misfit) if isinstance(misfit, list) else [misfit]


def _best_pair(candidates, colour, misfit, previous):
    """The free pair that best fits ``colour``'s place in the chain and its radius, or None."""
    pairs = candidates.free_pairs()
    if not pairs:
        return None
    points = np.array([pair[2] for pair in pairs])
    radii = np.array([pair[3] for pair in pairs])
    misfits = _as_list(misfit(points))
    score = np.where(_acceptable(misfits, radii, colour),
                     _score(misfits, radii, colour, points, previous), np.inf)
    best = int(np.argmin(score))
    return None if not np.isfinite(score[best]) else candidates.take(pairs[best]).copy()


def _on_one_ray(candidates, colour, parent, length, misfit, previous):
    """Place ``colour``'s sphere on the ray of a disc only one camera singles out.

    The ray is sampled every :data:`_RAY_STEP` where it passes within
    :data:`LENGTH_TOLERANCE` of ``length`` from ``parent``. The other camera must see the
    place mostly covered there (:data:`_HIDDEN`: the sphere merged with the arm, or behind the
    target); of those places the one that best fits the chain (``misfit``: the link lengths,
    and joint 4's plane), the disc's radius, the other camera's silhouette and the previous
    position wins.
    """
    best, best_score = None, np.inf
    for k in (0, 1):
        origins, directions = candidates.rays[k]
        for index in range(len(candidates.discs[k])):
            if index in candidates.used[k]:
                continue
            origin, direction = origins[index], directions[index]
            offset = origin - parent
            half_b = direction @ offset
            reach = half_b ** 2 - (offset @ offset - (length + LENGTH_TOLERANCE) ** 2)
            if reach <= 0:
                continue
            s = np.arange(-half_b - np.sqrt(reach), -half_b + np.sqrt(reach), _RAY_STEP)
            points = origin + s[s > 0, None] * direction
            radii = candidates.radius(k, index, points)
            misfits = _as_list(misfit(points))
            score = np.where(_acceptable(misfits, radii, colour),
                             _score(misfits, radii, colour, points, previous), np.inf)
            # What the other camera shows only adds to a score: look, best first, while a
            # place can still win.
            for j in np.argsort(score):
                if score[j] >= best_score:
                    break
                hidden = candidates.hidden(1 - k, points[j], colour)
                if hidden < _HIDDEN:
                    continue
                total = score[j] + ((1 - hidden) / _HIDDEN_SCALE) ** 2
                if total < best_score:
                    best, best_score = (k, index, points[j]), total
    if best is None:
        return None
    k, index, point = best
    candidates.used[k].add(index)
    return point.copy()
