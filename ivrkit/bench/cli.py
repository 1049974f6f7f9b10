"""``python -m ivrkit bench [--quick] [--json] [--plot PATH]``: accuracy and speed on this machine.

Everything is measured against the simulator's ground truth, in one run, and set next to the
student report's figures and the course's requirements:

- vision: sphere 3-D error, joint-angle errors over the 30 s sinusoidal motion (the course asked
  for less than 0.15 rad), target error per axis (:mod:`ivrkit.bench.accuracy`);
- the FK table: vision against forward kinematics for the report's ten configurations, whose
  distances were 0.54–0.73 m in the report;
- control: tracking error next to the floor set by the unreachable workspace, and box clearance
  with and without the null-space term;
- speed: renders per camera at 200, 400 and 800 px, the vision tick against bare pybullet renders,
  real-time factors and the solution notebooks' execution times (:mod:`ivrkit.bench.speed`);
- the original's options 4.1 (joint 1 moving) and 4.3 (black joints): every joint's RMSE and
  worst error over two motions under both lights, and each pipeline's ms per frame
  (:mod:`ivrkit.bench.options`; ``--quick`` leaves them out unless ``--only`` names them);
- the machine: CPU, cores, load, Python and package versions.

``--quick`` (about a minute) takes fewer samples and skips the notebooks; the full run takes a
few minutes. This is a benchmark, not a test: nothing here passes or fails, the rows say ✓ or ✗.
Measuring (:func:`measure`) is separate from printing (:func:`~ivrkit.bench.results.to_markdown`,
:func:`~ivrkit.bench.results.to_json`) and drawing (:func:`plot`).

>>> result = measure(quick=True, sections=["render"])
>>> [section.key for section in result.sections]
['render']
"""

import contextlib
import os
import sys
import time

import numpy as np

from ivrkit.bench import accuracy, options, speed
from ivrkit.bench.results import BenchResult, machine_info, to_json, to_markdown

#: Every section, in the order the table prints them.
SECTIONS = ("vision", "vision_varying", "fk", "control", "render", "tick", "notebooks",
            "joint1_moving", "black_joints")

#: The sections of the original's options 4.1 and 4.3 (:mod:`ivrkit.bench.options`), which
#: ``--quick`` leaves out unless ``--only`` names them.
OPTION_SECTIONS = ("joint1_moving", "black_joints")

#: Sample sizes of the two modes.
QUICK = {"vision_seconds": 30.0, "vision_rate": 1.0, "control_seconds": 8.0,
         "render_repeats": 10, "ticks": 20, "options_seconds": 20.0, "options_rate": 5.0}
FULL = {"vision_seconds": 30.0, "vision_rate": 10.0, "control_seconds": 30.0,
        "render_repeats": 30, "ticks": 60, "options_seconds": 30.0, "options_rate": 10.0}


def measure(*, quick=False, sections=None, solutions="solutions", progress=False,
            command="python -m ivrkit bench"):
    """Run the benchmark and return its results (nothing is printed).

    Parameters
    ----------
    quick : bool
        Fewer samples, and the solution notebooks and the varying-lighting vision run skipped.
    sections : sequence of str, optional
        Which of :data:`SECTIONS` to run (default: all).
    solutions : str or Path
        Directory of the solution notebooks.
    progress : bool
        Progress bars on stderr.
    command : str
        The command line to record with the results.

    Returns
    -------
    BenchResult

    Raises
    ------
    ValueError
        If ``sections`` names an unknown section.
    """
    chosen = list(SECTIONS if sections is None else sections)
    unknown = [key for key in chosen if key not in SECTIONS]
    if unknown:
        raise ValueError(f"sections must be among {SECTIONS!r}, got {unknown!r}")
    sizes = QUICK if quick else FULL
    runners = {
        "vision": lambda: accuracy.measure_vision(
            seconds=sizes["vision_seconds"], rate=sizes["vision_rate"], progress=progress),
        "vision_varying": lambda: accuracy.measure_vision(
            seconds=sizes["vision_seconds"], rate=sizes["vision_rate"], lighting="varying",
            progress=progress),
        "fk": accuracy.measure_fk_table,
        "control": lambda: accuracy.measure_control(
            seconds=sizes["control_seconds"], progress=progress),
        "render": lambda: speed.measure_render(repeats=sizes["render_repeats"],
                                                     progress=progress),
        "tick": lambda: speed.measure_tick(ticks=sizes["ticks"], progress=progress),
        "notebooks": lambda: speed.measure_notebooks(
            solutions, skip="skipped (--quick)" if quick else None, progress=progress),
        "joint1_moving": lambda: options.measure_joint1(
            seconds=sizes["options_seconds"], rate=sizes["options_rate"], progress=progress),
        "black_joints": lambda: options.measure_black(
            seconds=sizes["options_seconds"], rate=sizes["options_rate"], progress=progress),
    }
    if quick and sections is None:
        chosen.remove("vision_varying")
        chosen = [key for key in chosen if key not in OPTION_SECTIONS]
    start = time.perf_counter()
    machine = machine_info()
    results = [runners[key]() for key in SECTIONS if key in chosen]
    return BenchResult(command=command, mode="quick" if quick else "full", machine=machine,
                       sections=results, seconds=time.perf_counter() - start)


