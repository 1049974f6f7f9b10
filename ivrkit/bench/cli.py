"""``python -m ivrkit bench``: accuracy and speed on this machine, and the tables that show them.

Everything is measured against the simulator's ground truth, in one run, and set next to the
student report's figures and the course's requirements:

- vision: sphere 3-D error, joint-angle errors over the 30 s sinusoidal motion (the course asked
  for less than 0.15 rad), target error per axis (:mod:`ivrkit.bench.accuracy`);
- vision by image size: the same measures at 400 px next to 800 px, under both lights, and
  the vision's time per tick at each (``--quick`` leaves it out unless ``--only`` names it);
- the FK table: vision against forward kinematics for the report's ten configurations, whose
  distances were 0.54–0.73 m in the report;
- control: tracking error next to the floor set by the unreachable workspace, and box clearance
  with and without the null-space term;
- speed: renders per camera at 200, 400 and 800 px, the vision tick against bare pybullet renders,
  real-time factors and the solution notebooks' execution times (:mod:`ivrkit.bench.speed`);
- region: the render pair and the vision tick drawing only what is in the picture against whole
  views (``full_frame=True``), in one run, and the pixels in which they differ
  (:mod:`ivrkit.bench.region`; run it in the CPython 3.13 environment for the fork's path);
- the original's options 4.1 (joint 1 moving) and 4.3 (black joints): every joint's RMSE and
  worst error over two motions under both lights, and each pipeline's ms per frame
  (:mod:`ivrkit.bench.options`; ``--quick`` leaves them out unless ``--only`` names them);
- per-student worlds: vision and control in 20 worlds of :meth:`ivrkit.World.for_student` and
  the original, and the null space's effect on the box's closest approach
  (:mod:`ivrkit.bench.worlds`; left out by ``--quick`` unless ``--only`` names it);
- grading throughput: a class whose students each submit the nine solution notebooks, graded
  by ``python -m ivrkit grade`` in the sandbox with ``--jobs 1`` and ``--jobs 2``: seconds per
  student, students an hour (the course's target: 100 with ``--jobs 2``) and each notebook's
  grading time (:mod:`ivrkit.bench.grading`; left out by ``--quick`` unless ``--only`` names it);
- the machine: CPU, cores, load, Python and package versions.

``--quick`` (about a minute) takes fewer samples and skips the notebooks and the varying
lighting; the full run takes a few minutes. This is a benchmark, not a test: the rows say ✓ or ✗
against the requirements. But it never hides its own failures: a section that raises stops the
run (the command names it and exits 1), so every table comes from code that ran.

Measuring (:func:`measure`) is separate from printing (:func:`~ivrkit.bench.results.to_markdown`,
:func:`~ivrkit.bench.results.to_json`), drawing (:func:`plot`) and the benchmarks page's table
(:mod:`ivrkit.bench.readme`). A run saved with ``--save`` prints again with ``--from``::

    python -m ivrkit bench --plot docs/bench.png --save docs/bench.json \\
        --page docs/benchmarks.md --page README.md > docs/bench.md   # measure (several minutes)
    python -m ivrkit bench --from docs/bench.json \\
        --page docs/benchmarks.md --page README.md > docs/bench.md   # reprint, no measuring

>>> result = measure(quick=True, sections=["render"])
>>> [section.key for section in result.sections]
['render']
"""

import contextlib
import os
import sys
import time
import traceback
from pathlib import Path

import numpy as np

from ivrkit.bench import accuracy, grading, options, readme, region, speed, worlds
from ivrkit.bench.results import BenchResult, from_json, machine_info, to_json, to_markdown

#: Every section, in the order the table prints them.
SECTIONS = ("vision", "vision_varying", "vision_sizes", "fk", "control", "render", "tick",
            "region", "notebooks", "joint1_moving", "black_joints", "worlds", "grading")

#: The sections of the original's options 4.1 and 4.3 (:mod:`ivrkit.bench.options`), which
#: ``--quick`` leaves out unless ``--only`` names them.
OPTION_SECTIONS = ("joint1_moving", "black_joints")

