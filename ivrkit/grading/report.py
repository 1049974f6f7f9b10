"""Grading results and how they are told: the gradebook (CSV) and one feedback file per submission.

The CSV gradebook is written atomically (:func:`write_gradebook`), with one Markdown feedback file
per submission (:func:`write_feedback`). A test's result is :class:`ivrkit.coursework.TestResult`,
shared with the student's :func:`ivrkit.coursework.check_my_work`.
"""

import csv
import io
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework import TestResult  # noqa: F401 (the examples below use it)


@dataclass(frozen=True)
class NotebookGrade:
    """One submission's grade: its tests' results, plus ``notes`` for the student about what
    happened while grading and ``flags`` for the instructor to review. ``sandbox`` says where
    its kernel ran: ``"bubblewrap"``, or ``"none"`` (as the grader's user, with all that user
    can reach; see :mod:`ivrkit.grading.sandbox`)."""

    submission: str
    notebook: str
    tests: tuple
    notes: tuple = ()
    flags: tuple = ()
    graded: bool = True
    sandbox: str = "none"

    @property
    def score(self):
        """Points earned, summed over the tests."""
        return float(sum(test.points for test in self.tests))

    @property
    def max_score(self):
        """Points available, summed over the tests."""
        return float(sum(test.max_points for test in self.tests))

    def to_dict(self):
        """Return the grade as the JSON object ``--json`` prints."""
        return {"submission": self.submission, "notebook": self.notebook, "score": self.score,
                "max_score": self.max_score, "tests": [test.to_dict() for test in self.tests],
                "notes": list(self.notes), "flags": list(self.flags), "graded": self.graded,
                "sandbox": self.sandbox}

    def __repr__(self):
        return (f"NotebookGrade({self.submission!r}, {self.notebook!r}, "
                f"{self.score:g}/{self.max_score:g})")


# --- gradebook and feedback files ------------------------------------------------------------------

def _atomic_write(path, text):
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(prefix=f".{path.name}.", dir=path.parent)
    try:
        with os.fdopen(handle, "w", encoding="utf-8", newline="") as stream:
            stream.write(text)
        os.replace(temporary, path)
    except BaseException:
        os.unlink(temporary)
        raise


def gradebook_columns(grades):
    """Return the gradebook's test columns, ``"notebook:grade_id"``, in notebook then cell order.

    >>> grade = NotebookGrade("s1.ipynb", "01_x", (TestResult("test_a", 1, 1, True, ""),))
    >>> gradebook_columns([grade])
    ['01_x:test_a']
    """
    columns = {}
    for grade in sorted(grades, key=lambda grade: grade.notebook):
        for test in grade.tests:
            columns.setdefault(f"{grade.notebook}:{test.name}", None)
    return list(columns)


def gradebook_text(grades):
    """Return the CSV gradebook: a row a submission, a column a test, then the totals and the
    sandbox its kernel ran in (``none``: unsandboxed).

    >>> grade = NotebookGrade("s1.ipynb", "01_x", (TestResult("test_a", 1, 2, False, "no"),))
    >>> print(gradebook_text([grade]).strip())
    submission,notebook,01_x:test_a,score,max_score,sandbox
    s1.ipynb,01_x,1,1,2,none
    """
    columns = gradebook_columns(grades)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["submission", "notebook", *columns, "score", "max_score", "sandbox"])
    for grade in grades:
        points = {f"{grade.notebook}:{test.name}": f"{test.points:g}" for test in grade.tests}
        writer.writerow([grade.submission, grade.notebook,
                         *(points.get(column, "") for column in columns),
                         f"{grade.score:g}", f"{grade.max_score:g}", grade.sandbox])
    return out.getvalue()


def write_gradebook(grades, path):
    """Write the CSV gradebook to ``path`` atomically (a temporary file, then ``os.replace``)."""
    _atomic_write(path, gradebook_text(grades))


def feedback_text(grade):
    """Return a submission's feedback as Markdown, in words meant for the student.

    >>> grade = NotebookGrade("s1.ipynb", "01_x", (TestResult("test_a", 0, 2, False, "no"),))
    >>> print(feedback_text(grade).splitlines()[0])
    # Feedback on 01_x
    """
    lines = [f"# Feedback on {grade.notebook or 'your notebook'}", "",
             f"Submission: `{grade.submission}`", "",
             f"Score: **{grade.score:g} / {grade.max_score:g}** points", ""]
    if grade.tests:
        lines += ["| test | points | result |", "|---|---|---|"]
        for test in grade.tests:
            result = "passed" if test.passed else test.message.replace("|", "\\|")
            lines.append(f"| `{test.name}` | {test.points:g} / {test.max_points:g} | {result} |")
        lines.append("")
    failed = [test for test in grade.tests if not test.passed]
    if failed:
        lines += ["## What to look at", ""]
        lines += [f"- **{test.name}** ({test.max_points:g} points): {test.message}"
                  for test in failed]
        lines.append("")
    if grade.notes:
        lines += ["## What happened while grading", ""]
        lines += [f"- {note}" for note in grade.notes]
        lines.append("")
    lines += ["Tests include hidden ones you did not see; each test cell's points are earned "
              "when all of its checks pass.", ""]
    return "\n".join(lines)


def feedback_names(grades):
    """Return a unique file stem per submission, from its path (``s1/03_x.ipynb`` -> ``s1__03_x``).

    >>> feedback_names([NotebookGrade("a/s1/03_x.ipynb", "03_x", ()),
    ...                 NotebookGrade("a/s2/03_x.ipynb", "03_x", ())])
    ['s1__03_x', 's2__03_x']
    """
    paths = [Path(grade.submission).with_suffix("") for grade in grades]
    parents = [str(path.parent.resolve()) for path in paths]
    common = Path(os.path.commonpath(parents)) if parents else Path(".")
    names, used = [], set()
    for path in paths:
        relative = path.resolve().relative_to(common)
        name = "__".join(relative.parts) or path.name
        stem, count = name, 1
        while name in used:
            count += 1
            name = f"{stem}_{count}"
        used.add(name)
        names.append(name)
    return names


def write_feedback(grades, folder):
    """Write ``folder/<submission>.md`` for every grade; return the paths written."""
    paths = []
    for grade, name in zip(grades, feedback_names(grades)):
        path = Path(folder) / f"{name}.md"
        _atomic_write(path, feedback_text(grade))
        paths.append(path)
    return paths


