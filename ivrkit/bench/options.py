"""The benchmark's sections for the original's options 4.1 and 4.3, judged against ground truth.

- :func:`measure_joint1` — option 4.1, joint 1 moving: q1..q4 by
  :func:`ivrkit.vision.estimate_motion` from the coloured spheres;
- :func:`measure_black` — option 4.3, black joints: q2..q4 by
  :func:`ivrkit.vision.joint_angles` from :func:`ivrkit.vision.locate_black_spheres`.

Each runs two motions from a known start under both lightings: the notebook's (task 2.1's
sinusoids, with q1 = π sin(πt/15) for option 4.1) and a seeded random one of other amplitudes and
periods (:func:`ivrkit.trajectories.random_sinusoids`). Rows give every joint's RMSE and worst
error next to the original's bar (every joint within 0.15 rad; the kit asks an RMSE of at most
0.03 rad), then the milliseconds per frame of the pipeline (both 800 px images in, angles out).
A run that raises gives rows with ``value=None`` and a note, never a crash.

The two lightings give the same numbers, and that is a result, not a slip: both pipelines sort
pixels by hue (coloured) or as dark and unsaturated (black), and over the whole sweep of the
ambient light, 0.1 to 0.7, not one pixel changes class (the thresholds of
:mod:`ivrkit.vision.colours` are set so), so the same spheres are found.

>>> section = measure_black(seconds=0.2, rate=5.0, motions=("task 2.1",),
...                         lightings=("fixed",))
>>> [row.name for row in section.rows][:2]
['task 2.1, fixed light: joint 2 RMSE', 'task 2.1, fixed light: joint 2 max error']
"""

import time

import numpy as np

from ivrkit import trajectories
from ivrkit.bench.results import Row, Section
from ivrkit.recorder import record_motion
from ivrkit.sim import Sim

#: The original's bar on every joint at every frame, and the kit's on each joint's RMSE, rad.
MAX_ERROR_LIMIT = 0.15
RMSE_LIMIT = 0.03

#: The seeds of the random motions (:func:`ivrkit.trajectories.random_sinusoids`).
SEEDS = {"joint1": 7, "black": 8}

_REPORT = "the original: every joint < 0.15 rad"


def _motions(option):
    """The motions of an option, by name: callables t -> (4,) radians, each starting at q = 0."""
    seed = SEEDS[option]
    if option == "joint1":
        return {"task 2.1 + joint 1": trajectories.joint1_moving,
                f"random, seed {seed}": trajectories.random_sinusoids(seed)}
    return {"task 2.1": trajectories.sinusoidal_joints,
            f"random, seed {seed}": trajectories.random_sinusoids(seed, joint1=False)}


def _row_specs(motions, lightings, joints, stages):
    specs = []
    for motion in motions:
        for lighting in lightings:
            for j in joints:
                label = f"{motion}, {lighting} light: joint {j}"
                specs += [(f"{label} RMSE", "rad", "", RMSE_LIMIT),
                          (f"{label} max error", "rad", _REPORT, MAX_ERROR_LIMIT)]
    specs += [(f"ms per frame: {stage}", "ms", "", None) for stage in stages]
    return specs


def measure_joint1(*, seconds=30.0, rate=10.0, image_size=800, motions=None,
                   lightings=("fixed", "varying"), progress=False):
    """Option 4.1: q1..q4 over motions with joint 1 moving, against the simulator's truth.

    Each tick locates the coloured spheres (:func:`ivrkit.vision.locate_spheres`); then
    :func:`ivrkit.vision.estimate_motion` runs over the recording from the known start q = 0
    (it uses only past ticks, so this is what a live loop gets).

    Parameters
    ----------
    seconds : float
        Length of each motion, simulated seconds.
    rate : float, Hz
        Frames per simulated second.
    image_size : int, pixels
    motions : sequence of str, optional
        Names among ``"task 2.1 + joint 1"`` and ``"random, seed 7"``; both by default.
    lightings : sequence of {"fixed", "varying"}
    progress : bool

    Returns
    -------
    Section
        Per motion and lighting, each joint's RMSE and worst error (rad); then ms per frame
        of locating the spheres, of the estimate, and of both.
    """
    from ivrkit import vision

    def pipeline(located, start):
        began = time.perf_counter()
        estimates = vision.estimate_motion(located, start=start)
        return estimates, (time.perf_counter() - began) * 1000 / max(len(located), 1)

    return _measure("joint1", lambda: vision.locate_spheres, pipeline, joints=(1, 2, 3, 4),
                    stages=("locate_spheres, both images", "estimate_motion, q1..q4",
                            "the whole pipeline"),
                    seconds=seconds, rate=rate, image_size=image_size, motions=motions,
                    lightings=lightings, progress=progress,
                    title="Option 4.1: joint 1 moving, q1..q4 from the coloured spheres")


