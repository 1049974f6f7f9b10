"""The benchmark's speed measurements: renders, vision ticks, and the solution notebooks.

Timings are wall-clock (``time.perf_counter``) and reported as the median of N repeats, with the
best of N kept in the row's details: on a shared machine the median says what a student will
see, the best what the code costs. Comparisons are made inside one run, the sides taking turns
(:data:`TICK_BLOCK` ticks at a time), so that a busy machine slows both alike: ivrkit's *vision
tick* (``step(0.1)`` and ``render()`` of both cameras, drawn at once and, in a second Sim, in
turn), and the whole tick with vision (:func:`ivrkit.vision.look` against ``render()`` then
``observe()``), against two bare pybullet renders of the robot URDF alone, in a client of its
own, posed the same way.

>>> section = measure_render((32,), repeats=1)
>>> [row.name for row in section.rows]
['render, 32 px, per camera']
"""

import os
import re
import time
from pathlib import Path

import numpy as np
import pybullet

from ivrkit import trajectories
from ivrkit.bench.results import Row, Section
from ivrkit.camera import default_cameras
from ivrkit.data import urdf_path
from ivrkit.progress import progress_bar
from ivrkit.sim import Sim
from ivrkit.vision import look, observe

#: The solution notebooks the kit ships, in course order (``solutions/NAME.ipynb``).
NOTEBOOKS = ("01_sinusoidal_motion", "02_reconstruction", "03_angle_estimation",
             "04_target_detection", "05_forward_kinematics", "06_closed_loop_control",
             "07_null_space_control", "08_joint1_moving", "09_black_joints")

#: Issue 16: every solution notebook together, headless on two cores, within three minutes.
NOTEBOOKS_LIMIT = 180.0  # seconds

#: The world issue's requirements on one vision tick at 800 px.
TICK_COST_LIMIT = 1.5     # at most 1.5x two bare pybullet renders
REAL_TIME_LIMIT = 2.0     # at least 2x faster than real time
LOOP_REAL_TIME_LIMIT = 3.0  # issue 16: render and vision together, at least 3x (two cores)

#: Ticks each side runs in a row before the other takes its turn: a control loop's ticks follow
#: one another, and a worker left idle between ticks wakes cold (interleaved tick by tick, the
#: tick at once measured 39 ms against 28 ms in a row on one quiet machine; in turns of 10 the
#: first ticks of each turn still ran cold: median 24-27 ms against 21.4 ms in turns of 30).
TICK_BLOCK = 30


def measure_render(sizes=(200, 400, 800), *, repeats=10, progress=False):
    """Time ``Sim.render()`` at several image sizes.

    Parameters
    ----------
    sizes : sequence of int, pixels
    repeats : int
        Renders of both cameras per size (after one warm-up render).
    progress : bool
        Show a progress bar on stderr.

    Returns
    -------
    Section
        One row per size: milliseconds per render per camera, median of ``repeats``.
    """
    rows = []
    for size in progress_bar(sizes, enabled=progress, description="render sizes"):
        with Sim(image_size=size) as sim:
            sim.set_joints(trajectories.sinusoidal_joints(5.0))
            sim.render()
            times = []
            for _ in range(repeats):
                start = time.perf_counter()
                sim.render()
                times.append((time.perf_counter() - start) * 1000 / 2)
        rows.append(_timing_row(f"render, {size} px, per camera", times,
                                note=f"median of {repeats}"))
    return Section("render", "Speed: rendering (pybullet CPU renderer)", rows)


