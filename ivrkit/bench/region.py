"""The benchmark's region rows: drawing only what is in the picture, against whole views.

Two Sims run the same commands, one drawing only the rectangles of each view that can show
something (the kit's default, :mod:`ivrkit.render.regions`), one with ``full_frame=True``; they
take turns :data:`~ivrkit.bench.speed.TICK_BLOCK` ticks at a time, so that a busy machine slows
both alike. Each tick times the render pair alone, the vision tick (``step`` and ``render()``,
the bench's own definition, :func:`ivrkit.bench.speed.measure_tick`) and the tick with vision
(``step`` and :func:`ivrkit.vision.look`), and counts the pixels in which the two Sims' images of
the same pose differ. The section's title says which path this pybullet takes: NumPy arrays (the
official build) or Python tuples (the pybullet-arm64 fork, CPython 3.12+ and every Mac and
Windows machine); run the bench in each environment for both.

>>> section = measure_region(ticks=1, image_size=64)
>>> section.rows[2].name
'render pair: whole views / the parts'
"""

import time

import numpy as np

from ivrkit import trajectories
from ivrkit.bench.results import Row, Section
from ivrkit.bench.speed import TICK_BLOCK, _cpu_seconds, _timing_row
from ivrkit.progress import progress_bar
from ivrkit.render import BUFFERS
from ivrkit.sim import Sim
from ivrkit.vision import look

#: Issue 22: the 800 px vision tick at least twice as fast as its full-frame self, and at least
#: 6x real time at 10 Hz on two cores.
SPEED_UP_LIMIT = 2.0
REAL_TIME_LIMIT = 6.0


def measure_region(*, ticks=30, image_size=800, interval=0.1, progress=False):
    """Time the region path against whole views, in one run, taking turns.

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
        Milliseconds per render pair, per vision tick and per tick with vision, each way
        (medians), their ratios, the region path's real-time factor, the share of each view
        drawn, and the pixels that differ from the whole views.
    """
    names = ("parts", "whole")
    times = {name: {"render": [], "tick": [], "look": []} for name in names}
    cpu = []  # the region path's (this process, the worker) CPU milliseconds per vision tick
    differing, drawn, pixels = 0, [], 0
    with Sim(image_size=image_size) as parts, Sim(image_size=image_size, full_frame=True) as whole:
        sims, previous = {"parts": parts, "whole": whole}, {name: None for name in names}
        for sim in sims.values():  # the workers start, and import the vision they apply
            look(sim)
            sim.render()
        for first in progress_bar(range(0, ticks, TICK_BLOCK), enabled=progress,
                                  description="region ticks"):
            count = min(TICK_BLOCK, ticks - first)
            images = {}
            for name, sim in sims.items():
                images[name] = []
                for _ in range(count):
                    sim.command(trajectories.sinusoidal_joints(sim.t))
                    start, start_cpu = time.perf_counter(), np.array(_cpu_seconds(sim))
                    sim.step(interval)
                    stepped = time.perf_counter()
                    rendered = sim.render()
                    done, done_cpu = time.perf_counter(), np.array(_cpu_seconds(sim))
                    _, seen = look(sim, previous=previous[name])
                    looked = time.perf_counter()
                    previous[name] = seen.joints
                    times[name]["render"].append((done - stepped) * 1000)
                    times[name]["tick"].append((done - start) * 1000)
                    times[name]["look"].append((stepped - start + looked - done) * 1000)
                    images[name].append(rendered)
                    if name == "parts":
                        drawn.append(_drawn_share(sim))
                        cpu.append((done_cpu - start_cpu) * 1000)
            for mine, full in zip(images["parts"], images["whole"]):
                for a, b in zip(mine, full):
                    differing += int(np.any(a != b, axis=2).sum())
                    pixels += a.shape[0] * a.shape[1]
    median = {name: {k: float(np.median(v)) for k, v in kinds.items()}
              for name, kinds in times.items()}
    size = f"{image_size} px"
    same_run = f"same run, taking turns {TICK_BLOCK} ticks at a time"
    rows = [
        _timing_row(f"render pair, the parts that can show something, {size}",
                    times["parts"]["render"], note=f"render(), both cameras at once, median of "
                                                   f"{ticks}"),
        _timing_row(f"render pair, whole views (full_frame=True), {size}",
                    times["whole"]["render"], note=same_run),
        Row("render pair: whole views / the parts",
            median["whole"]["render"] / median["parts"]["render"], "x", note="ratio of medians"),
        _timing_row(f"vision tick: step({interval:g}) + render(), the parts, {size}",
                    times["parts"]["tick"], note="as the tick section times it"),
        _timing_row(f"vision tick, whole views, {size}", times["whole"]["tick"], note=same_run),
        Row("vision tick: whole views / the parts",
            median["whole"]["tick"] / median["parts"]["tick"], "x", limit=SPEED_UP_LIMIT,
            below=False, note="ratio of medians"),
        Row("real-time factor of a vision tick, the parts",
            interval * 1000 / median["parts"]["tick"], "x", limit=REAL_TIME_LIMIT, below=False,
            note=f"{interval:g} s simulated / median wall-clock tick"),
    ]
    main_cpu, worker_cpu = np.mean(cpu, axis=0)
    if worker_cpu > 0:  # the worker's CPU time is known (Linux)
        rows.append(Row("real-time factor of a vision tick, the parts, two free cores (estimate)",
                        interval * 1000 / max(main_cpu, worker_cpu, 1e-3), "x",
                        limit=REAL_TIME_LIMIT, below=False,
                        note=f"from CPU times, not measured: this process {main_cpu:.1f} ms, the "
                             f"render worker {worker_cpu:.1f} ms a tick (means)"))
    rows += [
        _timing_row(f"vision tick + vision.look, the parts, {size}", times["parts"]["look"],
                    note="step, both cameras drawn and their vision done at once"),
        _timing_row(f"vision tick + vision.look, whole views, {size}", times["whole"]["look"],
                    note=same_run),
        Row("vision tick + vision.look: whole views / the parts",
            median["whole"]["look"] / median["parts"]["look"], "x", note="ratio of medians"),
        Row("share of each view drawn", 100 * float(np.mean(drawn)), "%",
            note="the rectangles' pixels over the view's, mean of both cameras' over the ticks"),
        Row("pixels that differ from the whole views", 1e6 * differing / max(pixels, 1), "ppm",
            note=f"{differing} of {pixels}: edge pixels the narrower frustum rounds otherwise"),
    ]
    path = "NumPy arrays" if BUFFERS == "numpy" else "the fork's tuples"
    return Section("region", f"Speed: drawing only what is in the picture ({ticks} ticks, {size}, "
                             f"{path})", rows)


def _drawn_share(sim):
    """The share of the pixels of both views that the region path draws now."""
    area = sum((c1 - c0) * (r1 - r0) for rectangles in sim.regions()
               for c0, r0, c1, r1 in rectangles)
    return area / (2 * sim.config.image_size ** 2)
