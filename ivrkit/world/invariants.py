"""What every world must satisfy, measured with its margin; and the loop that predicts avoidance.

A world keeps the assignment's character if its motions, paths, light and table pass the checks
below. Each check is an :class:`Invariant`: a named value, the bound it must keep and the
margin by which it keeps it, so tests and the benchmark can assert and print them.

- **joint signals** start at q = 0, keep every sphere at least :data:`FLOOR_MARGIN` above the
  floor over :data:`SIGNAL_HORIZON` seconds, and have periods in :data:`PERIODS`; in task 2.1's
  first :data:`SINGULAR_SECONDS`, q3 comes within :data:`PASS_WITHIN` of +π/2 and of −π/2 (the
  singularity notebook 03 is about); option 4.1's joint 1 sweeps at least :data:`JOINT1_SWEEP`
  of ±π and, within notebook 08's :data:`JOINT1_SECONDS`, comes within :data:`PASS_WITHIN` of
  +π and of −π;
- **a sphere hides behind another**: in task 2.1's first :data:`OCCLUSION_SECONDS`, at some
  tick one of the blue, green and red spheres shows at most :data:`HIDDEN` of its disc in one
  camera, the rest covered by another sphere or a link (:func:`hiding_invariants`);
- **target and box** stay inside both 800 px images by :data:`IMAGE_MARGIN` pixels, never
  overlap each other in either image, and stay clear of the floor and the arm's base; the
  target is out of the reachable workspace (:func:`ivrkit.workspace.workspace_distance`) for
  part of its period, :data:`UNREACHABLE`, no more, and starts :data:`START_OFFSET` off the
  x–z plane (:func:`start_invariants`);
- **avoidance matters**: following the target without avoidance, links 2 and 3 come within
  :data:`CLOSE_APPROACH` of the box; the null-space term alone (no shift of the goal) adds at
  least :data:`NULLSPACE_GAIN` to their closest approach and tracks as well. Both are
  predicted by :func:`ivrkit.world.predict.kinematic_follow` (pybullet's inverse kinematics on
  a perfect arm, the true target, the box avoided once both cameras see it) and held to the
  tighter bounds :data:`PREDICTED_APPROACH` and :data:`PREDICTED_GAIN`, so that they hold in
  the real loop with vision;
- **the target stays in view**: on task 2.1's motion the arm never covers more than a quarter
  of the target's disc in either camera (:data:`TARGET_VISIBLE`);
- **configurations** keep every sphere above the floor and each sphere visible, in at least
  one camera, by :data:`VISIBLE` of its disc (ray-cast against the arm's spheres and links);
- **light** sweeps within :data:`LIGHT_RANGE` with a period in :data:`LIGHT_PERIODS`.

Positions in metres (world frame), times in simulated seconds, pixels of the 800 px cameras.

>>> from ivrkit.world import World
>>> floor = signal_invariants(World.original().sinusoidal_joints, "sinusoidal_joints")[1]
>>> floor.name, round(floor.value, 3)   # the report's arm dips 9 cm under the base disc's plane
('sinusoidal_joints: lowest sphere above the floor', -0.095)
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import geometry
from ivrkit.camera import default_cameras
from ivrkit.clearance import BOX_HALF_SIZE
from ivrkit.workspace import workspace_distance
from ivrkit.world import arm, predict, visibility

#: The floor: the plane of the white base disc, under the yellow sphere (z = -0.7), m.
FLOOR = -geometry.SPHERE_RADII["yellow"]
#: The blue, green and red spheres' bottoms (and the target's and box's) stay this far above
#: the floor, m.
FLOOR_MARGIN = 0.1
#: How long the joint signals are checked for, s (they are not periodic as a whole; the
#: notebooks record 20-30 s).
SIGNAL_HORIZON = 60.0
#: Joint periods, s: slow enough to track, fast enough that 20 s show a good part of each.
PERIODS = (12.0, 40.0)
#: Option 4.1's joint 1 amplitude, at least this fraction of π.
JOINT1_SWEEP = 0.7
#: How near a joint must come to the angle it passes (q3 to ±π/2, option 4.1's q1 to ±π), rad.
PASS_WITHIN = 0.05
#: Task 2.1's seconds in which q3 passes both ±π/2 (notebook 03 records 30 s).
SINGULAR_SECONDS = 30.0
#: Option 4.1's seconds in which q1 passes both ±π (notebook 08 records 30 s).
JOINT1_SECONDS = 30.0
#: Pixels between an object's outline and the image's edge (800 px images).
IMAGE_MARGIN = 40.0
#: How far off the x–z plane the target starts, at least, m. The arm starts upright (q = 0),
#: where joints 2 and 4 both turn about x: the target's side of that plane decides which way
#: the elbow first bends, and near it the kit's controller and the predictor can bend
#: opposite ways (one world of 31 measured, the target 0.19 m off: the predicted approach
#: -0.20 m, the real +0.34 m).
START_OFFSET = 0.5
#: Fraction of the target's period it spends out of reach: (at least, at most; the report's
#: target is out of reach 45 % of the time).
UNREACHABLE = (0.05, 0.5)
#: Closest approach of links 2/3 to the box without avoidance, at most, m.
CLOSE_APPROACH = 0.3
#: What the null-space term must add to that closest approach, at least, m.
NULLSPACE_GAIN = 0.3
#: The bounds the prediction (:func:`avoidance_invariants`) is held to, m: tighter than the real
#: loop's by the predictor's worst disagreement with it, with vision at 800 px (over 40 worlds
#: of a fresh course, links 2/3's real closest approach at most 0.31 m further than predicted
#: and the real gain at most 0.31 m below; docs/worlds.md). The approach's bound is 0: the
#: worlds the real arm passed furthest from the box had predicted approaches just above it
#: (+0.025 -> +0.21 m, +0.046 -> +0.29 m real, against the bar's 0.3).
PREDICTED_APPROACH = CLOSE_APPROACH - 0.3
PREDICTED_GAIN = NULLSPACE_GAIN + 0.3
#: Within :data:`LIMIT_WINDOW` seconds of the predicted closest approach, joints 2–4 stay this
#: far from their limits, rad: where one is at its limit (the elbow, the target out of reach)
#: the real arm, its motor saturated, lags the predicted one (a world measured: 0.64 m).
LIMIT_CLEARANCE = 0.05
LIMIT_WINDOW = 1.0
#: The null-space run's tracking error above the floor may exceed the plain run's by this, m.
TRACKING_SLACK = 0.05
#: The time span whose closest approach counts, s: after the arm has caught the target and
#: within notebook 07's 20 s runs.
APPROACH_WINDOW = (4.0, 20.0)
#: How much the target's and the box's outlines (the box's as the disc of its half-diagonal)
#: may overlap in an image, px: a sliver, never enough to hide the target.
IMAGE_OVERLAP = 10.0
#: Fraction of a sphere's disc that must show in at least one camera, per configuration.
VISIBLE = 0.3
#: The target's disc shows at least this fraction of itself in each camera over the first
#: :data:`OCCLUSION_SECONDS` of task 2.1's motion.
TARGET_VISIBLE = 0.75
OCCLUSION_SECONDS = 30.0
#: At some tick of task 2.1's first :data:`OCCLUSION_SECONDS`, some sphere (blue, green or
#: red) shows at most this fraction of its disc in one camera: mostly hidden.
HIDDEN = 0.5
#: The light's coefficient stays within this, and its period within :data:`LIGHT_PERIODS`, s.
LIGHT_RANGE = (0.05, 0.8)
LIGHT_PERIODS = (6.0, 20.0)

_CAMERAS = default_cameras(800)
_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)
_RADII = np.array([geometry.SPHERE_RADII[c] for c in geometry.SPHERE_COLOURS])
# The box's outline as a disc: its half-diagonal in the cameras' (vertical) image planes.
_BOX_RADIUS = float(np.hypot(BOX_HALF_SIZE[0], BOX_HALF_SIZE[2]))


@dataclass(frozen=True)
class Invariant:
    """One measured property of a world and the bound it must keep.

    Attributes
    ----------
    name : str
    value : float
        What was measured (its unit in ``unit``).
    bound : float
        The requirement: ``value >= bound`` if ``at_least``, else ``value <= bound``.
    at_least : bool
    unit : str

    >>> Invariant("x", 0.5, 0.3, True, "m").margin
    0.2
    """

    name: str
    value: float
    bound: float
    at_least: bool
    unit: str = ""

    @property
    def margin(self):
        """How far inside its bound the value is (negative: the invariant is broken)."""
        return round(self.value - self.bound if self.at_least else self.bound - self.value, 12)

    @property
    def holds(self):
        """Whether the value keeps its bound."""
        return self.margin >= 0

    def __repr__(self):
        sign = ">=" if self.at_least else "<="
        return (f"Invariant({self.name}: {self.value:.4g} {sign} {self.bound:.4g} {self.unit}, "
                f"margin {self.margin:.3g})")


def signal_invariants(signals, name):
    """The invariants of one set of joint signals (task 2.1's or option 4.1's).

    Parameters
    ----------
    signals : ivrkit.world.JointSignals
    name : str
        ``"sinusoidal_joints"`` or ``"joint1_moving"`` (4.1's adds the sweep of joint 1).

    Returns
    -------
    list of Invariant
        The start at q = 0 (rad), the lowest sphere's bottom over :data:`SIGNAL_HORIZON` (m),
        the shortest and longest period (s); for ``"sinusoidal_joints"`` how near q3 comes to
        +π/2 and to −π/2 in :data:`SINGULAR_SECONDS` (rad); for ``"joint1_moving"`` joint 1's
        amplitude as a fraction of π and how near q1 comes to +π and to −π in
        :data:`JOINT1_SECONDS` (rad).

    >>> from ivrkit.world import World
    >>> [i.holds for i in signal_invariants(World.original().joint1_moving, "joint1_moving")]
    [True, False, True, True, True, True, True]
    >>> passes = signal_invariants(World.original().sinusoidal_joints, "sinusoidal_joints")[4:]
    >>> [(i.name, i.value) for i in passes]   # the report's q3 reaches ±π/2 at 9 s and 27 s
    [('sinusoidal_joints: q3 comes near +π/2', 0.0), ('sinusoidal_joints: q3 comes near -π/2', 0.0)]
    """
    t = np.arange(0.0, SIGNAL_HORIZON, 0.05)
    lowest = float(np.min(_sphere_heights(signals(t))))
    moving = [p for a, p in zip(signals.amplitudes, signals.periods) if a != 0]
    found = [
        Invariant(f"{name}: start at q = 0", float(np.max(np.abs(signals(0.0)))), 0.0, False,
                  "rad"),
        Invariant(f"{name}: lowest sphere above the floor", lowest, FLOOR_MARGIN, True, "m"),
        Invariant(f"{name}: shortest period", min(moving), PERIODS[0], True, "s"),
        Invariant(f"{name}: longest period", max(moving), PERIODS[1], False, "s"),
    ]
    if name == "sinusoidal_joints":
        found += _passes(signals, name, 2, np.pi / 2, "π/2", SINGULAR_SECONDS)
    if name == "joint1_moving":
        found.append(Invariant(f"{name}: joint 1's sweep, fraction of π",
                               abs(signals.amplitudes[0]) / np.pi, JOINT1_SWEEP, True))
        found += _passes(signals, name, 0, np.pi, "π", JOINT1_SECONDS)
    return found


def _passes(signals, name, joint, angle, label, seconds):
    """How near joint ``joint`` comes to ``+angle`` and to ``-angle`` in ``seconds`` (rad)."""
    q = signals(np.linspace(0.0, seconds, int(seconds * 100) + 1))[:, joint]
    return [Invariant(f"{name}: q{joint + 1} comes near {sign}{label}",
                      round(float(np.min(np.abs(q - side * angle))), 12), PASS_WITHIN, False,
                      "rad")
            for sign, side in (("+", 1.0), ("-", -1.0))]


def _sphere_heights(q):
    """``(n, 3)`` height of the blue, green and red spheres' bottoms above the floor, m."""
    points = arm.sphere_positions(q)
    return (np.stack([points[c][:, 2] for c in geometry.SPHERE_COLOURS[1:]], axis=1)
            - _RADII[1:] - FLOOR)


def path_invariants(target, box):
    """The invariants of the target's and the box's paths, sampled over one period of each.

    Parameters
    ----------
    target, box : ivrkit.world.Orbit

    Returns
    -------
    list of Invariant
        Each object's smallest margin to the image edges (px, both cameras), the smallest gap
        between their outlines in either image (px), the lowest point of each (m), the target's
        distance from the base and link 1 (m), and the fraction of its period out of reach.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> all(i.holds for i in path_invariants(world.target_position, world.box_position))
    True
    """
    period = max(target.period, box.period)
    t = np.linspace(0.0, period, 721)
    p, b = target(t), box(t)
    found = []
    for label, points, radius in (("target", p, geometry.TARGET_RADIUS), ("box", b, _BOX_RADIUS)):
        edge = min(float(np.min(_edge_margin(camera, points, radius))) for camera in _CAMERAS)
        found.append(Invariant(f"{label}: inside both images", edge, IMAGE_MARGIN, True, "px"))
    gap = min(float(np.min(_image_gap(camera, p, b))) for camera in _CAMERAS)
    found.append(Invariant("target and box apart in both images", gap, -IMAGE_OVERLAP, True,
                           "px"))
    found.append(Invariant("target: lowest point above the floor",
                           float(np.min(p[:, 2])) - geometry.TARGET_RADIUS - FLOOR, FLOOR_MARGIN,
                           True, "m"))
    found.append(Invariant("box: lowest point above the floor",
                           float(np.min(b[:, 2])) - BOX_HALF_SIZE[2] - FLOOR, FLOOR_MARGIN,
                           True, "m"))
    base = float(np.min(_distance_to_link1(p))) - geometry.TARGET_RADIUS - geometry.SPHERE_RADII[
        "yellow"]
    found.append(Invariant("target: clear of the base and link 1", base, FLOOR_MARGIN, True, "m"))
    cycle = np.linspace(0.0, target.period, 360, endpoint=False)
    out = float(np.mean(workspace_distance(target(cycle)) > 0))
    found.append(Invariant("target: fraction of its period out of reach", out,
                           UNREACHABLE[0], True))
    found.append(Invariant("target: fraction of its period out of reach", out,
                           UNREACHABLE[1], False))
    return found


def _edge_margin(camera, points, radius):
    """Pixels between each point's projected disc of ``radius`` and the image's nearest edge."""
    uv = camera.project(points)
    depth = camera.to_camera(points)[:, 2]
    r = camera.focal_length * radius / depth
    return np.min(np.column_stack([uv[:, 0], uv[:, 1], camera.width - 1 - uv[:, 0],
                                   camera.height - 1 - uv[:, 1]]), axis=1) - r


def _image_gap(camera, target, box):
    """Pixels between the target's and the box's projected outlines (negative: overlapping)."""
    uv_t, uv_b = camera.project(target), camera.project(box)
    f = camera.focal_length
    r_t = f * geometry.TARGET_RADIUS / camera.to_camera(target)[:, 2]
    r_b = f * _BOX_RADIUS / camera.to_camera(box)[:, 2]
    return np.linalg.norm(uv_t - uv_b, axis=1) - r_t - r_b


def _distance_to_link1(points):
    """Distance from each point to the segment from the base (0, 0, 0) to joint 2 (0, 0, L1)."""
    z = np.clip(points[:, 2], 0.0, geometry.LINK_LENGTHS[0])
    return np.linalg.norm(points - np.column_stack([np.zeros((len(z), 2)), z]), axis=1)


def start_invariants(target):
    """Whether the target's start decides which way the arm's elbow first bends.

    >>> from ivrkit.world import World
    >>> start_invariants(World.original().target_position)   # the report's starts on the plane
    [Invariant(target: starts off the x-z plane (the elbow's first bend): 0 >= 0.5 m, margin -0.5)]
    """
    offset = abs(float(np.asarray(target(0.0))[1]))
    return [Invariant("target: starts off the x-z plane (the elbow's first bend)", offset,
                      START_OFFSET, True, "m")]


def light_invariants(light):
    """The light sweep's range and period.

    >>> from ivrkit.world import World
    >>> [round(i.value, 2) for i in light_invariants(World.original().ambient_light)]
    [0.1, 0.7, 10.0, 10.0]
    """
    return [Invariant("light: darkest", light.low, LIGHT_RANGE[0], True),
            Invariant("light: brightest", light.high, LIGHT_RANGE[1], False),
            Invariant("light: period", light.period, LIGHT_PERIODS[0], True, "s"),
            Invariant("light: period", light.period, LIGHT_PERIODS[1], False, "s")]


def avoidance_invariants(target, box, *, plain=None):
    """Whether avoiding the box matters in a world, as the kinematic loop predicts it.

    Over :data:`APPROACH_WINDOW`, following the target without avoidance must bring links 2
    or 3 within :data:`CLOSE_APPROACH` of the box, and the null-space term alone (goal = the
    target) must add at least :data:`NULLSPACE_GAIN` to links 2/3's closest approach, tracking
    within :data:`TRACKING_SLACK` of the plain run (RMS above the workspace floor): in the real
    loop, with vision. The prediction is held to the bounds with margins
    (:data:`PREDICTED_APPROACH`, :data:`PREDICTED_GAIN`) that cover its measured disagreement
    with the real loop, and only where it can be trusted: no joint at its limit as links 2/3
    pass the box (:data:`LIMIT_CLEARANCE`).

    Parameters
    ----------
    target, box : ivrkit.world.Orbit
    plain : ivrkit.world.predict.KinematicRun, optional
        The run without avoidance, if already computed (it does not depend on the box).

    Returns
    -------
    list of Invariant

    >>> from ivrkit.world import World
    >>> world = World.original()   # the report's box never comes near the arm
    >>> [i.holds for i in avoidance_invariants(world.target_position, world.box_position)]
    [False, True, False, True]
    """
    seconds = APPROACH_WINDOW[1]
    plain = predict.rescore(plain or predict.kinematic_follow(target, box, seconds=seconds),
                            target, box)
    window = plain.t >= APPROACH_WINDOW[0] - 1e-9
    closest = float(np.min(plain.link_clearance[window]))
    at = plain.t[window][np.argmin(plain.link_clearance[window])]
    near = np.abs(plain.t - at) <= LIMIT_WINDOW
    off_limits = float(np.min(_LIMITS[1:, 1] - np.abs(plain.q[near][:, 1:])))
    found = [Invariant("box: links 2/3's closest approach, no avoidance (predicted)", closest,
                       PREDICTED_APPROACH, False, "m"),
             Invariant("box: joints 2-4 off their limits where links 2/3 pass it (predicted)",
                       off_limits, LIMIT_CLEARANCE, True, "rad")]
    avoiding = predict.kinematic_follow(target, box, seconds=seconds, nullspace=True)
    gain = float(np.min(avoiding.link_clearance[window])) - closest
    slack = _rms(avoiding.tracking_error[window]) - _rms(plain.tracking_error[window])
    return found + [Invariant("box: closest approach added by the null space (predicted)",
                              gain, PREDICTED_GAIN, True, "m"),
                    Invariant("box: null space's extra tracking error (predicted)", slack,
                              TRACKING_SLACK, False, "m")]


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values))))


