"""Hard scenes for the target notebook: the arm in front of the sphere, the box beside it.

Notebook 04's tests judge a student's target detector on fresh renders, and the renders that
matter are the hard ones: a link or a joint sphere passing in front of the orange sphere in one
camera, the orange box touching it in the other, and the light anywhere in its sweep. Random
joint angles rarely give those, so this module finds them from the geometry (the arm's
link states in the simulator, :mod:`ivrkit.world.arm`, the targets' :mod:`ivrkit.trajectories` and the camera models, never
the renderer):

- :func:`hard_scenes` — fresh renders of such scenes under the varying light, with the truth;
- :func:`covering_joints` — joint angles that put one part of the arm between a camera and the
  target sphere (:func:`covering` checks a configuration);
- :func:`touching_times` — the times at which the sphere and the box touch in a camera's view;
- :func:`cover_depth` and :func:`box_gap` — how far the arm reaches into the sphere's disc and
  how near the box comes to it, tick by tick, to sort a recording's errors by their cause;
- :func:`disc_radius` and :func:`seen_fraction` — how big the sphere looks, and how much of it
  a render shows (from the simulator's segmentation: for tests only, never for vision).

The tests draw their scenes with a seeded ``numpy.random.Generator`` of their own, so every
grading run sees scenes that no solution was tuned on.

>>> import numpy as np
>>> from ivrkit.camera import default_cameras
>>> cam1, cam2 = default_cameras()
>>> target = np.array([0.5, 2.5, 6.5])
>>> q = covering_joints(target, cam1, np.random.default_rng(0), part="link3")
>>> covering(q, target, cam1, part="link3")
True
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry, trajectories
from ivrkit.checks import check_array, check_choice, check_int, check_points
from ivrkit.sim import LIGHTING_MODES, Sim
from ivrkit.world import World
from ivrkit.world.arm import sphere_positions

#: The parts of the arm that can cover the target: the two outer links and two spheres.
PARTS = ("link2", "link3", "green", "red")

# Each part as a segment between two sphere centres (a sphere: a segment of length 0) and
# its radius, m.
_SEGMENTS = {"link2": ("blue", "green", geometry.LINK_RADII[1]),
             "link3": ("green", "red", geometry.LINK_RADII[2]),
             "green": ("green", "green", geometry.SPHERE_RADII["green"]),
             "red": ("red", "red", geometry.SPHERE_RADII["red"])}

# The box's eight corners relative to its centre, m.
_CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)]
                    ) * np.asarray(geometry.BOX_SIZE) / 2


def disc_radius(centre, camera, radius=geometry.TARGET_RADIUS):
    """Radius in pixels of the disc that a sphere makes in a camera's image.

    A sphere of radius :math:`r` at distance :math:`D` from the centre of projection fills a
    cone of half-angle :math:`\\arcsin(r / D)`; near the image centre its disc has the radius

    .. math:: \\rho = f \\tan\\left(\\arcsin\\frac{r}{D}\\right) = \\frac{f\\,r}{\\sqrt{D^2 - r^2}}

    Parameters
    ----------
    centre : (3,) or (n, 3) float, metres
    camera : ivrkit.Camera
    radius : float, metres

    Returns
    -------
    float or (n,) float, pixels

    >>> from ivrkit.camera import default_cameras
    >>> round(disc_radius([0.0, 0.0, 5.5], default_cameras()[0]), 2)
    10.6
    """
    centre, single = check_points("centre", centre)
    distance = np.linalg.norm(centre - np.asarray(camera.position), axis=1)
    rho = camera.focal_length * radius / np.sqrt(distance ** 2 - radius ** 2)
    return float(rho[0]) if single else rho


def _reach(q, target, camera, part):
    """How deep (in disc radii) ``part`` reaches into the target's disc, where it is in front of
    the target: 0 touching the disc's edge, 1 reaching its centre, 2 across it; -inf where it is
    not wholly in front. ``q`` (n, 4), ``target`` (n, 3) or (3,); returns (n,)."""
    start, end, radius = _SEGMENTS[part]
    points = sphere_positions(q)
    a, b = points[start], points[end]
    ua, ub = camera.project(a), camera.project(b)
    centre = camera.project(target)
    along = ub - ua
    length2 = np.maximum((along * along).sum(axis=1), 1e-12)
    s = np.clip(((centre - ua) * along).sum(axis=1) / length2, 0.0, 1.0)
    nearest = a + s[:, None] * (b - a)
    gap = np.linalg.norm(ua + s[:, None] * along - centre, axis=1)
    depth = camera.to_camera(nearest)[:, 2]
    part_radius = camera.focal_length * radius / depth
    disc = disc_radius(np.broadcast_to(target, a.shape), camera)
    in_front = depth + radius < camera.to_camera(target)[..., 2] - geometry.TARGET_RADIUS
    return np.where(in_front, (disc + part_radius - gap) / disc, -np.inf)


def cover_depth(q, target, camera, *, parts=PARTS):
    """How deep the arm reaches into the target sphere's disc in a camera's image.

    For each part of the arm in front of the sphere (nearer the camera), how far its outline
    reaches into the sphere's disc, in disc radii: 0 where it touches the disc's edge, 1 where
    it covers the centre, 2 where it reaches across; the deepest part counts. A joint sphere
    nearer the camera than the target can reach further than 2 and hide it whole.

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
        Joint angles (e.g. a recording's true ``joints``).
    target : (3,) or (n, 3) float, metres
        The target sphere's centre.
    camera : ivrkit.Camera
    parts : sequence of str
        Which of :data:`PARTS` count.

    Returns
    -------
    float or (n,) float
        Negative (or -inf) where nothing is in front of the sphere.

    >>> from ivrkit.camera import default_cameras
    >>> float(cover_depth([0.0, 0.0, 0.0, 0.0], [0.5, 2.5, 6.5], default_cameras()[0]))
    -inf
    """
    q = check_array("q", q, (None, 4) if np.ndim(q) == 2 else (4,))
    single = q.ndim == 1
    q = np.atleast_2d(q)
    target = check_array("target", target, (3,) if np.ndim(target) == 1 else (len(q), 3))
    depth = np.max([_reach(q, target, camera, _check_part(part)) for part in parts], axis=0)
    return float(depth[0]) if single else depth


def covering(q, target, camera, *, part="link3", reach=(0.5, 2.0)):
    """Whether joint angles ``q`` put ``part`` in front of the target sphere in ``camera``.

    Parameters
    ----------
    q : (4,) float, radians
    target : (3,) float, metres
        The target sphere's centre.
    camera : ivrkit.Camera
    part : {"link2", "link3", "green", "red"}
    reach : (float, float)
        The least and the most that the part must reach into the sphere's disc, in disc radii
        (see :func:`cover_depth`).

    Returns
    -------
    bool
    """
    depth = cover_depth(q, target, camera, parts=(part,))
    return bool(reach[0] <= depth <= reach[1])


def covering_joints(target, camera, rng, *, part="link3", reach=(0.5, 2.0), tries=4000):
    """Random joint angles (within the limits) that put ``part`` in front of the target.

    Draws ``tries`` configurations uniformly within the joint limits and returns one, at
    random, of those that cover the target as :func:`covering` says.

    Parameters
    ----------
    target : (3,) float, metres
    camera : ivrkit.Camera
    rng : numpy.random.Generator
    part : {"link2", "link3", "green", "red"}
    reach : (float, float)
        See :func:`covering`.
    tries : int

    Returns
    -------
    (4,) float, radians

    Raises
    ------
    ValueError
        If ``part`` is unknown, or no configuration drawn covers the target (it may be out of
        the part's reach: try more, or another part).
    """
    target = check_array("target", target, (3,))
    part = _check_part(part)
    limits = geometry.JOINT_LIMITS
    q = rng.uniform(limits[:, 0], limits[:, 1], size=(int(tries), 4))
    depth = _reach(q, target, camera, part)
    good = q[(depth >= reach[0]) & (depth <= reach[1])]
    if len(good) == 0:
        raise ValueError(f"no configuration of {tries} puts {part} {reach} disc radii into the "
                         f"target at {np.round(target, 2)} in the camera at {camera.position}")
    return good[rng.integers(len(good))]


def box_gap(target, box, camera):
    """How far apart (pixels) the target sphere's disc and the box's outline are in an image.

    The box's outline is taken as the bounding rectangle of its projected corners; the gap is
    the distance from the disc's edge to that rectangle (negative where they overlap).

    Parameters
    ----------
    target, box : (3,) or (n, 3) float, metres
        The centres of the sphere and of the box.
    camera : ivrkit.Camera

    Returns
    -------
    float or (n,) float, pixels

    >>> from ivrkit.camera import default_cameras
    >>> cam1, cam2 = default_cameras()
    >>> p, b = trajectories.target_position(0.0), trajectories.box_position(0.0)
    >>> round(box_gap(p, b, cam1), 1), bool(box_gap(p, b, cam2) < 1)
    (54.6, True)
    """
    target, single = check_points("target", target)
    box, _ = check_points("box", box)
    corners = (box[:, None, :] + _CORNERS[None]).reshape(-1, 3)
    uv = camera.project(corners).reshape(len(box), 8, 2)
    centre = camera.project(target)
    nearest = np.clip(centre, uv.min(axis=1), uv.max(axis=1))
    gap = np.linalg.norm(centre - nearest, axis=1) - disc_radius(target, camera)
    return float(gap[0]) if single else gap


def touching_times(camera, *, within=1.0, step=0.05, period=None, world=None):
    """The times (s) at which the target sphere and the box touch or overlap in ``camera``.

    Parameters
    ----------
    camera : ivrkit.Camera
    within : float, pixels
        The largest :func:`box_gap` that counts as touching.
    step : float, seconds
        The time grid's spacing.
    period : float, seconds, optional
        How long to look; by default the target's period in ``world`` (30 s in the original).
    world : ivrkit.World, optional
        Whose paths; :meth:`ivrkit.World.original` by default.

    Returns
    -------
    (n,) float, seconds, in ``[0, period)``

    >>> from ivrkit.camera import default_cameras
    >>> cam1, cam2 = default_cameras()
    >>> len(touching_times(cam1)), float(touching_times(cam2)[0])
    (0, 0.0)
    """
    world = World.original() if world is None else world
    t = np.arange(0.0, world.target_position.period if period is None else period, step)
    gap = box_gap(world.target_position(t), world.box_position(t), camera)
    return t[gap <= within]


def seen_fraction(mask, centre, camera, radius=geometry.TARGET_RADIUS):
    """How much of a sphere's disc a render shows: its segmentation pixels over the disc's area.

    Parameters
    ----------
    mask : (H, W) bool
        The sphere's pixels in one camera (``sim.segmentation()[k]["target"]``).
    centre : (3,) float, metres
    camera : ivrkit.Camera
    radius : float, metres

    Returns
    -------
    float
        About 0 (hidden) to 1 (all of it seen; the pixel grid makes whole discs 0.93–0.99).
    """
    area = np.pi * disc_radius(centre, camera, radius) ** 2
    return float(np.count_nonzero(mask) / area)


@dataclass(frozen=True)
class Scene:
    """One rendered scene for judging a target detector.

    Attributes
    ----------
    kind : str
        ``"touching"`` (the box touches the sphere in camera 2), ``"clear"`` (random joint
        angles), or which part covers the sphere in which camera, e.g. ``"link3 in camera 1"``.
    t : float, seconds
    images : (image1, image2), each (H, W, 3) uint8 RGB
    cameras : (Camera, Camera)
    truth : ivrkit.Truth
    seen : (float, float)
        How much of the sphere's disc each camera shows (:func:`seen_fraction`).
    """

    kind: str
    t: float
    images: tuple
    cameras: tuple
    truth: object
    seen: tuple

    def __repr__(self):
        seen = ", ".join(f"{s:.2f}" for s in self.seen)
        return f"Scene({self.kind}, t={self.t:.2f} s, seen ({seen}))"


def hard_scenes(rng, *, touching=3, covered=6, clear=3, lighting="varying", image_size=800,
                world=None):
    """Render fresh scenes that a target detector finds hard, with their truth.

    ``touching`` scenes at times when the box touches the sphere in camera 2
    (:func:`touching_times`), ``covered`` scenes with a random part of the arm in front of the
    sphere in a random camera (:func:`covering_joints`), ``clear`` scenes with random joint
    angles; times are random over the 30 s period, so the varying light is anywhere in its
    sweep. The scenes come sorted by time (one simulation steps through them). In a world
    whose box never touches the sphere in camera 2, the "touching" scenes are the times the two
    come nearest there.

    Parameters
    ----------
    rng : numpy.random.Generator
    touching, covered, clear : int
        How many scenes of each kind.
    lighting : {"fixed", "varying"}
    image_size : int, pixels
    world : ivrkit.World, optional
        The world the scenes are in; :meth:`ivrkit.World.original` by default.

    Returns
    -------
    list of Scene

    Raises
    ------
    ValueError
        For a negative count or an unknown lighting mode.
    """
    counts = [check_int(name, n, low=0) for name, n in
              (("touching", touching), ("covered", covered), ("clear", clear))]
    check_choice("lighting", lighting, LIGHTING_MODES)
    limits = geometry.JOINT_LIMITS
    world = World.original() if world is None else world
    period = world.target_position.period
    with Sim(image_size=image_size, lighting=lighting, world=world) as sim:
        cameras = sim.cameras
        times = touching_times(cameras[1], world=world)
        if counts[0] and not len(times):
            grid = np.arange(0.0, period, 0.05)
            gaps = box_gap(world.target_position(grid), world.box_position(grid), cameras[1])
            times = grid[gaps <= np.quantile(gaps, 0.02)]
        plans = [("touching", float(rng.choice(times)), None) for _ in range(counts[0])]
        while len(plans) < counts[0] + counts[1]:
            t, k = float(rng.uniform(0, period)), int(rng.integers(2))
            part = str(rng.choice(PARTS))
            try:
                q = covering_joints(world.target_position(t), cameras[k], rng, part=part)
            except ValueError:  # out of that part's reach from that camera: draw again
                continue
            plans.append((f"{part} in camera {k + 1}", t, q))
        plans += [("clear", float(rng.uniform(0, period)), None) for _ in range(counts[2])]
        result = []
        for kind, t, q in sorted(plans, key=lambda plan: plan[1]):
            sim.step(max(t - sim.t, 0.0))
            sim.set_joints(rng.uniform(limits[:, 0], limits[:, 1]) if q is None else q)
            truth = sim.truth()
            masks = sim.segmentation()
            seen = tuple(seen_fraction(mask["target"], truth.target, camera)
                         for mask, camera in zip(masks, cameras))
            result.append(Scene(kind, truth.t, sim.render(), cameras, truth, seen))
    return result


def _check_part(part):
    if part not in PARTS:
        raise ValueError(f"part must be one of {PARTS!r}, got {part!r}")
    return part
