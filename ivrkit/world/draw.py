"""The ranges a student's world is drawn from, and the drawing, redrawn until the invariants hold.

Every draw takes numbers from one ``numpy.random.Generator`` (seeded by
:meth:`ivrkit.World.for_student` from a SHA-256 of the course and the student's id), part by
part, and a part that breaks an invariant of :mod:`ivrkit.world.invariants` is drawn again from
the same generator, so the same seed always ends at the same world (a part that fails
:data:`MAX_DRAWS` times raises a RuntimeError: a bug in the ranges, never met in practice). The
ranges keep the assignment's character (the report's world is inside or at the edge of each):

- :data:`JOINT_AMPLITUDES`, :data:`PERIODS`: joints 2 and 4 swing 60–100 % of their ±π/2
  limits, joint 3 :data:`JOINT3_AMPLITUDES` (97.5–100 %: it passes within 0.05 rad of ±π/2,
  the singularity notebook 03 is about), with periods of 12–40 s (so both extremes fall in the
  first 30 s), starting at q = 0 (phases 0, the known start of option 4.1); option 4.1's joint
  1 swings :data:`JOINT1_AMPLITUDES` (99–100 % of ±π: it passes within 0.05 rad of ±π), and
  task 2.1's motion must hide a sphere behind another in one camera at some moment;
- :data:`TARGET_CENTRE`, :data:`TARGET_RADII`, :data:`TARGET_PERIODS`: the target circles a
  centre about 4 m above the shoulder on a tilted ellipse of 2–3 m, in 20–40 s: mostly
  reachable, dipping into the workspace's hollow for part of its period, like the original;
- the box is placed where it matters (:func:`draw_box`): on a path that rides alongside link 2
  or 3 for a while as the arm follows the target, so that without avoidance the link passes
  close, and the null-space term (which swings the elbow about the shoulder–end-effector
  axis) can give way;
- :data:`LIGHT_MEANS`, :data:`LIGHT_PERIODS`: the ambient light sweeps ±0.2–0.35 about
  0.3–0.5 every 6–20 s (the original: 0.1–0.7 every 10 s);
- the ten configurations: six with joint 1 in ±1.2 rad and joints 2–4 at 0.3–1.2 rad of
  either sign, four with joint 1 at π/2, π, −π/2 and −π and joint 2 near its limit, as in the
  report.

>>> rng = np.random.default_rng(0)
>>> signals = draw_signals(rng)
>>> signals.amplitudes[0], min(signals.periods[1:]) >= 12.0
(0.0, True)
"""

import math

import numpy as np

from ivrkit import geometry
from ivrkit.clearance import BOX_HALF_SIZE
from ivrkit.world import arm, invariants
from ivrkit.world.parts import JointSignals, LightSweep, Orbit
from ivrkit.world.predict import kinematic_follow

#: Joints 2 and 4's amplitudes as fractions of their limit π/2; joint 3's (near its limit:
#: within :data:`ivrkit.world.invariants.PASS_WITHIN` of it); option 4.1's joint 1's of π.
JOINT_AMPLITUDES = (0.6, 1.0)
JOINT3_AMPLITUDES = (0.975, 1.0)
JOINT1_AMPLITUDES = (0.99, 1.0)
#: Joint periods, s.
PERIODS = invariants.PERIODS
#: The target's path: centre (x, y, z ranges, m), semi-axes (m), vertical tilt (m), period (s).
TARGET_CENTRE = ((-1.0, 1.0), (-1.0, 1.0), (6.0, 7.0))
TARGET_RADII = (2.0, 3.0)
TARGET_TILT = (-1.2, 1.2)
TARGET_PERIODS = (20.0, 40.0)
#: When the box meets the arm (s), how far along links 2/3 (0 the shoulder, 1 the elbow,
#: 2 the end effector), the gap between link and box surfaces there (m; below 0 the link
#: would pass through the box, so that the real arm, which lags the perfect one and takes
#: another self-motion, still comes within 0.3 m) and the box path's other semi-axis (m).
BOX_MEETING = (7.0, 14.0)
BOX_ALONG = (0.5, 1.4)
BOX_GAP = (-0.15, 0.05)
BOX_RADII = (0.3, 1.2)
#: The light's mean, amplitude (at most what keeps it in the invariants' range) and period (s).
LIGHT_MEANS = (0.3, 0.5)
LIGHT_AMPLITUDES = (0.2, 0.35)
LIGHT_PERIODS = invariants.LIGHT_PERIODS
#: Targets drawn for one set of joint signals before the signals are drawn again.
TARGET_DRAWS = 40
#: Decimals every drawn number is rounded to (1 µm, 1 µrad, 1 µs): last-bit differences between
#: machines' floating point (the box's place comes out of a simulated arm) never reach the key.
DIGITS = 6
#: Give up after this many draws of one part (a bug, not bad luck: parts pass within a few).
MAX_DRAWS = 200