def measure_tick(*, ticks=30, image_size=800, interval=0.1, progress=False):
    """Time vision ticks, the cameras drawn at once and in turn, against bare pybullet renders.

    Two Sims run the same commands, one with ``parallel_render=True`` (camera 2 drawn in the
    render worker while camera 1 is drawn here), one with ``parallel_render=False``. They take
    turns, :data:`TICK_BLOCK` ticks at a time (as a control loop runs them, one after another),
    and each tick commands the sinusoidal joints, then times: (a) the first Sim's whole vision
    tick, ``step(interval)`` then :func:`ivrkit.vision.look` (both cameras drawn, and each image's
    share of vision done, at once), then its ``render()`` again alone; (b) the second Sim's
    ``step(interval)``, ``render()`` and :func:`ivrkit.vision.observe`, in turn; (c) two bare
    ``getCameraImage`` calls of the robot URDF alone, posed like the simulated arm, in a pybullet
    client of its own, one after the other. The two Sims' images, and what vision makes of them,
    must be the same, bit for bit.

    Parameters
    ----------
    ticks : int
    image_size : int, pixels
    interval : float, seconds
        Simulated time per tick.
    progress : bool

    Returns
    -------
    Section
        Milliseconds per vision tick (both ways), per bare render pair, per vision pipeline run
        (medians); the tick's cost relative to the bare renders (median of the per-tick ratios);
        real-time factors, simulated seconds over wall-clock (and over CPU) seconds, where the CPU
        time counts the render worker's too (Linux); the render worker's start-up.

    Raises
    ------
    RuntimeError
        If the images drawn at once differ from those drawn in turn.

    >>> section = measure_tick(ticks=1, image_size=32)
    >>> section.rows[3].name, section.rows[3].value > 0
    ('vision tick / bare renders', True)
    """
    on = {"ms": [], "loop": [], "cpu": [], "render cpu": []}
    off = {"ms": [], "loop": [], "vision": []}
    bare_ms = []
    previous = None
    with Sim(image_size=image_size, parallel_render=True) as sim, \
            Sim(image_size=image_size, parallel_render=False) as serial, \
            _BareRobot(image_size) as bare:
        startup = _startup_ms(sim)
        look(sim)  # the worker imports the vision it is to apply
        serial.render()
        bare.render()
        serial_previous = None
        for first in progress_bar(range(0, ticks, TICK_BLOCK), enabled=progress,
                                  description="vision ticks"):
            count = min(TICK_BLOCK, ticks - first)
            done = []  # this block's ticks at once: (images, the same pose drawn again, seen)
            for _ in range(count):
                sim.command(trajectories.sinusoidal_joints(sim.t))
                start, start_cpu = time.perf_counter(), np.array(_cpu_seconds(sim))
                sim.step(interval)
                stepped, stepped_cpu = time.perf_counter(), np.array(_cpu_seconds(sim))
                images, seen = look(sim, previous=previous)
                looked, looked_cpu = time.perf_counter(), np.array(_cpu_seconds(sim))
                again = sim.render()  # the same pose again: the step and the renders alone
                on["ms"].append((stepped - start + time.perf_counter() - looked) * 1000)
                on["render cpu"].append((stepped_cpu - start_cpu + np.array(_cpu_seconds(sim))
                                         - looked_cpu) * 1000)
                on["loop"].append((looked - start) * 1000)
                on["cpu"].append((looked_cpu - start_cpu) * 1000)
                done.append((images, again, seen, sim.truth().joints, sim.t))
                previous = seen.joints
            for images, again, seen, _, t in done:
                serial.command(trajectories.sinusoidal_joints(serial.t))
                start = time.perf_counter()
                serial.step(interval)
                serial_images = serial.render()
                rendered = time.perf_counter()
                serial_seen = observe(serial_images, serial.cameras, previous=serial_previous)
                off["ms"].append((rendered - start) * 1000)
                off["vision"].append((time.perf_counter() - rendered) * 1000)
                off["loop"].append((time.perf_counter() - start) * 1000)
                serial_previous = serial_seen.joints
                if not all(np.array_equal(a, b) and np.array_equal(a, c)
                           for a, b, c in zip(images, serial_images, again)):
                    raise RuntimeError(f"the cameras drawn at once differ from those drawn in "
                                       f"turn at t={t:g} s")
                if not _same_observation(seen, serial_seen):
                    raise RuntimeError(f"vision of the views at once (vision.look) differs from "
                                       f"in turn at t={t:g} s: {seen!r} vs {serial_seen!r}")
            for *_, joints, _ in done:
                bare.set_joints(joints)
                start = time.perf_counter()
                bare.render()
                bare_ms.append((time.perf_counter() - start) * 1000)
    tick_ms, serial_ms, bare_ms = np.array(on["ms"]), np.array(off["ms"]), np.array(bare_ms)
    loop_ms, serial_loop_ms = np.array(on["loop"]), np.array(off["loop"])
    vision_ms, size = np.array(off["vision"]), f"{image_size} px"
    # (ticks, 2): this process's and the worker's CPU milliseconds in the whole vision tick. On
    # two free cores a tick would take the longer of the two: a load-free estimate.
    on_cpu = np.array(on["cpu"])
    main_cpu, worker_cpu = on_cpu.mean(axis=0)
    free_cores = interval * 1000 / max(max(main_cpu, worker_cpu), 1e-3)

    def factor(milliseconds):
        return float(interval * 1000 / max(np.median(milliseconds), 1e-3))

    rows = [
        _timing_row(f"vision tick: step({interval:g}) + render() of both cameras, {size}", tick_ms,
                    note=f"parallel_render=True, median of {ticks}"),
        _timing_row(f"vision tick, cameras drawn in turn (parallel_render=False), {size}",
                    serial_ms, note=f"same run, taking turns {TICK_BLOCK} ticks at a time"),
        _timing_row(f"bare pybullet: 2 renders of the robot URDF alone, {size}", bare_ms,
                    note=f"same run, taking turns {TICK_BLOCK} ticks at a time; one after the "
                         "other"),
        Row("vision tick / bare renders", float(np.median(tick_ms / bare_ms)), "x",
            limit=TICK_COST_LIMIT, note="median of per-tick ratios"),
        Row("real-time factor of a vision tick", factor(tick_ms), "x", limit=REAL_TIME_LIMIT,
            below=False, note=(f"{interval:g} s simulated / median wall-clock tick; best tick "
                               f"{interval * 1000 / tick_ms.min():.2f} x"),
            details={"best": float(interval * 1000 / tick_ms.min())}),
        Row("real-time factor of a vision tick, CPU time",
            factor(np.array(on["render cpu"]).sum(axis=1)), "x",
            limit=REAL_TIME_LIMIT, below=False,
            note="median CPU time per tick, the render worker's included: what other "
                 "processes' load does not change"),
        _timing_row("vision pipeline per tick", vision_ms,
                    note="vision.observe: spheres, joint angles, target, box; in turn"),
        _timing_row(f"vision tick + vision pipeline: step({interval:g}) and vision.look, {size}",
                    loop_ms, note="both cameras drawn and their vision done at once, median of "
                                  f"{ticks}"),
        Row("real-time factor, vision tick + vision pipeline", factor(loop_ms), "x",
            limit=LOOP_REAL_TIME_LIMIT, below=False,
            note=f"median wall-clock; best tick {interval * 1000 / loop_ms.min():.2f} x",
            details={"best": float(interval * 1000 / loop_ms.min())}),
        Row("real-time factor, vision tick + vision pipeline, CPU time",
            factor(on_cpu.sum(axis=1)), "x",
            note="median CPU time, the render worker's included"),
    ]
    if worker_cpu > 0:  # the worker's CPU time is known (Linux)
        rows += [
            Row("CPU per vision tick, this process", float(main_cpu), "ms",
                note="mean: step, camera 1 and its vision, the pose sent, camera 2's read, "
                     "the two views' vision put together"),
            Row("CPU per vision tick, the render worker", float(worker_cpu), "ms",
                note="mean over the run (/proc counts in clock ticks)"),
            Row("real-time factor, vision tick + vision pipeline, two free cores (estimate)",
                free_cores, "x", limit=LOOP_REAL_TIME_LIMIT, below=False,
                note="from CPU times, not measured: the longer process's CPU per tick"),
        ]
    rows += [
        Row("real-time factor, vision tick + vision pipeline, cameras drawn in turn",
            factor(serial_loop_ms), "x",
            note="parallel_render=False: step, render(), observe(); same run"),
        Row("vision tick + vision pipeline / bare renders", float(np.median(loop_ms / bare_ms)),
            "x", limit=1.0, note="median of per-tick ratios: the whole tick within the time of "
                                 "two bare renders in turn"),
        Row("at once vs in turn: ticks with the same pixels and vision, bit for bit",
            float(ticks), "ticks", note=f"of {ticks} (the bench raises at the first that differs)"),
        Row("render worker start-up", startup, "ms",
            note="the first two render() calls of a new Sim, less two later ones"),
    ]
    return Section("tick", f"Speed: one vision tick ({ticks} ticks, {size})", rows)


