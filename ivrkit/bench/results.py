"""The benchmark's results as data, and their two printed forms: a Markdown table and JSON.

A benchmark is a list of :class:`Section` (vision, the FK table, control, speed, ...), each a list
of :class:`Row`: one measured number with its unit, what the student report found for the same
quantity, and the course's requirement where there is one. A row whose quantity the run could
not see (the red sphere not located in one of the FK table's configurations) keeps its place with
``value=None`` and a note saying why. A run saved as JSON (:func:`to_json`) reads back as the same
:class:`BenchResult` (:func:`from_json`), so its tables can be printed again without measuring.

>>> row = Row("joint 2 RMSE", 0.03, "rad", report="fig. 1 (plot only)", limit=0.15)
>>> row.meets, row.text()
(True, '0.030 rad')
"""

import json
import math
import os
import platform
from dataclasses import asdict, dataclass, field, fields
from importlib import metadata

#: Packages whose versions the machine section lists.
PACKAGES = ("ivrkit", "numpy", "pybullet", "opencv-python-headless", "sympy", "nbclient")


@dataclass(frozen=True)
class Row:
    """One measured quantity.

    Parameters
    ----------
    name : str
        What was measured, e.g. ``"joint 2 RMSE"``.
    value : float or None
        The measurement, or None if it could not be made (``note`` says why).
    unit : str
        Unit of ``value`` (``"m"``, ``"rad"``, ``"ms"``, ``"x"`` for ratios, ``""``).
    report : str
        The student report's figure for the same quantity, as text (``""`` if it has none).
    limit : float or None
        The requirement: ``value`` must be below ``limit`` (or above it if ``below=False``).
    below : bool
        Direction of ``limit``.
    note : str
        How it was measured, or why it is missing.
    details : dict
        Further numbers (e.g. the best of N timings), kept in the JSON.
    """

    name: str
    value: float = None
    unit: str = ""
    report: str = ""
    limit: float = None
    below: bool = True
    note: str = ""
    details: dict = field(default_factory=dict)

    @property
    def meets(self):
        """True/False if the row has a requirement and a value, else None."""
        if self.limit is None or self.value is None or not math.isfinite(self.value):
            return None
        return self.value < self.limit if self.below else self.value > self.limit

    def text(self):
        """The value with its unit, as the table shows it (``"n/a"`` if missing).

        >>> Row("x", 1234.5, "ms").text(), Row("y", None).text()
        ('1234 ms', 'n/a')
        """
        if self.value is None:
            return "n/a"
        if self.unit == "%":
            return f"{self.value:.1f} %"
        return f"{_number(self.value)} {self.unit}".strip()

    def requirement(self):
        """The requirement as text with a tick or a cross, ``""`` if there is none.

        >>> Row("tick", 3.1, "x", limit=2.0, below=False).requirement()
        '> 2 x ✓'
        """
        if self.limit is None:
            return ""
        sign = "<" if self.below else ">"
        mark = {True: " ✓", False: " ✗", None: ""}[self.meets]
        return f"{sign} {self.limit:g} {self.unit}".rstrip() + mark


@dataclass(frozen=True)
class Section:
    """A group of rows measured together.

    Parameters
    ----------
    key : str
        Short identifier (``"vision"``, ``"fk"``, ``"control"``, ``"render"``, ...).
    title : str
        Heading, saying what was run (how many samples, which lighting).
    rows : list of Row
    series : dict of str -> array
        Time series behind the rows, for the plot (not printed, not in the JSON).
    """

    key: str
    title: str
    rows: list
    series: dict = field(default_factory=dict, repr=False)

    def __repr__(self):
        return f"Section({self.key!r}, {len(self.rows)} rows)"


@dataclass(frozen=True)
class BenchResult:
    """A whole benchmark run.

    Parameters
    ----------
    command : str
        The command line that produced it.
    mode : {"quick", "full"}
    machine : dict of str -> str
        See :func:`machine_info`.
    sections : list of Section
    seconds : float
        Wall-clock time of the whole run.
    """

    command: str
    mode: str
    machine: dict
    sections: list
    seconds: float = 0.0

    def section(self, key):
        """The section called ``key``, or None."""
        return next((s for s in self.sections if s.key == key), None)

    def __repr__(self):
        return f"BenchResult({self.mode}, {[s.key for s in self.sections]}, {self.seconds:.0f} s)"


