"""Hard arm poses for the tests of notebooks 02, 03 and 09: the sphere centres of given joint
angles, the joint angles that hide the red sphere behind the green one in a camera, when a motion
passes the q3 = +-pi/2 singularity (:func:`singular_moments`), and which spheres a render shows
clear.

The tests draw their own seeded random poses and judge a student's function against the
simulator's truth. Random joint angles rarely hide a sphere wholly, so :func:`hiding_q4` finds
such a pose from the geometry (the camera model and the arm's chain, never the renderer);
:func:`ivrkit.coursework.scenes.seen_fraction` then measures how much of a sphere a render shows,
and :func:`sphere_discs` which spheres a test may ask to be found on their own.

>>> spheres = arm_spheres([0.0, 0.0, 0.0])
>>> {colour: p.tolist() for colour, p in spheres.items()}
{'yellow': [0.0, 0.0, 0.0], 'blue': [0.0, 0.0, 2.5], 'green': [0.0, 0.0, 6.0], 'red': [0.0, 0.0, 9.0]}
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry
from ivrkit.checks import check_array, check_number
from ivrkit.coursework.scenes import disc_radius
from ivrkit.world.arm import sphere_positions

#: A sphere's disc counts as clear if it is at least this far from the other spheres' discs and
#: from the orange target and box, pixels: a sphere that orange touches or partly hides is not
#: asked for (what shows of it may be a sliver of arc, and its outline is orange's).
CLEAR_GAP = 2.0
#: The largest fraction of a clear disc (grown by :data:`CLEAR_GAP`) that orange may cover.
MAX_ORANGE = 0.0
#: Each sphere's parent in the chain (the yellow one's is the blue one): a sphere seen in one
#: camera only is placed from its parent.
PARENTS = {"yellow": "blue", "blue": "yellow", "green": "blue", "red": "green"}


def arm_points(q):
    """The green and red centres of ``(q2, q3, q4)`` (joint 1 at 0), by the simulator's
    link states (:func:`ivrkit.world.arm.sphere_positions`).

    Parameters
    ----------
    q : (3,) or (n, 3) float, radians

    Returns
    -------
    green, red : (3,) or (n, 3) float, m

    >>> [p.round(6).tolist() for p in arm_points([0.0, 0.0, 0.0])]
    [[0.0, 0.0, 6.0], [0.0, 0.0, 9.0]]
    """
    q = np.asarray(q, dtype=float)
    spheres = sphere_positions(np.concatenate([np.zeros(q.shape[:-1] + (1,)), q], axis=-1))
    return spheres["green"], spheres["red"]


def arm_spheres(q, *, noise=0.0, rng=None):
    """The four sphere centres of joint angles ``(q2, q3, q4)`` (joint 1 at 0), as
    ``locate_spheres`` returns them, optionally with noise.

    Parameters
    ----------
    q : (3,) float, radians
    noise : float, metres
        Standard deviation of Gaussian noise added to the green and red centres.
    rng : numpy.random.Generator, optional
        Where the noise comes from (needed when ``noise`` > 0).

    Returns
    -------
    dict of str -> (3,) float, metres
        ``"yellow"`` at the origin, ``"blue"`` at (0, 0, 2.5), ``"green"``, ``"red"``.

    Raises
    ------
    ValueError
        If ``q`` is not a finite ``(3,)`` array, or ``noise`` > 0 without ``rng``.

    >>> arm_spheres([0.0, 0.0, np.pi / 2])["red"].round(6) + 0.0
    array([ 0., -3.,  6.])
    """
    green, red = arm_points(check_array("q", q, (3,)))
    if noise:
        if rng is None:
            raise ValueError(f"rng must be a numpy Generator when noise > 0, got noise={noise!r} "
                             f"and no rng")
        green = green + rng.normal(scale=noise, size=3)
        red = red + rng.normal(scale=noise, size=3)
    return {"yellow": np.zeros(3), "blue": np.array([0.0, 0.0, geometry.LINK_LENGTHS[0]]),
            "green": green, "red": red}


def hiding_q4(q2, q3, camera, *, steps=1001):
    """The q4 that points link 3 straight away from ``camera``, so that the green sphere (r 0.4)
    hides the red one (r 0.3, 3 m further) in that camera's image.

    Whether joint 4 can point link 3 along the camera's ray depends on ``q2`` and ``q3``: for
    camera 2, ``q3`` near 0 and ``q2`` in about [-0.9, 0] do; check the result with
    ``sim.segmentation()``.

    Parameters
    ----------
    q2, q3 : float, radians
    camera : ivrkit.Camera
    steps : int
        How finely q4 is searched over [-pi/2, pi/2].

    Returns
    -------
    float, radians

    >>> from ivrkit.camera import default_cameras
    >>> round(hiding_q4(-0.5, 0.0, default_cameras()[1]), 2)
    -1.07
    """
    position = np.asarray(camera.position, dtype=float)
    candidates = np.linspace(-np.pi / 2, np.pi / 2, int(steps))
    misalignment = []
    for q4 in candidates:
        green, red = arm_points(np.array([q2, q3, q4]))
        ray = (green - position) / np.linalg.norm(green - position)
        misalignment.append(np.arccos(np.clip(ray @ (red - green) / geometry.LINK_LENGTHS[2], -1, 1)))
    return float(candidates[int(np.argmin(misalignment))])


def singular_moments(signals, *, duration=30.0, within=0.05, step=0.01, joint=3,
                     angle=np.pi / 2):
    """When a motion brings a joint to a singular angle: the times of its closest approaches to
    ``±angle`` (by default q3 = ±π/2, notebook 03's singularity), one per pass that comes
    within ``within`` of it.

    Parameters
    ----------
    signals : callable
        Joint targets of time, ``(n,) -> (n, 4)`` radians (``world.sinusoidal_joints``).
    duration : float, seconds
        The motion runs from 0 to ``duration``.
    within : float, radians
        How close to ``±angle`` a pass must come.
    step : float, seconds
        How finely the motion is sampled.
    joint : {1, 2, 3, 4}
        Whose angle.
    angle : float, radians
        The angle, at or above 0: ``±angle`` are the same singularity (0 for a straight joint,
        π for joint 1 at its limits).

    Returns
    -------
    (k,) float, seconds
        In time order; empty if the joint never comes within ``within`` of ``±angle``.

    >>> from ivrkit.world import World
    >>> singular_moments(World.original().sinusoidal_joints).round(2)
    array([ 9., 27.])
    >>> singular_moments(World.original().joint1_moving, joint=1, angle=np.pi).round(2)
    array([ 7.5, 22.5])
    """
    duration = check_number("duration", duration, low=0, low_open=True)
    if joint not in (1, 2, 3, 4):
        raise ValueError(f"joint must be 1, 2, 3 or 4, got {joint!r}")
    t = np.arange(0.0, duration + step / 2, check_number("step", step, low=0, low_open=True))
    q = np.asarray(signals(t), dtype=float)[:, joint - 1]
    gap = np.abs(np.abs(q) - check_number("angle", angle, low=0))
    near = gap <= check_number("within", within, low=0)
    # A pass starts where the joint comes near, or (away from 0) crosses to the other side
    # while near.
    same_side = np.sign(q[1:]) == np.sign(q[:-1]) if angle > 0 else np.ones(len(q) - 1, bool)
    starts = np.flatnonzero(near & ~np.r_[False, near[:-1] & same_side])
    ends = np.r_[starts[1:], len(t)]
    return np.array([t[a + np.argmin(np.where(near[a:b], gap[a:b], np.inf))]
                     for a, b in zip(starts, ends)])


@dataclass(frozen=True)
class SphereDisc:
    """Where a sphere is in one image, from the simulator (for tests only, never for vision).

    Attributes
    ----------
    uv : (2,) float, pixels
        Its centre's projection.
    radius : float, pixels
        Its disc's radius (:func:`ivrkit.coursework.scenes.disc_radius`).
    orange : float
        The fraction of its disc, grown by :data:`CLEAR_GAP`, that the target and the box cover
        (0-1): above 0, orange touches it or stands in front of it.
    clear : bool
        Its disc is :data:`CLEAR_GAP` from the other spheres' and at most :data:`MAX_ORANGE`
        of it is covered by orange: a method can be asked to find it on its own, to a pixel.
    """

    uv: np.ndarray
    radius: float
    orange: float
    clear: bool

    def __repr__(self):
        return (f"SphereDisc(uv={np.round(self.uv, 1).tolist()}, radius={self.radius:.1f}, "
                f"orange={self.orange:.2f}, clear={self.clear})")


def sphere_discs(truth, cameras, masks, *, max_orange=MAX_ORANGE):
    """Each sphere's disc in each camera, and whether it is clear of the others and of orange.

    Parameters
    ----------
    truth : ivrkit.Truth
        ``sim.truth()``.
    cameras : (Camera, Camera)
        ``sim.cameras``.
    masks : tuple of two dicts str -> (H, W) bool
        ``sim.segmentation()`` of the same instant: its ``"target"`` and ``"box"`` masks.
    max_orange : float, 0-1
        The largest fraction of a clear disc that the target and box may hide.

    Returns
    -------
    tuple of two dicts str -> SphereDisc
        Per camera, keyed by sphere colour.

    Raises
    ------
    ValueError
        If ``masks`` is not one dict per camera, or ``max_orange`` is outside [0, 1].

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800, robot="black") as sim:
    ...     sim.set_joints([0.0, 0.5, -0.4, 0.9])
    ...     discs = sphere_discs(sim.truth(), sim.cameras, sim.segmentation())
    >>> [all(d.clear for d in camera.values()) for camera in discs]    # the original world
    [True, True]
    """
    max_orange = check_number("max_orange", max_orange, low=0.0, high=1.0)
    if len(masks) != len(cameras):
        raise ValueError(f"masks must hold one dict per camera ({len(cameras)}), got {len(masks)}")
    result = []
    for camera, mask in zip(cameras, masks):
        where = {colour: (camera.project(p), float(disc_radius(p, camera, geometry.SPHERE_RADII[colour])))
                 for colour, p in truth.spheres.items()}
        orange = mask["target"] | mask["box"]
        rows, cols = np.nonzero(orange)
        discs = {}
        for colour, (uv, radius) in where.items():
            apart = all(np.linalg.norm(uv - uv2) > radius + r2 + CLEAR_GAP
                        for c2, (uv2, r2) in where.items() if c2 != colour)
            hidden = np.count_nonzero(np.hypot(cols - uv[0], rows - uv[1]) <= radius + CLEAR_GAP)
            fraction = min(hidden / (np.pi * radius ** 2), 1.0)
            discs[colour] = SphereDisc(uv, radius, fraction, bool(apart and fraction <= max_orange))
        result.append(discs)
    return tuple(result)


def fair_to_locate(discs, colour):
    """Whether a test may judge where a method locates ``colour``'s sphere in 3-D.

    Not if the target or box touches it in either camera; and where it is not clear in both
    cameras (the chain then places it from its parent, along one camera's ray), not if they
    touch its parent either: an error there is orange's, not the method's.

    Parameters
    ----------
    discs : tuple of two dicts str -> SphereDisc
        :func:`sphere_discs` of the scene.
    colour : str
        A sphere colour.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=800, robot="black") as sim:
    ...     sim.set_joints([0.0, 0.5, -0.4, 0.9])
    ...     discs = sphere_discs(sim.truth(), sim.cameras, sim.segmentation())
    >>> [fair_to_locate(discs, colour) for colour in ("yellow", "blue", "green", "red")]
    [True, True, True, True]
    """
    def touched(name):
        return any(camera[name].orange > 0 for camera in discs)

    if touched(colour):
        return False
    return all(camera[colour].clear for camera in discs) or not touched(PARENTS[colour])
