"""The benchmark's grading section: how many students an hour this machine grades.

A small class is made in a temporary folder: each student submits the solution notebooks
themselves, in nbgrader's layout (``submitted/<id>/<NN_name>/<NN_name>.ipynb``), so the grader
finds each one's id and grades them in their own world. The class is graded by
``python -m ivrkit grade --json`` in a process of its own, exactly as an instructor runs it: the
real sandbox (``--sandbox auto``: bubblewrap where it works), the solutions' hidden tests,
``--jobs 1`` and then ``--jobs 2``. Every notebook must earn full marks, or the section raises:
a grader that fails a solution is broken, and its speed means nothing.

Rows: seconds per student and students per hour with each ``--jobs`` (the course's target,
100 students an hour, applies to ``--jobs 2``), then each notebook's grading time (its kernels'
wall clock, the median over the students graded with ``--jobs 1``).

>>> measure_grading(names=["no_such_notebook"])
Traceback (most recent call last):
...
FileNotFoundError: names must be notebooks in solutions/, got no_such_notebook.ipynb missing
"""

import json
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from ivrkit.bench.results import Row, Section
from ivrkit.progress import progress_bar

#: The course's target with ``--jobs 2``: students graded an hour.
STUDENTS_PER_HOUR = 100.0

#: The student ids of the benchmark's class; each gets a world of its own. Among them the worlds
#: where the solutions once lost marks (06's loop and velocity tests, 09's spheres behind the box:
#: tests that claimed what did not hold there), so the bench checks they keep full marks.
STUDENT_IDS = ("s9000002", "s9000004", "s9000006", "s9000008")


def measure_grading(solutions="solutions", *, names=None, students=((1, 2), (2, 4)),
                    sandbox="auto", timeout=600.0, progress=False):
    """Grade a class of submissions with ``python -m ivrkit grade``, with each ``--jobs``.

    Parameters
    ----------
    solutions : str or Path
        The solution notebooks: the grader's, and each student's submission.
    names : sequence of str, optional
        Which notebooks (stems) each student submits; all of ``solutions`` by default.
    students : sequence of (int, int)
        ``(jobs, students)`` per run: the class graded ``jobs`` at a time; at most
        ``len(STUDENT_IDS)`` students.
    sandbox : {"auto", "bubblewrap", "none"}
        The grader's ``--sandbox``.
    timeout : float, seconds
        The grader's ``--timeout`` (per cell).
    progress : bool

    Returns
    -------
    Section
        Key ``"grading"``.

    Raises
    ------
    FileNotFoundError
        If a named notebook is not in ``solutions``.
    RuntimeError
        If the grader fails, or any notebook earns less than full marks.
    """
    folder = Path(solutions)
    found = sorted(p.stem for p in folder.glob("[0-9][0-9]_*.ipynb")) if folder.is_dir() else []
    names = list(found if names is None else names)
    missing = [f"{name}.ipynb" for name in names if name not in found]
    if missing or not names:
        raise FileNotFoundError(f"names must be notebooks in {folder}/, got "
                                f"{', '.join(missing) or 'none'} missing")
    rows, per_notebook, loads = [], {}, []
    for jobs, count in progress_bar(list(students), enabled=progress, description="grading"):
        if not 0 < count <= len(STUDENT_IDS):
            raise ValueError(f"students must be between 1 and {len(STUDENT_IDS)}, got {count}")
        seconds, grades, load = _grade_class(folder, names, STUDENT_IDS[:count], jobs, sandbox,
                                             timeout)
        loads.append(load)
        note = (f"{count} students x {len(names)} notebooks, python -m ivrkit grade --jobs "
                f"{jobs} --sandbox {sandbox}; load average {load[0]:.2f} before, "
                f"{load[1]:.2f} after")
        rows.append(Row(f"grading, seconds per student, --jobs {jobs}", seconds / count, "s",
                        note=note, details={"wall_seconds": seconds, "students": count}))
        rows.append(Row(f"grading, students per hour, --jobs {jobs}", 3600.0 * count / seconds,
                        "", limit=STUDENTS_PER_HOUR if jobs == 2 else None, below=False,
                        note=note))
        for grade in grades:
            per_notebook.setdefault(jobs, {}).setdefault(grade["notebook"], []).append(
                grade["seconds"])
    base = min(per_notebook)
    for name in names:
        times = per_notebook[base][name]
        rows.append(Row(f"grading {name}, seconds", statistics.median(times), "s",
                        note=f"its kernels' wall clock, median of {len(times)} students, "
                             f"--jobs {base}",
                        details={f"jobs {jobs}": values[name]
                                 for jobs, values in per_notebook.items()}))
    return Section("grading", f"Grading throughput: {len(names)} solution notebooks as each "
                              f"student's submission, in the sandbox", rows)


def _grade_class(solutions, names, ids, jobs, sandbox, timeout):
    """Grade ``ids`` x ``names``; return (wall seconds, the grades, (load before, after))."""
    with tempfile.TemporaryDirectory(prefix="ivrkit-bench-grading-") as scratch:
        paths = []
        for student in ids:
            for name in names:
                path = Path(scratch) / "submitted" / student / name / f"{name}.ipynb"
                path.parent.mkdir(parents=True)
                path.write_bytes((solutions / f"{name}.ipynb").read_bytes())
                paths.append(str(path))
        command = [sys.executable, "-m", "ivrkit", "grade", *paths, "--solutions",
                   str(solutions.resolve()), "--json", "--jobs", str(jobs), "--sandbox", sandbox,
                   "--timeout", f"{timeout:g}"]
        before = _load()
        start = time.perf_counter()
        process = subprocess.run(command, cwd=scratch, capture_output=True, text=True)
        seconds = time.perf_counter() - start
        after = _load()
    if process.returncode != 0:
        raise RuntimeError(f"python -m ivrkit grade exited {process.returncode}: "
                           f"{process.stderr.strip()[-800:]}")
    grades = json.loads(process.stdout)
    short = [f"{grade['student']} {grade['notebook']}: {grade['score']:g} / "
             f"{grade['max_score']:g} ({_failures(grade)})" for grade in grades
             if not grade["graded"] or not grade["score"] == grade["max_score"] > 0]
    if short or len(grades) != len(paths):
        raise RuntimeError(f"the grader did not give every solution full marks (a broken grader "
                           f"is not timed): {short or f'{len(grades)} grades for {len(paths)}'}")
    return seconds, grades, (before, after)


def _failures(grade):
    failed = [f"{test['name']}: {test['message']}" for test in grade["tests"] if not test["passed"]]
    return "; ".join(failed or grade["notes"])[:300]


def _load():
    try:
        return os.getloadavg()[0]
    except (AttributeError, OSError):  # not on Windows
        return float("nan")