def machine_info():
    """Describe the machine and the software the benchmark ran on.

    Returns
    -------
    dict of str -> str
        ``platform``, ``cpu``, ``cores``, ``load`` (1-minute load average, as the machine may be
        shared), ``python`` and one entry per package of :data:`PACKAGES`.

    >>> info = machine_info()
    >>> sorted(info)[:4]
    ['cores', 'cpu', 'ivrkit', 'load']
    """
    info = {"platform": platform.platform(), "cpu": _cpu_model(), "cores": str(os.cpu_count())}
    try:
        info["load"] = " ".join(f"{x:.2f}" for x in os.getloadavg())
    except OSError:
        info["load"] = "unknown"
    info["python"] = platform.python_version()
    for package in PACKAGES:
        try:
            info[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            info[package] = "not installed"
    if info["pybullet"] == "not installed":  # the fork installs the same module
        try:
            info["pybullet"] = f"pybullet-arm64 {metadata.version('pybullet-arm64')}"
        except metadata.PackageNotFoundError:
            pass
    return info


def _cpu_model():
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as cpuinfo:
            for line in cpuinfo:
                if line.startswith("model name"):
                    return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def to_markdown(result):
    """Format a :class:`BenchResult` as Markdown: one table per section, then the machine.

    >>> rows = [Row("joint 2 RMSE", 0.031, "rad", report="fig. 1", limit=0.15)]
    >>> result = BenchResult("python -m ivrkit bench", "full", {"cpu": "x"},
    ...                      [Section("vision", "Vision", rows)])
    >>> print(to_markdown(result))  # doctest: +NORMALIZE_WHITESPACE
    # ivrkit bench (full)
    <BLANKLINE>
    `python -m ivrkit bench` (0 s)
    <BLANKLINE>
    ## Vision
    <BLANKLINE>
    | measure | ivrkit | report | requirement | note |
    |---|---|---|---|---|
    | joint 2 RMSE | 0.031 rad | fig. 1 | < 0.15 rad ✓ |  |
    <BLANKLINE>
    ## Machine
    <BLANKLINE>
    | | |
    |---|---|
    | cpu | x |
    """
    lines = [f"# ivrkit bench ({result.mode})", "",
             f"`{result.command}` ({result.seconds:.0f} s)", ""]
    for section in result.sections:
        lines += [f"## {section.title}", "", "| measure | ivrkit | report | requirement | note |",
                  "|---|---|---|---|---|"]
        for row in section.rows:
            cells = (row.name, row.text(), row.report, row.requirement(), row.note)
            lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
        lines.append("")
    lines += ["## Machine", "", "| | |", "|---|---|"]
    lines += [f"| {key} | {_cell(value)} |" for key, value in result.machine.items()]
    return "\n".join(lines)


def to_json(result):
    """Format a :class:`BenchResult` as a JSON string (rows with values, limits and notes).

    Missing values are ``null``; each row also carries ``meets`` (true, false or null).

    >>> result = BenchResult("bench", "quick", {}, [Section("s", "S", [Row("a", 1.5, "m")])])
    >>> json.loads(to_json(result))["sections"][0]["rows"][0]["value"]
    1.5

    Only the rows are kept, not the time series behind them (:attr:`Section.series`), so a plot
    needs a run, not its JSON.
    """
    sections = []
    for section in result.sections:
        rows = [dict(asdict(row), meets=row.meets) for row in section.rows]
        sections.append({"key": section.key, "title": section.title, "rows": rows})
    document = {"command": result.command, "mode": result.mode, "seconds": result.seconds,
                "machine": result.machine, "sections": sections}
    return json.dumps(_plain(document), indent=2, allow_nan=False)


def from_json(text):
    """Read a :class:`BenchResult` back from :func:`to_json`'s text.

    Parameters
    ----------
    text : str
        JSON as :func:`to_json` writes it.

    Returns
    -------
    BenchResult
        The same rows, values, limits and notes (``meets`` is computed again); no time series.

    Raises
    ------
    ValueError
        If ``text`` is not JSON or lacks a field of a run.

    >>> result = BenchResult("bench", "full", {"cpu": "x"},
    ...                      [Section("s", "S", [Row("a", 1.5, "m", limit=2.0)])], seconds=3.0)
    >>> again = from_json(to_json(result))
    >>> again.sections[0].rows == result.sections[0].rows, to_markdown(again) == to_markdown(result)
    (True, True)
    >>> from_json('{"mode": "full"}')  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    ValueError: a bench run's JSON must have 'command', 'mode', ... and 'seconds', got ['mode']
    """
    document = json.loads(text)
    needed = ("command", "mode", "machine", "sections", "seconds")
    if not isinstance(document, dict) or any(name not in document for name in needed):
        names = ", ".join(repr(name) for name in needed[:-1]) + f" and {needed[-1]!r}"
        got = sorted(document) if isinstance(document, dict) else type(document).__name__
        raise ValueError(f"a bench run's JSON must have {names}, got {got}")
    row_fields = {f.name for f in fields(Row)}
    sections = [Section(section["key"], section["title"],
                        [Row(**{k: v for k, v in row.items() if k in row_fields})
                         for row in section["rows"]])
                for section in document["sections"]]
    return BenchResult(document["command"], document["mode"], document["machine"], sections,
                       seconds=document["seconds"])


def _plain(value):
    """Turn numpy scalars into floats and non-finite floats into None, recursively."""
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(item) for item in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _number(value):
    """Three significant figures, without going to scientific notation for the usual sizes."""
    if not math.isfinite(value):
        return str(value)
    magnitude = abs(value)
    if magnitude >= 100:
        return f"{value:.0f}"
    if magnitude >= 10:
        return f"{value:.1f}"
    if magnitude >= 1:
        return f"{value:.2f}"
    if magnitude >= 0.001 or value == 0:
        return f"{value:.3f}"
    return f"{value:.1e}"


def _cell(text):
    return str(text).replace("|", "\\|").replace("\n", " ")