def measure_black(*, seconds=30.0, rate=10.0, image_size=800, motions=None,
                  lightings=("fixed", "varying"), progress=False):
    """Option 4.3: q2..q4 of the black robot over motions of joints 2–4, against the truth.

    Each tick locates the black spheres without colour
    (:func:`ivrkit.vision.locate_black_spheres`, given the last tick's) and fits the angles
    (:func:`ivrkit.vision.joint_angles`, given the last tick's), from the known start q = 0.

    Parameters
    ----------
    seconds : float
        Length of each motion, simulated seconds.
    rate : float, Hz
        Frames per simulated second.
    image_size : int, pixels
    motions : sequence of str, optional
        Names among ``"task 2.1"`` and ``"random, seed 8"``; both by default.
    lightings : sequence of {"fixed", "varying"}
    progress : bool

    Returns
    -------
    Section
        Per motion and lighting, each joint's RMSE and worst error (rad); then ms per frame
        of locating the spheres, of the angles, and of both.
    """
    from ivrkit import vision

    def new_locator():
        last = {}

        def locate(images, cameras):
            last["spheres"] = vision.locate_black_spheres(images, cameras,
                                                          previous=last.get("spheres"))
            return last["spheres"]
        return locate

    def pipeline(located, start):
        began = time.perf_counter()
        angles, estimates = start[1:], []
        for spheres in located:
            angles = vision.joint_angles(spheres, previous=angles)
            estimates.append(np.r_[0.0, angles])
        return np.array(estimates), (time.perf_counter() - began) * 1000 / max(len(located), 1)

    return _measure("black", new_locator, pipeline, joints=(2, 3, 4),
                    stages=("locate_black_spheres, both images", "joint_angles, q2..q4",
                            "the whole pipeline"),
                    seconds=seconds, rate=rate, image_size=image_size, motions=motions,
                    lightings=lightings, progress=progress, robot="black",
                    title="Option 4.3: black joints, q2..q4 without colour")


def _measure(option, new_locator, pipeline, *, joints, stages, seconds, rate, image_size,
             motions, lightings, progress, title, robot="coloured"):
    """Record each motion under each light, locating spheres every frame; score the angles.

    ``new_locator()`` gives each run its own ``locate(images, cameras) -> spheres``;
    ``pipeline(spheres per frame, start)`` gives the ``(n, 4)`` estimates and its ms per frame.
    """
    available = _motions(option)
    chosen = list(available) if motions is None else list(motions)
    key = {"joint1": "joint1_moving", "black": "black_joints"}[option]
    title = (f"{title} ({seconds:g} s per motion at {rate:g} Hz, {image_size} px, "
             f"from the known start q = 0)")
    specs = _row_specs(chosen, lightings, joints, stages)
    unknown = [name for name in chosen if name not in available]
    if unknown:
        raise ValueError(f"motions must be among {tuple(available)!r}, got {unknown!r}")
    rows, locate_ms, fit_ms, series = [], [], [], {}
    for name in chosen:
        for lighting in lightings:
            timings, locate = [], new_locator()

            def observe(images, cameras):
                began = time.perf_counter()
                located = locate(images, cameras)
                timings.append((time.perf_counter() - began) * 1000)
                return {f"sphere_{c}": p for c, p in located.items()}

            with Sim(image_size=image_size, lighting=lighting, robot=robot) as sim:
                recording = record_motion(sim, seconds, rate=rate, joints=available[name],
                                          observe=observe, progress=progress)
            located = [{c: _none_if_nan(recording.observed[f"sphere_{c}"][k])
                        for c in recording.spheres} for k in range(len(recording.t))]
            estimates, ms = pipeline(located, np.zeros(4))
            error = estimates - recording.joints
            rows += _error_rows(name, lighting, joints, error, recording.t)
            locate_ms += timings
            fit_ms.append(ms)
            series[f"{name}, {lighting}"] = {"t": recording.t, "error": error}
    per_frame = (float(np.median(locate_ms)), float(np.mean(fit_ms)))
    notes = (f"median of {len(locate_ms)} frames", "mean over the runs",
             "the two above; rendering not included")
    for (name, unit, report, limit), value, note in zip(
            specs[-3:], (*per_frame, sum(per_frame)), notes):
        rows.append(Row(name, value, unit, report=report, limit=limit, note=note))
    return Section(key, title, rows, series=series)


def _error_rows(motion, lighting, joints, error, t):
    rows = []
    for j in joints:
        e = error[:, j - 1]
        worst = int(np.argmax(np.abs(e)))
        label = f"{motion}, {lighting} light: joint {j}"
        rows += [Row(f"{label} RMSE", float(np.sqrt(np.mean(e ** 2))), "rad", limit=RMSE_LIMIT,
                     note="estimate − measured joint angle"),
                 Row(f"{label} max error", float(np.abs(e[worst])), "rad", report=_REPORT,
                     limit=MAX_ERROR_LIMIT, note=f"at t = {t[worst]:.1f} s")]
    return rows


def _none_if_nan(value):
    value = np.asarray(value, float)
    return None if not np.all(np.isfinite(value)) else value
