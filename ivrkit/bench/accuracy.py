"""The benchmark's accuracy measurements, all judged against the simulator's ground truth.

- :func:`measure_vision`: spheres, joint angles and target over the sinusoidal motion;
- :func:`measure_sizes`: the same at 400 px next to 800 px (the vision scales its pixel sizes
  and templates with the image);
- :func:`measure_fk_table`: the report's figure 5, vision against forward kinematics;
- :func:`measure_control`: closed-loop tracking and box clearance, with and without null space.

Each returns a :class:`~ivrkit.bench.results.Section` whose rows stand next to the student
report's figures and the course's requirement (joint errors below 0.15 rad). A stage that raises
stops the measurement: the benchmark reports what the kit does, never a table with holes.

>>> section = measure_fk_table(configurations=[(0.0, 0.0, 0.0, 0.0)])
>>> section.rows[0].name
'q = (0, 0, 0, 0)'
"""

import math
import time

import numpy as np

from ivrkit import geometry, kinematics, recorder, vision
from ivrkit.bench.results import Row, Section
from ivrkit.control import follow_target
from ivrkit.sim import Sim
from ivrkit.workspace import workspace_distance

#: The course's requirement on joint-angle errors, radians.
JOINT_ERROR_LIMIT = 0.15

_PI = math.pi
#: The report's figure 5: joint configuration -> its vision-vs-FK distance, m.
REPORT_FK_TABLE = {
    (0.5, -0.5, 0.5, -0.5): 0.56, (-0.5, 0.5, -0.5, 0.5): 0.58, (0.5, 0.5, 0.5, 0.5): 0.57,
    (-0.5, -0.5, -0.5, -0.5): 0.54, (1.0, 0.5, -1.0, 0.5): 0.64, (0.5, 1.0, -1.0, 0.5): 0.69,
    (_PI / 2, _PI / 2, 0.1, 0.1): 0.65, (_PI, _PI / 2, 0.1, 0.1): 0.71,
    (-_PI / 2, _PI / 2, 1.0, 0.5): 0.73, (-_PI, _PI / 2, 0.1, 0.1): 0.71,
}

_REPORT_RED = "vs FK: 0.54–0.73 m (fig. 5)"
VISION_ROWS = (
    ("sphere 3-D error, median", "m", "", None),
    ("sphere 3-D error, p95", "m", "", None),
    ("red sphere (end effector) 3-D error, median", "m", _REPORT_RED, None),
    ("red sphere (end effector) 3-D error, p95", "m", _REPORT_RED, None),
    ("spheres not located", "%", "", None),
    *((f"joint {j} {kind}", "rad", f"fig. {j - 1} (plot only)", JOINT_ERROR_LIMIT)
      for j in (2, 3, 4) for kind in ("RMSE", "max error")),
    ("ticks without joint estimates", "%", "", None),
    ("target RMSE x", "m", "fig. 4: x 'very accurate'", None),
    ("target RMSE y", "m", "fig. 4: y 'very accurate'", None),
    ("target RMSE z", "m", "fig. 4: z 'frequently not quite correct'", None),
    ("target not located", "%", "", None),
)

CONTROL_ROWS = (
    ("tracking error ‖x_e − p‖, RMS", "m", "figs. 6–8 (plots only)", None),
    ("tracking error ‖x_e − p‖, max", "m", "", None),
    ("unreachable-workspace floor w(p), RMS", "m", "", None),
    ("unreachable-workspace floor w(p), max", "m", "", None),
    ("tracking error above the floor, RMS", "m", "", None),
    ("tracking error above the floor, RMS, with null space", "m", "figs. 9–11 (plots only)",
     None),
    ("box clearance, min, without null space", "m", "", None),
    ("box clearance, min, with null space", "m", "figs. 9–11 (plots only)", None),
    ("box clearance, median, without null space", "m", "", None),
    ("box clearance, median, with null space", "m", "", None),
)


def vision_estimates(images, cameras, previous=None):
    """One tick of vision (:func:`ivrkit.vision.observe`) as the values the benchmark records.

    Parameters
    ----------
    images : pair of (H, W, 3) uint8
    cameras : pair of ivrkit.Camera
    previous : (3,) float, radians, optional
        The previous tick's joint estimate (it stands in for what hidden spheres cannot tell).

    Returns
    -------
    dict
        ``"sphere_<colour>"`` -> (3,) or None, ``"joints"`` -> (3,), ``"target"`` -> (3,) or
        None.

    >>> with Sim(image_size=800) as sim:
    ...     estimates = vision_estimates(sim.render(), sim.cameras)
    >>> sorted(estimates)
    ['joints', 'sphere_blue', 'sphere_green', 'sphere_red', 'sphere_yellow', 'target']
    >>> estimates["joints"].round(2) + 0.0
    array([0., 0., 0.])
    """
    seen = vision.observe(images, cameras, previous=previous)
    estimates = {f"sphere_{colour}": seen.spheres.get(colour) for colour in geometry.SPHERE_COLOURS}
    estimates.update(joints=seen.joints, target=seen.target)
    return estimates