_HALF_PI = math.pi / 2


def draw_signals(rng):
    """Task 2.1's joint signals: joint 1 at 0, joints 2–4 on sinusoids from q = 0.

    Parameters
    ----------
    rng : numpy.random.Generator

    Returns
    -------
    JointSignals
        Redrawn until :func:`ivrkit.world.invariants.signal_invariants` and
        :func:`ivrkit.world.invariants.hiding_invariants` hold.

    >>> draw_signals(np.random.default_rng(1)).phases
    (0.0, 0.0, 0.0, 0.0)
    """
    def check(signals):
        found = invariants.signal_invariants(signals, "sinusoidal_joints")
        return found + invariants.hiding_invariants(signals) if all(i.holds for i in found) else (
            found)
    return _until(rng, _signals, check)


def _signals(rng):
    fractions = rng.uniform(*JOINT_AMPLITUDES, 3)
    fractions[1] = rng.uniform(*JOINT3_AMPLITUDES)
    amplitudes = _HALF_PI * fractions * rng.choice([-1.0, 1.0], 3)
    return JointSignals(_angles((0.0, *amplitudes)), _round((1.0, *rng.uniform(*PERIODS, 3))))


def draw_joint1(rng, signals):
    """Option 4.1's signals: ``signals`` with joint 1 swinging most of ±π.

    >>> signals = draw_signals(np.random.default_rng(1))
    >>> draw_joint1(np.random.default_rng(1), signals).amplitudes[0] != 0
    True
    """
    def draw(rng):
        amplitude = math.pi * rng.uniform(*JOINT1_AMPLITUDES) * rng.choice([-1.0, 1.0])
        return JointSignals(_angles((amplitude, *signals.amplitudes[1:])),
                            _round((rng.uniform(*PERIODS), *signals.periods[1:])))
    return _until(rng, draw, lambda s: invariants.signal_invariants(s, "joint1_moving"))


def draw_target(rng, signals=None):
    """The target's path: a tilted ellipse about 4 m above the shoulder.

    Parameters
    ----------
    rng : numpy.random.Generator
    signals : JointSignals, optional
        Task 2.1's motion, if the arm on it must leave the target in view
        (:func:`ivrkit.world.invariants.occlusion_invariants`).

    Returns
    -------
    Orbit or None
        Redrawn until the target's own path invariants hold (in the images, off the floor and
        the base, out of reach for 5–50 % of its period, starting 0.5 m off the x–z plane) and, given ``signals``, it stays in
        view; None if :data:`TARGET_DRAWS` draws fail (the arm's motion covers every place
        tried: the caller draws new signals).

    >>> bool(draw_target(np.random.default_rng(2)).period >= 20.0)
    True
    """
    def check(orbit):
        found = [i for i in invariants.path_invariants(orbit, orbit)
                 if i.name.startswith("target:")] + invariants.start_invariants(orbit)
        if signals is not None and all(i.holds for i in found):
            found += invariants.occlusion_invariants(signals, orbit)
        return found
    return _until(rng, _target, check, tries=TARGET_DRAWS)