def _same_observation(a, b):
    """Whether two :class:`ivrkit.vision.Observation` hold the same numbers, bit for bit."""
    def same(x, y):
        if x is None or y is None:
            return x is y
        return np.array_equal(x, y, equal_nan=True)

    pairs = [(a.joints, b.joints), (a.target, b.target), (a.box, b.box)]
    pairs += [(a.spheres[c], b.spheres.get(c)) for c in a.spheres]
    for view_a, view_b in zip(a.pixels, b.pixels):
        pairs += [(view_a[k], view_b.get(k)) for k in view_a]
    return (a.spheres.keys() == b.spheres.keys() and all(same(x, y) for x, y in pairs)
            and [v.keys() for v in a.pixels] == [v.keys() for v in b.pixels])


def _startup_ms(sim):
    """What starting the render worker costs a new Sim's caller, in milliseconds: its first two
    renders (the first launches the worker and draws both cameras here, the second waits for
    the worker's first image) less two renders once it runs (the median of five)."""
    start = time.perf_counter()
    sim.render()
    sim.render()
    first_two = time.perf_counter() - start
    steady = []
    for _ in range(5):
        start = time.perf_counter()
        sim.render()
        steady.append(time.perf_counter() - start)
    return (first_two - 2 * float(np.median(steady))) * 1000


