"""The benchmarks page's table, written from a run: ``python -m ivrkit bench --page
docs/benchmarks.md`` (``--readme PATH`` is the option's older name; the table lived in the README).

The page shows a headline subset of the rows (:data:`HEADLINES`), between two markers::

    <!-- bench:start -->
    ...written by ivrkit bench, never by hand...
    <!-- bench:end -->

The README shows one line of it (:data:`SUMMARY`), between two markers of its own::

    <!-- bench:summary:start -->
    ...one line, written by ivrkit bench...
    <!-- bench:summary:end -->

``--page PATH`` (as often as there are files) rewrites whichever of the two blocks the file
holds. Every number between them comes from one :class:`~ivrkit.bench.results.BenchResult`: a
fresh run, or a saved one (``--from docs/bench.json``), so ``docs/benchmarks.md``, the README,
``docs/bench.md`` and ``docs/bench.json`` are the same run (``tests/bench/test_readme.py``
compares them row by row).

>>> from ivrkit.bench.results import BenchResult, Row, Section
>>> rows = [Row(f"joint {j} RMSE", 0.001 * j, "rad", limit=0.15) for j in (2, 3, 4)]
>>> result = BenchResult("bench", "full", {}, [Section("vision", "Vision", rows)])
>>> headline = Headline("joint 2 / 3 / 4 RMSE", "vision",
...                     ("joint 2 RMSE", "joint 3 RMSE", "joint 4 RMSE"), "figs. 1–3")
>>> headline.cells(result)
('joint 2 / 3 / 4 RMSE', '0.002 / 0.003 / 0.004 rad', '< 0.15 rad ✓', 'figs. 1–3')
"""

from dataclasses import dataclass
from pathlib import Path

from ivrkit.bench.accuracy import REPORT_FK_TABLE
from ivrkit.bench.results import _cell

#: The lines that open and close the page's generated table.
START = "<!-- bench:start -->"
END = "<!-- bench:end -->"
#: The lines that open and close the README's generated line.
SUMMARY_START = "<!-- bench:summary:start -->"
SUMMARY_END = "<!-- bench:summary:end -->"

#: The table's columns.
COLUMNS = ("measure", "ivrkit", "requirement", "student report")


@dataclass(frozen=True)
class Headline:
    """One row of the table: some rows of one section, their values side by side.

    Parameters
    ----------
    label : str
        What the row measures, as the page says it.
    section : str
        Key of the section the rows come from (``"vision"``, ``"control"``, ...).
    rows : tuple of str
        Names of the rows whose values are shown, joined with ``" / "``.
    report : str
        What the student report found (text of the report, not of the run).
    """

    label: str
    section: str
    rows: tuple
    report: str = ""

    def cells(self, result):
        """The table row's four cells (:data:`COLUMNS`), from ``result``.

        Raises
        ------
        ValueError
            If ``result`` lacks the section or one of the rows.
        """
        section = result.section(self.section)
        if section is None:
            raise ValueError(f"the table's row {self.label!r} needs the section "
                             f"{self.section!r}, got sections {[s.key for s in result.sections]}"
                             " (write the table from a full run)")
        by_name = {row.name: row for row in section.rows}
        absent = [name for name in self.rows if name not in by_name]
        if absent:
            raise ValueError(f"the table's row {self.label!r} needs the rows {absent} of the "
                             f"section {self.section!r}, got {list(by_name)}")
        rows = [by_name[name] for name in self.rows]
        return self.label, _values(rows), _requirement(rows), self.report


_FK_REPORT = (f"{min(REPORT_FK_TABLE.values()):.2f}–{max(REPORT_FK_TABLE.values()):.2f} m "
              "(fig. 5)")
_JOINTS = (2, 3, 4)