def measure_vision(*, seconds=30.0, rate=10.0, image_size=800, lighting="fixed",
                   progress=False):
    """Run the vision pipeline over the sinusoidal motion and compare it with the truth.

    Parameters
    ----------
    seconds : float
        Length of the motion, simulated seconds (the course asks for at least 30).
    rate : float, Hz
        Vision ticks per simulated second (the joints are commanded once per tick).
    image_size : int, pixels
    lighting : {"fixed", "varying"}
    progress : bool

    Returns
    -------
    Section
        Rows :data:`VISION_ROWS`; ``series`` holds ``t`` (n,) and ``joint_error`` (n, 3),
        estimate minus truth for joints 2–4 (NaN where there was no estimate).

    >>> [row.name for row in measure_vision(seconds=0.1).rows][:2]
    ['sphere 3-D error, median', 'sphere 3-D error, p95']
    """
    title = (f"Vision ({lighting} lighting, {seconds:g} s of the sinusoidal motion, "
             f"{max(1, round(seconds * rate))} ticks, {image_size} px)")
    key = "vision" if lighting == "fixed" else f"vision_{lighting}"
    previous = [None]

    def observe(images, cameras):
        estimates = vision_estimates(images, cameras, previous[0])
        previous[0] = estimates["joints"]
        return estimates

    with Sim(image_size=image_size, lighting=lighting) as sim:
        recording = recorder.record_motion(sim, seconds, rate=rate, observe=observe,
                                           progress=progress)
    return _vision_section(key, title, recording)


def _vision_section(key, title, recording):
    observed, n = recording.observed, len(recording.t)
    sphere_errors = np.concatenate([
        np.linalg.norm(_vectors(observed[f"sphere_{c}"], n) - recording.spheres[c], axis=1)
        for c in geometry.SPHERE_COLOURS])
    located = np.isfinite(sphere_errors)
    red = sphere_errors[-n:][located[-n:]]
    joint_error = _vectors(observed["joints"], n) - recording.joints[:, 1:]
    estimated = np.all(np.isfinite(joint_error), axis=1)
    target_error = _vectors(observed["target"], n) - recording.target
    target_seen = np.all(np.isfinite(target_error), axis=1)
    values = [_percentile(sphere_errors[located], 50), _percentile(sphere_errors[located], 95),
              _percentile(red, 50), _percentile(red, 95), 100 * (1 - located.mean())]
    for j in range(3):
        errors = joint_error[estimated, j]
        values += [_rms(errors), float(np.max(np.abs(errors))) if errors.size else None]
    values.append(100 * (1 - estimated.mean()))
    values += [_rms(target_error[target_seen, axis]) for axis in range(3)]
    values.append(100 * (1 - target_seen.mean()))
    notes = {0: "all four spheres, where located", 2: "where located",
             5: "estimate − measured joint angle"}
    rows = [Row(name, value, unit, report=report, limit=limit, note=notes.get(i, ""))
            for i, ((name, unit, report, limit), value) in enumerate(zip(VISION_ROWS, values))]
    return Section(key, title, rows, series={"t": recording.t, "joint_error": joint_error})


#: The measures :func:`measure_sizes` reports, each once per image size: (name, unit, limit).
SIZE_MEASURES = (
    ("sphere 3-D error, median", "m", None),
    ("sphere 3-D error, p95", "m", None),
    *((f"joint {j} {kind}", "rad", JOINT_ERROR_LIMIT) for j in (2, 3, 4)
      for kind in ("RMSE", "max error")),
    *((f"target RMSE {axis}", "m", None) for axis in "xyz"),
    ("target not located", "%", None),
    ("box taken for the target", "%", None),
    ("vision per tick, median", "ms", None),
)