def plot(result, path):
    """Draw the joint-angle errors over time (and the control runs, if measured) into a PNG.

    matplotlib is imported here, only when a plot is asked for.

    Parameters
    ----------
    result : BenchResult
    path : str or Path
        Where to write the PNG.

    Returns
    -------
    matplotlib.figure.Figure

    >>> import os, tempfile
    >>> from ivrkit.bench.results import BenchResult
    >>> path = os.path.join(tempfile.mkdtemp(), "bench.png")
    >>> _ = plot(BenchResult("bench", "quick", {}, []), path)
    >>> os.path.getsize(path) > 0
    True
    """
    from matplotlib.figure import Figure

    vision = result.section("vision")
    control = result.section("control")
    panels = 2 if control is not None and control.series else 1
    figure = Figure(figsize=(9, 3.2 * panels), layout="constrained")
    axes = figure.subplots(panels, 1, squeeze=False)[:, 0]
    ax = axes[0]
    if vision is not None and vision.series:
        t, error = vision.series["t"], vision.series["joint_error"]
        for j in range(3):
            ax.plot(t, error[:, j], label=f"joint {j + 2}: vision − truth", lw=1.2)
    else:
        ax.text(0.5, 0.5, "vision not measured", ha="center", transform=ax.transAxes)
    limit = accuracy.JOINT_ERROR_LIMIT
    title = "Joint-angle errors over the sinusoidal motion (fixed lighting)"
    peak = np.nanmax(np.abs(error)) if vision is not None and vision.series else 0.0
    if peak > limit / 4:
        for sign in (1, -1):
            ax.axhline(sign * limit, color="grey", ls="--", lw=0.8,
                       label=f"course requirement ±{limit:g} rad" if sign > 0 else None)
    else:  # drawn to scale the requirement would flatten the errors into one line
        title += f"; the course asks for < {limit:g} rad"
    ax.set(xlabel="time (s)", ylabel="joint-angle error (rad)", title=title)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(loc="upper right", fontsize="small")
    if panels == 2:
        series, ax = control.series, axes[1]
        ax.plot(series["t"], series["distance"], label="tracking error ‖x_e − p‖")
        ax.plot(series["t"], series["floor"], label="unreachable-workspace floor w(p)")
        ax.plot(series["t"], series["clearance"], label="box clearance, no null space")
        ax.plot(series["t_nullspace"], series["clearance_nullspace"],
                label="box clearance, null space")
        ax.set(xlabel="time (s)", ylabel="distance (m)",
               title="Closed-loop control with vision in the loop")
        ax.legend(loc="best", fontsize="small")
    for ax in axes:
        ax.grid(alpha=0.3)
    figure.savefig(path, dpi=110)
    return figure


def add_arguments(parser):
    """Add the ``bench`` command's options to an ``argparse`` parser.

    >>> import argparse
    >>> parser = argparse.ArgumentParser()
    >>> add_arguments(parser)
    >>> parser.parse_args(["--quick", "--json"]).quick
    True
    """
    parser.add_argument("--quick", action="store_true",
                        help="fewer samples, no notebooks (about a minute)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    parser.add_argument("--plot", metavar="PATH", help="write a PNG of the joint errors over time")
    parser.add_argument("--only", metavar="SECTIONS",
                        help=f"comma-separated subset of {','.join(SECTIONS)}")
    parser.add_argument("--solutions", metavar="DIR", default="solutions",
                        help="directory of the solution notebooks (default: solutions)")


def run(args):
    """Run the benchmark from parsed arguments, print the table (or JSON); return 0."""
    command = "python -m ivrkit bench" + "".join(
        f" {flag}" for flag, on in (("--quick", args.quick), ("--json", args.json)) if on)
    if args.only:
        command += f" --only {args.only}"
    if args.plot:
        command += f" --plot {args.plot}"
    sections = args.only.split(",") if args.only else None
    # pybullet's C code may print to stdout; keep it off the table (and off the JSON).
    with _stdout_to_stderr():
        result = measure(quick=args.quick, sections=sections, solutions=args.solutions,
                         progress=sys.stderr.isatty(), command=command)
        if args.plot:
            plot(result, args.plot)
    output(result, as_json=args.json)
    return 0


def output(result, *, as_json=False):
    """Print a :class:`BenchResult` as Markdown or JSON (the command's only printing)."""
    print(to_json(result) if as_json else to_markdown(result))


@contextlib.contextmanager
def _stdout_to_stderr():
    sys.stdout.flush()
    saved = os.dup(1)
    os.dup2(2, 1)
    try:
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)