#: The table's rows, in order.
HEADLINES = (
    Headline("joint 2 / 3 / 4 angle RMSE over the sinusoidal motion", "vision",
             tuple(f"joint {j} RMSE" for j in _JOINTS), "figs. 1–3 (plots only)"),
    Headline("joint 2 / 3 / 4 worst error", "vision",
             tuple(f"joint {j} max error" for j in _JOINTS)),
    Headline("joint 2 / 3 / 4 worst error, varying lighting", "vision_varying",
             tuple(f"joint {j} max error" for j in _JOINTS)),
    Headline("sphere 3-D error, median / p95", "vision",
             ("sphere 3-D error, median", "sphere 3-D error, p95")),
    Headline("target error RMSE x / y / z", "vision",
             ("target RMSE x", "target RMSE y", "target RMSE z"),
             "fig. 4: z \"frequently not quite correct\""),
    Headline(f"FK table: vision vs FK over {len(REPORT_FK_TABLE)} configurations, min / max",
             "fk", ("vision vs FK, min", "vision vs FK, max"), _FK_REPORT),
    Headline("tracking error RMS / unreachable-workspace floor RMS", "control",
             ("tracking error ‖x_e − p‖, RMS", "unreachable-workspace floor w(p), RMS"),
             "figs. 6–8 (plots only)"),
    Headline("tracking error above the floor, RMS, without / with null space", "control",
             ("tracking error above the floor, RMS",
              "tracking error above the floor, RMS, with null space")),
    Headline("closest arm-to-box clearance, without / with null space", "control",
             ("box clearance, min, without null space", "box clearance, min, with null space"),
             "figs. 9–11 (plots only)"),
    Headline("render per camera at 200 / 400 / 800 px", "render",
             tuple(f"render, {size} px, per camera" for size in (200, 400, 800))),
    Headline("vision tick (step 0.1 s + both 800 px renders) / two bare pybullet renders",
             "tick", ("vision tick / bare renders",)),
    Headline("vision tick, real-time factor, wall clock / CPU time", "tick",
             ("real-time factor of a vision tick", "real-time factor of a vision tick, CPU time")),
    Headline("vision pipeline per tick (spheres, angles, target, box)", "tick",
             ("vision pipeline per tick",)),
    Headline("vision tick + vision pipeline, real-time factor, wall clock / CPU time", "tick",
             ("real-time factor, vision tick + vision pipeline",
              "real-time factor, vision tick + vision pipeline, CPU time")),
    Headline("vision tick + vision pipeline, real-time factor, at once (vision.look) / in turn "
             "(parallel_render=False)", "tick",
             ("real-time factor, vision tick + vision pipeline",
              "real-time factor, vision tick + vision pipeline, cameras drawn in turn")),
    Headline("vision tick + vision pipeline / two bare renders in turn", "tick",
             ("vision tick + vision pipeline / bare renders",)),
    Headline("target error RMSE x / y / z at 400 px", "vision_sizes",
             tuple(f"target RMSE {axis}, 400 px" for axis in "xyz")),
    Headline("box taken for the target at 400 / 800 px", "vision_sizes",
             ("box taken for the target, 400 px", "box taken for the target, 800 px")),
    Headline("option 4.1, joint 1 moving (a random motion, varying light): q1 / q2 / q3 / q4 "
             "worst error", "joint1_moving",
             tuple(f"random, seed 7, varying light: joint {j} max error" for j in (1, 2, 3, 4)),
             "(no option 4.1 in the report)"),
    Headline("option 4.1, the same: q1 / q2 / q3 / q4 RMSE", "joint1_moving",
             tuple(f"random, seed 7, varying light: joint {j} RMSE" for j in (1, 2, 3, 4))),
    Headline("option 4.3, black joints (a random motion, varying light): q2 / q3 / q4 worst "
             "error", "black_joints",
             tuple(f"random, seed 8, varying light: joint {j} max error" for j in _JOINTS),
             "(no option 4.3 in the report)"),
    Headline("20 students' worlds: joint worst error, worst world", "worlds",
             ("generated worlds: joint max error (q2-q4), worst",)),
    Headline("20 students' worlds: closest approach without / with null space, median",
             "worlds", ("generated worlds: closest approach, no null space, median",
                        "generated worlds: closest approach, null space, median")),
    Headline("the solution notebooks, executed headless, in total", "notebooks",
             ("all notebooks, total",)),
    Headline("grading a student's nine notebooks in the sandbox: students an hour, --jobs 1 / "
             "--jobs 2", "grading", ("grading, students per hour, --jobs 1",
                                     "grading, students per hour, --jobs 2")),
)