def configuration_invariants(configurations, target):
    """Whether notebook 05's configurations keep the spheres off the floor and in view.

    A sphere counts as visible in a camera by the fraction of 37 rays through its disc that
    reach it before any other sphere, link (as a chain of balls) or the target at t = 0; the
    vision pipeline locates a sphere seen by one camera from its parent, so each sphere needs
    :data:`VISIBLE` in at least one camera.

    Parameters
    ----------
    configurations : (n, 4) float, radians
    target : ivrkit.world.Orbit

    Returns
    -------
    list of Invariant
        The lowest sphere's bottom (m) and the least visible sphere's best fraction.

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> [round(i.value, 2) for i in configuration_invariants(world.configurations,
    ...                                                      world.target_position)]
    [1.46, 0.92]
    """
    q = np.asarray(configurations, dtype=float).reshape(-1, 4)
    lowest = float(np.min(_sphere_heights(q)))
    visible = min(visibility._least_visible(row, target(0.0)) for row in q)
    return [Invariant("configurations: lowest sphere above the floor", lowest, FLOOR_MARGIN,
                      True, "m"),
            Invariant("configurations: least visible sphere, best camera", visible, VISIBLE,
                      True)]


def occlusion_invariants(signals, target):
    """Whether the arm, on task 2.1's motion, leaves the target in view of both cameras.

    The target is found by template matching in each image; where the arm covers much of it
    in one camera the match slides off. Over :data:`OCCLUSION_SECONDS` (every 0.25 s) the
    target's disc must show :data:`TARGET_VISIBLE` of itself in each camera (ray-cast as in
    :func:`configuration_invariants`).

    Parameters
    ----------
    signals : ivrkit.world.JointSignals
    target : ivrkit.world.Orbit

    Returns
    -------
    list of Invariant

    >>> from ivrkit.world import World
    >>> world = World.original()
    >>> round(occlusion_invariants(world.sinusoidal_joints, world.target_position)[0].value, 2)
    0.59
    """
    t = np.arange(0.0, OCCLUSION_SECONDS + 1e-9, 0.25)
    q, p = signals(t), target(t)
    worst = 1.0
    for k in np.flatnonzero(visibility._maybe_covered(q, p)):  # ray-cast where outlines meet
        centres, radii = visibility._arm_balls(q[k], p[k])
        worst = min(worst, *(visibility._visible_fraction(camera.position, len(radii) - 1,
                                                          centres, radii)
                             for camera in _CAMERAS))
    return [Invariant("target: least visible in either camera, task 2.1's motion", worst,
                      TARGET_VISIBLE, True)]