def _cpu_seconds(sim):
    """This process's CPU seconds, and the render worker's where the OS says (Linux /proc, in
    clock ticks: average it over many ticks), else 0."""
    pid, worker = sim.render_worker_pid, 0.0
    if pid is not None:
        try:
            fields = Path(f"/proc/{pid}/stat").read_text().rpartition(")")[2].split()
            worker = (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
        except (OSError, ValueError, IndexError):
            pass
    return time.process_time(), worker


def measure_notebooks(directory="solutions", *, names=NOTEBOOKS, timeout=1800, progress=False):
    """Execute each solution notebook with nbclient and time it.

    Parameters
    ----------
    directory : str or Path
        Where the notebooks are (each runs with this as its working directory).
    names : sequence of str
        Notebook names without ``.ipynb``, all of which must be there; notebooks found in
        ``directory`` but not named are timed too.
    timeout : float, seconds
        Per cell.
    progress : bool

    Returns
    -------
    Section
        Seconds per notebook, then their total.

    Raises
    ------
    FileNotFoundError
        If a named notebook is not in ``directory``.
    RuntimeError
        If a notebook fails (its error is the cause).

    >>> measure_notebooks("no-such-directory", names=["01_x"])
    Traceback (most recent call last):
    ...
    FileNotFoundError: names must be notebooks in no-such-directory/, got 01_x.ipynb missing
    """
    directory = Path(directory)
    found = sorted(p.stem for p in directory.glob("[0-9][0-9]_*.ipynb")) if directory.is_dir() else []
    missing = [f"{name}.ipynb" for name in names if name not in found]
    if missing:
        raise FileNotFoundError(f"names must be notebooks in {directory}/, got "
                                f"{', '.join(missing)} missing")
    names = list(names) + [name for name in found if name not in names]
    rows = []
    for name in progress_bar(names, enabled=progress, description="notebooks"):
        rows.append(Row(name, _execute(directory / f"{name}.ipynb", timeout), "s",
                        note="nbclient, one run"))
    rows.append(Row("all notebooks, total", sum(row.value for row in rows), "s",
                    limit=NOTEBOOKS_LIMIT, note=f"{len(names)} notebooks, one after the other"))
    return Section("notebooks", f"Speed: executing the solution notebooks ({directory}/)", rows)


def _execute(path, timeout):
    """Run one notebook in a fresh kernel and return its wall-clock seconds."""
    import nbclient
    import nbformat

    notebook = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(notebook, timeout=timeout, kernel_name="python3",
                                     resources={"metadata": {"path": str(path.parent)}})
    start = time.perf_counter()
    try:
        client.execute()
    except Exception as error:  # name the notebook: nbclient's message names only the cell
        text = re.sub(r"\x1b\[[0-9;]*m", "", str(error)).strip()  # no terminal colours
        raise RuntimeError(f"{path} failed: {type(error).__name__}: "
                           f"{(text.splitlines() or [''])[-1][:160]}") from error
    return time.perf_counter() - start


class _BareRobot:
    """The robot URDF alone in a pybullet client of its own, rendered as plainly as pybullet can."""

    def __init__(self, image_size):
        self.size = image_size
        cameras = default_cameras(image_size)
        self.view = [cam.gl_view_matrix() for cam in cameras]
        self.projection = [cam.gl_projection_matrix(near=1.0, far=60.0) for cam in cameras]
        self.client = pybullet.connect(pybullet.DIRECT)
        self.robot = pybullet.loadURDF(urdf_path("robot"), useFixedBase=True,
                                       physicsClientId=self.client)

    def set_joints(self, q):
        for joint, angle in enumerate(q):
            pybullet.resetJointState(self.robot, joint, float(angle), physicsClientId=self.client)

    def render(self):
        return [pybullet.getCameraImage(self.size, self.size, view, projection,
                                        renderer=pybullet.ER_TINY_RENDERER,
                                        flags=pybullet.ER_NO_SEGMENTATION_MASK,
                                        physicsClientId=self.client)
                for view, projection in zip(self.view, self.projection)]

    def __enter__(self):
        return self

    def __exit__(self, *exc_info):
        pybullet.disconnect(physicsClientId=self.client)


def _timing_row(name, milliseconds, *, note=""):
    milliseconds = np.asarray(milliseconds, dtype=float)
    best = float(milliseconds.min())
    note = f"{note}, best {best:.1f} ms" if note else f"best {best:.1f} ms"
    return Row(name, float(np.median(milliseconds)), "ms", note=note,
               details={"best": best, "n": int(milliseconds.size)})