def measure_sizes(*, sizes=(400, 800), seconds=30.0, rate=10.0, lightings=("fixed", "varying"),
                  progress=False):
    """Vision's accuracy at several image sizes, side by side, over the sinusoidal motion.

    At each size the motion is recorded under each lighting and vision runs on every tick
    (:func:`vision_estimates`); the ticks of all lightings are pooled per size. The box counts
    as taken for the target in a tick where the located target is nearer the box's true centre
    than the target's.

    Parameters
    ----------
    sizes : sequence of int, pixels
    seconds : float
        Length of each motion, simulated seconds.
    rate : float, Hz
    lightings : sequence of {"fixed", "varying"}
    progress : bool

    Returns
    -------
    Section
        For each of :data:`SIZE_MEASURES`, one row per size (``"<measure>, <size> px"``), the
        sizes next to each other. The vision time is this machine's wall clock for
        :func:`ivrkit.vision.observe` on the tick's two images.

    >>> section = measure_sizes(sizes=(200,), seconds=0.2, lightings=("fixed",))
    >>> [row.name for row in section.rows][:2]
    ['sphere 3-D error, median, 200 px', 'sphere 3-D error, p95, 200 px']
    """
    ticks = max(1, round(seconds * rate))
    title = (f"Vision by image size ({', '.join(map(str, sizes))} px; {seconds:g} s of the "
             f"sinusoidal motion, {ticks} ticks, under {' and '.join(lightings)} lighting)")
    values, taken = {}, {}
    for size in sizes:
        recordings, times = [], []
        for lighting in lightings:
            previous = [None]

            def observe(images, cameras):
                start = time.perf_counter()
                estimates = vision_estimates(images, cameras, previous[0])
                times.append(1000 * (time.perf_counter() - start))
                previous[0] = estimates["joints"]
                return estimates

            with Sim(image_size=size, lighting=lighting) as sim:
                recordings.append(recorder.record_motion(sim, seconds, rate=rate,
                                                         observe=observe, progress=progress))
        values[size], taken[size] = _size_values(recordings)
        values[size].append(_percentile(times, 50))
    notes = {0: "all four spheres, where located", 2: "estimate − measured joint angle",
             12: "ivrkit.vision.observe, both images, this machine"}
    rows = []
    for i, (name, unit, limit) in enumerate(SIZE_MEASURES):
        for size in sizes:
            note = notes.get(i, "") if size == sizes[0] else ""
            if name == "box taken for the target":
                note = (f"{taken[size]} of {ticks * len(lightings)} ticks: the located target "
                        f"nearer the box than the sphere")
            rows.append(Row(f"{name}, {size} px", values[size][i], unit, limit=limit, note=note))
    return Section("vision_sizes", title, rows)


def _size_values(recordings):
    """The values of :data:`SIZE_MEASURES` but the time, over recordings pooled, and the count
    of ticks with the box taken for the target."""
    spheres, joints, target, taken = [], [], [], 0
    for recording in recordings:
        observed, n = recording.observed, len(recording.t)
        spheres.append(np.concatenate([
            np.linalg.norm(_vectors(observed[f"sphere_{c}"], n) - recording.spheres[c], axis=1)
            for c in geometry.SPHERE_COLOURS]))
        joints.append(_vectors(observed["joints"], n) - recording.joints[:, 1:])
        located = _vectors(observed["target"], n)
        target.append(located - recording.target)
        with np.errstate(invalid="ignore"):
            taken += int(np.sum(np.linalg.norm(located - recording.box, axis=1)
                                < np.linalg.norm(located - recording.target, axis=1)))
    spheres, joints, target = (np.concatenate(a) for a in (spheres, joints, target))
    spheres = spheres[np.isfinite(spheres)]
    joints = joints[np.all(np.isfinite(joints), axis=1)]
    seen = np.all(np.isfinite(target), axis=1)
    values = [_percentile(spheres, 50), _percentile(spheres, 95)]
    for j in range(3):
        values += [_rms(joints[:, j]), float(np.max(np.abs(joints[:, j]))) if len(joints) else None]
    values += [_rms(target[seen, axis]) for axis in range(3)]
    return values + [100 * (1 - seen.mean()), 100 * taken / len(seen)], taken