def readme_table(result, headlines=HEADLINES):
    """The page's block: a line saying which run it is, then the headline table.

    Parameters
    ----------
    result : BenchResult
    headlines : sequence of Headline

    Returns
    -------
    str
        Markdown, without the markers.

    Raises
    ------
    ValueError
        If ``result`` lacks a row that a headline shows.

    >>> from ivrkit.bench.results import BenchResult, Row, Section
    >>> result = BenchResult("python -m ivrkit bench", "full", {"cpu": "AMD EPYC", "cores": "2"},
    ...                      [Section("tick", "Tick", [Row("vision tick / bare renders", 1.26,
    ...                                                    "x", limit=1.5)])], seconds=172.0)
    >>> print(readme_table(result, [Headline("tick / bare", "tick",
    ...                                      ("vision tick / bare renders",))]))
    The latest full run (AMD EPYC, 2 cores; 172 s), made by `python -m ivrkit bench`:
    <BLANKLINE>
    | measure | ivrkit | requirement | student report |
    |---|---|---|---|
    | tick / bare | 1.26 x | < 1.5 x ✓ |  |
    """
    machine = result.machine
    about = ", ".join(f"{label} {machine[name]}" for name, label in
                      (("python", "Python"), ("pybullet", "pybullet")) if name in machine)
    cpu = f"{machine.get('cpu', 'unknown CPU')}, {machine.get('cores', '?')} cores"
    if machine.get("load", "unknown") != "unknown":  # a shared machine's timings depend on it
        cpu += f", load {machine['load'].split()[0]} as it started"
    where = "; ".join(part for part in (cpu, about, f"{result.seconds:.0f} s") if part)
    lines = [f"The latest {result.mode} run ({where}), made by `{result.command}`:", "",
             "| " + " | ".join(COLUMNS) + " |", "|" + "---|" * len(COLUMNS)]
    for headline in headlines:
        lines.append("| " + " | ".join(_cell(c) for c in headline.cells(result)) + " |")
    return "\n".join(lines)



#: The README's line: a few of the table's measures, in words short enough for one line.
SUMMARY = (
    Headline("joint 2 / 3 / 4 worst error in the varying light", "vision_varying",
             tuple(f"joint {j} max error" for j in _JOINTS)),
    Headline("target RMSE x / y / z", "vision",
             ("target RMSE x", "target RMSE y", "target RMSE z")),
    Headline("both cameras drawn and all the vision, real-time factor, wall clock / CPU", "tick",
             ("real-time factor, vision tick + vision pipeline",
              "real-time factor, vision tick + vision pipeline, CPU time")),
    Headline("the solution notebooks, executed headless", "notebooks",
             ("all notebooks, total",)),
    Headline("students graded an hour in the sandbox, --jobs 1 / --jobs 2", "grading",
             ("grading, students per hour, --jobs 1", "grading, students per hour, --jobs 2")),
)


def summary_line(result, headlines=SUMMARY):
    """The README's line: each headline's measure and values, with its requirement if any.

    Parameters
    ----------
    result : BenchResult
    headlines : sequence of Headline

    Returns
    -------
    str
        One line of Markdown, without the markers.

    Raises
    ------
    ValueError
        If ``result`` lacks a row that a headline shows.

    >>> from ivrkit.bench.results import BenchResult, Row, Section
    >>> result = BenchResult("bench", "full", {}, [Section("vision", "Vision", [
    ...     Row("joint 2 max error", 0.005, "rad", limit=0.15), Row("spheres lost", 0.0, "%")])])
    >>> summary_line(result, [Headline("joint 2 worst error", "vision", ("joint 2 max error",)),
    ...                       Headline("spheres lost", "vision", ("spheres lost",))])
    'The latest full run: joint 2 worst error: 0.005 rad (< 0.15 rad ✓); spheres lost: 0.0 %.'
    """
    parts = []
    for headline in headlines:
        label, values, requirement, _ = headline.cells(result)
        parts.append(f"{label}: {values}" + (f" ({requirement})" if requirement else ""))
    return f"The latest {result.mode} run: " + "; ".join(parts) + "."

def find_block(lines, start=START, end=END):
    """Where the generated block is: the indices of its ``start`` and ``end`` lines.

    Parameters
    ----------
    lines : list of str
        The page's lines.
    start, end : str
        The block's markers (default: the table's, :data:`START` and :data:`END`).

    Returns
    -------
    (int, int)

    Raises
    ------
    ValueError
        If ``lines`` do not hold exactly one ``start`` line followed by one ``end``.

    >>> find_block(["# Title", START, "| a |", END, "more"])
    (1, 3)
    >>> find_block(["# Title", "no table here"])  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: the page must hold one '<!-- bench:start -->' line and, after it, ... got 0 and 0
    """
    starts = [i for i, line in enumerate(lines) if line.strip() == start]
    ends = [i for i, line in enumerate(lines) if line.strip() == end]
    if len(starts) != 1 or len(ends) != 1 or ends[0] < starts[0]:
        raise ValueError(f"the page must hold one {start!r} line and, after it, one {end!r} "
                         f"line; got {len(starts)} and {len(ends)}")
    return starts[0], ends[0]