#: The sections ``--quick`` leaves out unless they are asked for by name.
QUICK_SKIPS = ("vision_varying", "vision_sizes", "notebooks", "worlds",
               "grading") + OPTION_SECTIONS

#: Sample sizes of the two modes.
QUICK = {"vision_seconds": 30.0, "vision_rate": 1.0, "control_seconds": 8.0,
         "render_repeats": 10, "ticks": 20, "options_seconds": 20.0, "options_rate": 5.0,
         "worlds": 20, "worlds_vision_seconds": 10.0, "worlds_vision_rate": 1.0}
FULL = {"vision_seconds": 30.0, "vision_rate": 10.0, "control_seconds": 30.0,
        "render_repeats": 30, "ticks": 60, "options_seconds": 30.0, "options_rate": 10.0,
        "worlds": 20, "worlds_vision_seconds": 20.0, "worlds_vision_rate": 2.0}


def measure(*, quick=False, sections=None, solutions="solutions", progress=False,
            command="python -m ivrkit bench", started=None):
    """Run the benchmark and return its results (nothing is printed).

    A section that raises is not caught: the error propagates, and no result is returned.

    Parameters
    ----------
    quick : bool
        Fewer samples; unless ``sections`` names them, the :data:`QUICK_SKIPS` are left out.
    sections : sequence of str, optional
        Which of :data:`SECTIONS` to run (default: all).
    solutions : str or Path
        Directory of the solution notebooks.
    progress : bool
        Progress bars on stderr.
    command : str
        The command line to record with the results.
    started : callable, optional
        Called with each section's key as it starts (the command uses it to name a section that
        raised).

    Returns
    -------
    BenchResult

    Raises
    ------
    ValueError
        If ``sections`` names an unknown section.
    Exception
        Whatever a section raises.
    """
    chosen = list(SECTIONS if sections is None else sections)
    unknown = [key for key in chosen if key not in SECTIONS]
    if unknown:
        raise ValueError(f"sections must be among {SECTIONS!r}, got {unknown!r}")
    if quick and sections is None:
        chosen = [key for key in chosen if key not in QUICK_SKIPS]
    sizes = QUICK if quick else FULL
    runners = {
        "vision": lambda: accuracy.measure_vision(
            seconds=sizes["vision_seconds"], rate=sizes["vision_rate"], progress=progress),
        "vision_varying": lambda: accuracy.measure_vision(
            seconds=sizes["vision_seconds"], rate=sizes["vision_rate"], lighting="varying",
            progress=progress),
        "vision_sizes": lambda: accuracy.measure_sizes(
            seconds=sizes["vision_seconds"], rate=sizes["vision_rate"], progress=progress),
        "fk": lambda: accuracy.measure_fk_table(),
        "control": lambda: accuracy.measure_control(
            seconds=sizes["control_seconds"], progress=progress),
        "render": lambda: speed.measure_render(repeats=sizes["render_repeats"],
                                               progress=progress),
        "tick": lambda: speed.measure_tick(ticks=sizes["ticks"], progress=progress),
        "region": lambda: region.measure_region(ticks=sizes["ticks"], progress=progress),
        "notebooks": lambda: speed.measure_notebooks(solutions, progress=progress),
        "joint1_moving": lambda: options.measure_joint1(
            seconds=sizes["options_seconds"], rate=sizes["options_rate"], progress=progress),
        "black_joints": lambda: options.measure_black(
            seconds=sizes["options_seconds"], rate=sizes["options_rate"], progress=progress),
        "worlds": lambda: worlds.measure_worlds(
            count=sizes["worlds"], vision_seconds=sizes["worlds_vision_seconds"],
            vision_rate=sizes["worlds_vision_rate"], vision_loop=0 if quick else 2,
            progress=progress),
        "grading": lambda: grading.measure_grading(solutions, progress=progress),
    }
    start = time.perf_counter()
    machine = machine_info()
    results = []
    for key in SECTIONS:
        if key in chosen:
            if started is not None:
                started(key)
            results.append(runners[key]())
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
                        help="fewer samples, no notebooks, no varying lighting (about a minute)")
    parser.add_argument("--json", action="store_true", help="print JSON instead of Markdown")
    parser.add_argument("--plot", metavar="PATH", help="write a PNG of the joint errors over time")
    parser.add_argument("--only", metavar="SECTIONS",
                        help=f"comma-separated subset of {','.join(SECTIONS)}")
    parser.add_argument("--solutions", metavar="DIR", default="solutions",
                        help="directory of the solution notebooks (default: solutions)")
    parser.add_argument("--save", metavar="PATH",
                        help="also write the run as JSON to PATH (print it again with --from)")
    parser.add_argument("--page", "--readme", dest="page", metavar="PATH", action="append",
                        help=f"rewrite the generated blocks PATH holds: the headline table "
                             f"between {readme.START} and {readme.END} (docs/benchmarks.md), "
                             f"the one line between {readme.SUMMARY_START} and "
                             f"{readme.SUMMARY_END} (README.md); repeat for more files (needs "
                             "a full run; --readme is its older name)")
    parser.add_argument("--from", dest="saved", metavar="PATH",
                        help="measure nothing: print (and --page) the run saved in PATH")