def measure_fk_table(*, configurations=tuple(REPORT_FK_TABLE), image_size=800):
    """The report's figure 5: the end effector by vision and by forward kinematics.

    Each configuration is placed at once (``Sim.set_joints``), both cameras render, and the red
    sphere located by vision is compared with :func:`ivrkit.kinematics.forward_kinematics`.

    Parameters
    ----------
    configurations : sequence of (4,) float, radians
    image_size : int, pixels

    Returns
    -------
    Section
        One row per configuration (vision vs FK distance, m, next to the report's), then the
        smallest and largest distance and the largest FK-vs-truth distance (a check on FK).
    """
    title = f"FK table (report's figure 5; {image_size} px, fixed lighting)"
    names = [_q_name(q) for q in configurations]
    specs = [(name, "m", _report_distance(q), None) for name, q in zip(names, configurations)]
    summary = [("vision vs FK, min", "m", "0.54 m", None), ("vision vs FK, max", "m", "0.73 m", None),
               ("FK vs simulator truth, max", "m", "", None)]
    rows, distances, fk_errors = [], [], []
    with Sim(image_size=image_size) as sim:
        for (name, unit, report, _), q in zip(specs, configurations):
            sim.set_joints(q)
            fk = kinematics.forward_kinematics(q)
            fk_errors.append(float(np.linalg.norm(fk - sim.truth().end_effector)))
            red = vision.locate_spheres(sim.render(), sim.cameras)["red"]
            note = ("red sphere not located" if red is None
                    else f"vision {_vector(red)}, FK {_vector(fk)}")
            distance = None if red is None else float(np.linalg.norm(np.asarray(red) - fk))
            distances.append(distance)
            rows.append(Row(name, distance, unit, report=report, note=note))
    found = [d for d in distances if d is not None]
    extremes = (min(found), max(found)) if found else (None, None)
    for (name, unit, report, _), value in zip(summary, extremes):
        rows.append(Row(name, value, unit, report=report, note="over the located ones"))
    rows.append(Row(summary[2][0], max(fk_errors), "m", note="checks FK against pybullet"))
    return Section("fk", title, rows)


def measure_control(*, seconds=30.0, image_size=800, after=3.0, progress=False):
    """Closed-loop tracking of the orange sphere, and box clearance with and without null space.

    Two runs of :func:`ivrkit.control.follow_target` from the same start, one with the
    null-space term. Tracking statistics cover ``t >= after`` (the arm starts upright, far from
    the target); clearance covers the whole run.

    Parameters
    ----------
    seconds : float
        Simulated seconds per run.
    image_size : int, pixels
    after : float, seconds
    progress : bool

    Returns
    -------
    Section
        Rows :data:`CONTROL_ROWS`; ``series`` holds both runs' ``t``, tracking error, floor and
        clearance.

    >>> [row.name for row in measure_control(seconds=0.2).rows][:1]
    ['tracking error ‖x_e − p‖, RMS']
    """
    title = (f"Control ({seconds:g} s per run, {image_size} px, vision in the loop; "
             f"tracking over t ≥ {after:g} s)")
    runs = {}
    for nullspace in (False, True):
        with Sim(image_size=image_size) as sim:
            runs[nullspace] = follow_target(sim, seconds, nullspace=nullspace, progress=progress)
    plain, avoiding = runs[False], runs[True]
    after = min(after, float(plain.t[-1]))  # a run shorter than `after` keeps its last tick
    late = plain.t >= after - 1e-9
    distance = np.linalg.norm(plain.end_effector - plain.target, axis=1)
    floor = workspace_distance(plain.target)
    after_text = f"t ≥ {after:g} s"
    values_notes = [
        (_rms(distance[late]), after_text),
        (float(np.max(distance[late])), after_text),
        (_rms(floor[late]), "no controller can do better"),
        (float(np.max(floor[late])), "the target leaves the workspace"),
        (plain.rms_tracking_error(after=after), "Run.rms_tracking_error"),
        (avoiding.rms_tracking_error(after=after), "Run.rms_tracking_error"),
        (float(np.min(plain.clearance)), "arm surface to box surface, truth"),
        (float(np.min(avoiding.clearance)), "arm surface to box surface, truth"),
        (_percentile(plain.clearance, 50), ""),
        (_percentile(avoiding.clearance, 50), ""),
    ]
    rows = [Row(name, value, unit, report=report, limit=limit, note=note)
            for (name, unit, report, limit), (value, note) in zip(CONTROL_ROWS, values_notes)]
    series = {"t": plain.t, "distance": distance, "floor": floor,
              "clearance": plain.clearance, "t_nullspace": avoiding.t,
              "clearance_nullspace": avoiding.clearance}
    return Section("control", title, rows, series=series)


def _vectors(series, n):
    """An observed series as ``(n, 3)``: the recorder stacks a series never seen as ``(n,)`` NaN."""
    return np.broadcast_to(series.reshape(n, -1), (n, 3))


def _rms(values):
    return float(np.sqrt(np.mean(np.square(values)))) if len(values) else None


def _percentile(values, q):
    return float(np.percentile(values, q)) if len(values) else None


def _q_name(q):
    names = {_PI: "π", -_PI: "−π", _PI / 2: "π/2", -_PI / 2: "−π/2"}
    return "q = (" + ", ".join(names.get(float(v), f"{float(v):g}") for v in q) + ")"


def _report_distance(q):
    for known, distance in REPORT_FK_TABLE.items():
        if np.allclose(known, q):
            return f"{distance:.2f} m"
    return ""


def _vector(v):
    return "(" + ", ".join(f"{float(x):.2f}" for x in v) + ")"