def hiding_invariants(signals):
    """Whether, on task 2.1's motion, a sphere hides behind another sphere or a link.

    Over :data:`OCCLUSION_SECONDS` (every 0.25 s), the least any of the blue, green and red
    spheres shows of its disc in one camera (ray-cast against the arm's spheres and links,
    :func:`ivrkit.world.visibility.hidden_fraction`) must be at most :data:`HIDDEN`: at some
    moment the vision pipeline must cope with a sphere it can barely see.

    Parameters
    ----------
    signals : ivrkit.world.JointSignals

    Returns
    -------
    list of Invariant

    >>> from ivrkit.world import World
    >>> hiding_invariants(World.original().sinusoidal_joints)[0].holds   # at 29.5 s, 11 % shows
    True
    """
    t = np.arange(0.0, OCCLUSION_SECONDS + 1e-9, 0.25)
    least = float(np.min(visibility.hidden_fraction(signals(t))))
    return [Invariant("sinusoidal_joints: a sphere mostly hidden in one camera", least, HIDDEN,
                      False)]


def world_invariants(world):
    """Every invariant of a world, named, with its value, bound and margin.

    Parameters
    ----------
    world : ivrkit.World

    Returns
    -------
    list of Invariant
        Those of :func:`signal_invariants` (both signals), :func:`hiding_invariants`,
        :func:`path_invariants`, :func:`start_invariants`, :func:`occlusion_invariants`,
        :func:`avoidance_invariants`, :func:`configuration_invariants` and
        :func:`light_invariants`. The report's world breaks six: its target starts on the x–z
        plane, its arm dips under the base disc's plane, covers 41 % of the target in one
        camera at a time, and its box never comes near the arm.

    >>> from ivrkit.world import World
    >>> [i.name for i in world_invariants(World.original()) if not i.holds]  # doctest: +NORMALIZE_WHITESPACE
    ['sinusoidal_joints: lowest sphere above the floor',
     'joint1_moving: lowest sphere above the floor',
     "target: starts off the x-z plane (the elbow's first bend)",
     "target: least visible in either camera, task 2.1's motion",
     "box: links 2/3's closest approach, no avoidance (predicted)",
     'box: closest approach added by the null space (predicted)']
    """
    return (signal_invariants(world.sinusoidal_joints, "sinusoidal_joints")
            + signal_invariants(world.joint1_moving, "joint1_moving")
            + hiding_invariants(world.sinusoidal_joints)
            + path_invariants(world.target_position, world.box_position)
            + start_invariants(world.target_position)
            + occlusion_invariants(world.sinusoidal_joints, world.target_position)
            + avoidance_invariants(world.target_position, world.box_position)
            + configuration_invariants(world.configurations, world.target_position)
            + light_invariants(world.ambient_light))