def run(args):
    """Run the benchmark from parsed arguments, print the table (or JSON).

    Returns
    -------
    int
        0, or 1 if a section raised (its traceback on stderr; nothing is written).

    Raises
    ------
    SystemExit
        If the options contradict each other (argparse's usage error, exit status 2).
    """
    _check_options(args)
    if args.saved:
        result = from_json(Path(args.saved).read_text(encoding="utf-8"))
    else:
        stage = ["the benchmark"]
        try:
            # pybullet's C code may print to stdout; keep it off the table (and off the JSON).
            with _stdout_to_stderr():
                result = measure(quick=args.quick, solutions=args.solutions,
                                 sections=args.only.split(",") if args.only else None,
                                 progress=sys.stderr.isatty(), command=_command(args),
                                 started=lambda key: stage.append(f"the {key!r} section"))
                if args.plot:
                    stage.append(f"--plot {args.plot}")
                    plot(result, args.plot)
        except Exception:
            print(f"ivrkit bench: {stage[-1]} raised; nothing was written.", file=sys.stderr)
            traceback.print_exc()
            return 1
    if args.save:
        Path(args.save).write_text(to_json(result) + "\n", encoding="utf-8")
    for page in args.page or ():
        try:
            readme.write_readme(page, result)
        except ValueError as error:  # a saved run without a row the page shows
            _usage_error(f"--page {page}: {error}")
    output(result, as_json=args.json)
    return 0


def output(result, *, as_json=False):
    """Print a :class:`BenchResult` as Markdown or JSON (the command's only printing)."""
    print(to_json(result) if as_json else to_markdown(result))


def _check_options(args):
    if args.saved and (args.quick or args.only or args.plot):
        _usage_error("--from prints a saved run: --quick, --only and --plot need a new one "
                     "(a saved run keeps no time series to plot)")
    if args.page and not args.saved and (args.quick or args.only):
        _usage_error("--page needs a full run: drop --quick and --only")
    for page in args.page or ():  # before measuring for minutes
        try:
            readme.blocks(Path(page).read_text(encoding="utf-8").split("\n"))
        except (OSError, ValueError) as error:
            _usage_error(f"--page {page}: {error}")
    if args.only:
        unknown = [key for key in args.only.split(",") if key not in SECTIONS]
        if unknown:
            _usage_error(f"--only must name sections among {','.join(SECTIONS)}, "
                         f"got {','.join(unknown)}")


def _usage_error(message):
    print(f"ivrkit bench: error: {message}", file=sys.stderr)
    raise SystemExit(2)


def _command(args):
    """The command line to record with the run (the redirect of stdout is not known here)."""
    words = ["python -m ivrkit bench"]
    words += [flag for flag, on in (("--quick", args.quick), ("--json", args.json)) if on]
    words += [f"{flag} {value}" for flag, value in (
        ("--only", args.only), ("--plot", args.plot), ("--save", args.save)) if value]
    words += [f"--page {page}" for page in args.page or ()]
    if args.solutions != "solutions":
        words.append(f"--solutions {args.solutions}")
    return " ".join(words)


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