def _target(rng):
    centre = [rng.uniform(*span) for span in TARGET_CENTRE]
    radii = np.sort(rng.uniform(*TARGET_RADII, 2))[::-1]
    azimuth = rng.uniform(0, 2 * math.pi)
    cosine = radii[0] * np.array([math.cos(azimuth), math.sin(azimuth), 0.0])
    sine = radii[1] * np.array([-math.sin(azimuth), math.cos(azimuth), 0.0])
    sine[2] = rng.uniform(*TARGET_TILT)
    return _orbit(centre, cosine, sine, rng.uniform(*TARGET_PERIODS), rng.uniform(0, 2 * math.pi))


def draw_box(rng, target):
    """The box's path, placed where links 2 and 3 pass while the arm follows ``target``.

    The arm's motion without avoidance does not depend on the box, so it is predicted once
    (:func:`ivrkit.world.predict.kinematic_follow`). Each draw then picks a time ``t*`` and a
    point on link 2 or 3 near the elbow, and puts the box there, a small gap off the link on
    the side the null space moves it: along :math:`a \\times (p - s)`, the point's velocity
    when the arm turns about the axis :math:`a` from the shoulder :math:`s` to the end
    effector (the one motion that leaves the end effector still). The box's orbit has the
    target's period and passes through that place at ``t*`` with the point's velocity, so the
    two move together for a while. A draw is kept if every path invariant and the predicted
    avoidance invariants hold.

    Parameters
    ----------
    rng : numpy.random.Generator
    target : Orbit

    Returns
    -------
    Orbit or None
        None if no draw passed (the caller draws another target).

    >>> target = draw_target(np.random.default_rng(5))
    >>> box = draw_box(np.random.default_rng(5), target)
    >>> box.period == target.period
    True
    """
    plain = kinematic_follow(target, target, seconds=invariants.APPROACH_WINDOW[1])
    for _ in range(MAX_DRAWS // 10):
        box = _box(rng, target, plain)
        if box is None:
            continue
        found = invariants.path_invariants(target, box)
        if all(i.holds for i in found) and all(
                i.holds for i in invariants.avoidance_invariants(target, box, plain=plain)):
            return box
    return None


def _box(rng, target, plain):
    tick = int(np.searchsorted(plain.t, rng.uniform(*BOX_MEETING)))
    along = rng.uniform(*BOX_ALONG)
    side = rng.choice([-1.0, 1.0])
    gap, other = rng.uniform(*BOX_GAP), rng.uniform(*BOX_RADII)
    theta, spin = rng.uniform(0, 2 * math.pi), rng.uniform(0, 2 * math.pi)
    point, velocity, radius = _link_point(plain.q, tick, along, plain.t[1] - plain.t[0])
    spheres = arm.sphere_positions(plain.q[tick])
    axis = spheres["red"] - spheres["blue"]
    swing = np.cross(axis / np.linalg.norm(axis), point - spheres["blue"])
    if np.linalg.norm(swing) < 0.3:  # the arm is nearly straight: the null space cannot help
        return None
    direction = side * swing / np.linalg.norm(swing)
    centre = point + direction * (radius + np.abs(direction) @ BOX_HALF_SIZE + gap)
    b = velocity * target.period / (2 * math.pi)
    normal = np.cross(b, [math.cos(spin), math.sin(spin), 0.3])
    if np.linalg.norm(normal) < 1e-9:
        return None
    a = other * normal / np.linalg.norm(normal)
    phase = theta - 2 * math.pi * plain.t[tick] / target.period
    cosine, sine = a * math.cos(theta) - b * math.sin(theta), a * math.sin(theta) + b * math.cos(
        theta)
    return _orbit(centre - a, cosine, sine, target.period, phase % (2 * math.pi))


def _link_point(q, tick, along, dt):
    """Position (3,) and velocity (3,) of the point ``along`` links 2–3, and its link's radius."""
    def at(k):
        spheres = arm.sphere_positions(q[k])
        if along <= 1:
            return spheres["blue"] + along * (spheres["green"] - spheres["blue"])
        return spheres["green"] + (along - 1) * (spheres["red"] - spheres["green"])
    before, after = max(tick - 1, 0), min(tick + 1, len(q) - 1)
    velocity = (at(after) - at(before)) / (dt * max(after - before, 1))
    return at(tick), velocity, geometry.LINK_RADII[1 if along <= 1 else 2]


def draw_light(rng):
    """The ``"varying"`` light's sweep.

    >>> sweep = draw_light(np.random.default_rng(3))
    >>> bool(0.05 <= sweep.low and sweep.high <= 0.8)
    True
    """
    def draw(rng):
        mean = rng.uniform(*LIGHT_MEANS)
        # 0.01 inside the range, so that rounding never puts the sweep on its edge.
        amplitude = min(rng.uniform(*LIGHT_AMPLITUDES), mean - invariants.LIGHT_RANGE[0] - 0.01,
                        invariants.LIGHT_RANGE[1] - mean - 0.01)
        return LightSweep(*_round((mean, amplitude, rng.uniform(*LIGHT_PERIODS),
                                   rng.uniform(0, 2 * math.pi))))
    return _until(rng, draw, invariants.light_invariants)


def draw_configurations(rng, target):
    """Ten configurations for notebook 05's table: six general, four turned as in the report.

    Parameters
    ----------
    rng : numpy.random.Generator
    target : Orbit
        The target's path (its position at t = 0 may hide a sphere).

    Returns
    -------
    tuple of 10 (4,) tuples, radians
        Each redrawn until it keeps every sphere above the floor and visible enough
        (:func:`ivrkit.world.invariants.configuration_invariants`).

    >>> rows = draw_configurations(np.random.default_rng(4), draw_target(np.random.default_rng(4)))
    >>> len(rows), sorted(abs(round(q[0], 4)) for q in rows[6:])
    (10, [1.5708, 1.5708, 3.1416, 3.1416])
    """
    turns = (_HALF_PI, math.pi, -_HALF_PI, -math.pi)

    def general(rng):
        rest = rng.uniform(0.3, 1.2, 3) * rng.choice([-1.0, 1.0], 3)
        return (rng.uniform(-1.2, 1.2), *rest)

    def turned(turn):
        def draw(rng):
            near_limit = _HALF_PI * rng.uniform(0.8, 1.0) * rng.choice([-1.0, 1.0])
            return (turn, near_limit, *(rng.uniform(0.05, 1.0, 2) * rng.choice([-1.0, 1.0], 2)))
        return draw

    def check(q):
        return invariants.configuration_invariants([q], target)
    rows = [_until(rng, general, check) for _ in range(6)]
    rows += [_until(rng, turned(turn), check) for turn in turns]
    return tuple(_angles(q) for q in rows)


def _round(values):
    """``values`` rounded to :data:`DIGITS` decimals, as a tuple of floats."""
    return tuple(round(float(v), DIGITS) for v in np.reshape(values, -1))


def _angles(q):
    """Joint angles rounded like :func:`_round`, but onto the limits where rounding passes them
    (the report's exact ±π and ±π/2 stay exact)."""
    limits = geometry.JOINT_LIMITS
    return tuple(float(np.clip(r, low, high)) if not float(a) in (low, high) else float(a)
                 for r, a, (low, high) in zip(_round(q), q, limits))


def _orbit(centre, cosine, sine, period, phase):
    return Orbit(_round(centre), _round(cosine), _round(sine), *_round((period, phase)))


def _until(rng, draw, check, tries=None):
    """The first draw that passes ``check``; None after ``tries`` (if given) failures."""
    for _ in range(tries or MAX_DRAWS):
        value = draw(rng)
        if all(i.holds for i in check(value)):
            return value
    if tries is not None:
        return None
    raise RuntimeError(f"no draw of {draw.__name__} passed its invariants in {MAX_DRAWS} tries")