def blocks(lines):
    """The generated blocks that ``lines`` hold: ``(start, end)`` marker pairs, table first.

    Raises
    ------
    ValueError
        If ``lines`` hold neither block, or one block's markers are not one pair
        (:func:`find_block`).

    >>> blocks(["# README", SUMMARY_START, "old line", SUMMARY_END])
    [('<!-- bench:summary:start -->', '<!-- bench:summary:end -->')]
    """
    held = [(start, end) for start, end in ((START, END), (SUMMARY_START, SUMMARY_END))
            if any(line.strip() in (start, end) for line in lines)]
    if not held:
        raise ValueError(f"the page must hold a table between {START!r} and {END!r}, or a "
                         f"line between {SUMMARY_START!r} and {SUMMARY_END!r}; got neither")
    for start, end in held:
        find_block(lines, start, end)
    return held


def update_readme(text, result, headlines=HEADLINES):
    """``text`` with the block between :data:`START` and :data:`END` written from ``result``.

    Raises
    ------
    ValueError
        If ``text`` lacks the markers (:func:`find_block`) or ``result`` a row
        (:func:`readme_table`).
    """
    lines = text.split("\n")
    start, end = find_block(lines)
    return "\n".join(lines[:start + 1] + readme_table(result, headlines).split("\n") + lines[end:])


def update_page(text, result, headlines=HEADLINES, summary=SUMMARY):
    """``text`` with each generated block it holds (:func:`blocks`) written from ``result``: the
    table (:func:`readme_table` of ``headlines``), the line (:func:`summary_line` of ``summary``).

    Raises
    ------
    ValueError
        If ``text`` holds no block (:func:`blocks`) or ``result`` lacks a row.

    >>> from ivrkit.bench.results import BenchResult, Row, Section
    >>> result = BenchResult("bench", "full", {}, [Section("tick", "Tick", [Row("t", 2.0, "x")])])
    >>> update_page(f"# Title\\n{SUMMARY_START}\\nold\\n{SUMMARY_END}", result,
    ...             summary=[Headline("the tick", "tick", ("t",))]).split("\\n")[2]
    'The latest full run: the tick: 2.00 x.'
    """
    lines = text.split("\n")
    for start, end in blocks(lines):
        first, last = find_block(lines, start, end)
        block = (readme_table(result, headlines) if start == START
                 else summary_line(result, summary))
        lines = lines[:first + 1] + block.split("\n") + lines[last:]
    return "\n".join(lines)


def write_readme(path, result, headlines=HEADLINES, summary=SUMMARY):
    """Rewrite the page at ``path`` with the blocks it holds written from ``result`` (see
    :func:`update_page`); the rest of the file is left as it is."""
    path = Path(path)
    path.write_text(update_page(path.read_text(encoding="utf-8"), result, headlines, summary),
                    encoding="utf-8")


def _values(rows):
    units = {row.unit for row in rows}
    if len(units) == 1 and "" not in units:
        unit = units.pop()
        return " / ".join(row.text().removesuffix(f" {unit}") for row in rows) + f" {unit}"
    return " / ".join(row.text() for row in rows)


def _requirement(rows):
    """The rows' shared requirement with ✓ if every row it applies to meets it, ✗ if one does
    not; where it applies to some of the values only, which ones (``"second: > 100 ✓"``).

    >>> from ivrkit.bench.results import Row
    >>> _requirement([Row("a", 1.0, "x"), Row("b", 120.0, "", limit=100.0, below=False)])
    'second: > 100 ✓'
    """
    limited = [row for row in rows if row.limit is not None]
    limits = {(row.limit, row.below, row.unit) for row in limited}
    if not limits:
        return ""
    if len(limits) > 1:
        return "; ".join(row.requirement() for row in limited)
    meets = [row.meets for row in limited]
    mark = " ✗" if False in meets else (" ✓" if all(meets) else "")
    text = limited[0].requirement().rstrip(" ✓✗") + mark
    if len(limited) < len(rows):
        which = " and ".join(_ORDINALS[rows.index(row)] for row in limited)
        text = f"{which}: {text}"
    return text


_ORDINALS = ("first", "second", "third", "fourth", "fifth", "sixth")
