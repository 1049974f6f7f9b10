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

from ivrkit.coursework import TestResult
from ivrkit.grading.manual import ManualMark


@dataclass(frozen=True)
class NotebookGrade:
    """One submission's grade: its tests' results and its written answers' marks, plus
    ``notes`` for the student about what happened while grading and ``flags`` for the
    instructor to review.

    ``score``/``max_score`` count the auto-graded tests; ``manual_score`` the written answers
    marked so far (:mod:`ivrkit.grading.manual`), ``total`` both. ``option`` is True for a
    notebook that is one of the options (its solution's metadata says ``"ivrkit": {"option":
    true}``): a student's course total counts the best of their options
    (:func:`ivrkit.grading.course.course_totals`).
    ``sandbox`` says where its kernel ran: ``"bubblewrap"``, or ``"none"`` (as the grader's
    user, with all that user can reach; see :mod:`ivrkit.grading.sandbox`).
    ``student_id`` is the id the grader found (:mod:`ivrkit.grading.identity`), None when
    none; ``world`` and ``world_key`` the name and key of the :class:`ivrkit.World` its
    tests ran in (empty when it was not graded). ``skipped`` counts the solution's
    display-only cells the grader left out (:mod:`ivrkit.grading.display`), ``seconds`` the
    wall-clock time its kernels took (0 when it was not run).
    """

    submission: str
    notebook: str
    tests: tuple
    notes: tuple = ()
    flags: tuple = ()
    graded: bool = True
    answers: tuple = ()
    option: bool = False
    sandbox: str = "none"
    student_id: str | None = None
    world: str = ""
    world_key: str = ""
    skipped: int = 0
    seconds: float = 0.0

    @property
    def student(self):
        """The student: the id the grader found (:mod:`ivrkit.grading.identity`), else ``""``."""
        return self.student_id or ""

    @property
    def score(self):
        """Points earned, summed over the auto-graded tests."""
        return float(sum(test.points for test in self.tests))

    @property
    def max_score(self):
        """Points available in the auto-graded tests."""
        return float(sum(test.max_points for test in self.tests))

    @property
    def manual_score(self):
        """Points of the written answers marked so far."""
        return float(sum(answer.points for answer in self.answers if not answer.pending))

    @property
    def manual_max(self):
        """Points available in the written answers."""
        return float(sum(answer.max_points for answer in self.answers))

    @property
    def pending(self):
        """How many written answers are not marked yet."""
        return sum(answer.pending for answer in self.answers)

    @property
    def total(self):
        """Auto-graded and marked points together."""
        return self.score + self.manual_score

    @property
    def total_max(self):
        """All the notebook's points."""
        return self.max_score + self.manual_max

    def to_dict(self):
        """Return the grade as the JSON object ``--json`` prints (:func:`ivrkit.grading.merge.grade_from_dict` reads it)."""
        return {"submission": self.submission, "notebook": self.notebook,
                "student": self.student, "graded": self.graded, "score": self.score,
                "max_score": self.max_score, "tests": [test.to_dict() for test in self.tests],
                "answers": [answer.to_dict() for answer in self.answers],
                "manual_score": self.manual_score, "manual_max": self.manual_max,
                "total": self.total, "total_max": self.total_max, "option": self.option,
                "notes": list(self.notes), "flags": list(self.flags), "sandbox": self.sandbox,
                "student_id": self.student_id, "world": self.world,
                "world_key": self.world_key, "skipped": self.skipped,
                "seconds": self.seconds}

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
    """Return the gradebook's test and written-answer columns, ``"notebook:grade_id"``, in
    notebook then cell order (tests first).

    >>> grade = NotebookGrade("s1.ipynb", "01_x", (TestResult("test_a", 1, 1, True, ""),),
    ...                       answers=(ManualMark("answer_b", 2.0),))
    >>> gradebook_columns([grade])
    ['01_x:test_a', '01_x:answer_b']
    """
    columns = {}
    for grade in sorted(grades, key=lambda grade: grade.notebook):
        for item in (*grade.tests, *grade.answers):
            columns.setdefault(f"{grade.notebook}:{item.name}", None)
    return list(columns)


#: The totals at the end of each gradebook row.
TOTALS = ("score", "max_score", "manual_score", "manual_max", "pending", "total", "total_max")


def gradebook_text(grades):
    """Return the CSV gradebook: a row a submission, a column a test or written answer, then
    the totals: auto-graded (``score``), written answers marked (``manual_score``, ``pending``
    still to mark) and both (``total``); then where it ran, in which world, and its ``flags``
    for the instructor to review (`` | ``-separated).

    >>> grade = NotebookGrade("s1_01_x.ipynb", "01_x", (TestResult("test_a", 1, 2, False, "no"),),
    ...                       flags=("starts threads: 'Thread('",),
    ...                       answers=(ManualMark("answer_b", 2.0),), student_id="s1")
    >>> print(gradebook_text([grade]).strip())
    submission,student,notebook,01_x:test_a,01_x:answer_b,score,max_score,manual_score,manual_max,pending,total,total_max,sandbox,world,world_key,flags
    s1_01_x.ipynb,s1,01_x,1,pending,1,2,0,2,1,1,4,none,,,starts threads: 'Thread('
    """
    columns = gradebook_columns(grades)
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["submission", "student", "notebook", *columns, *TOTALS, "sandbox", "world",
                     "world_key", "flags"])
    for grade in grades:
        points = {f"{grade.notebook}:{test.name}": f"{test.points:g}" for test in grade.tests}
        points |= {f"{grade.notebook}:{answer.name}":
                   "pending" if answer.pending else f"{answer.points:g}"
                   for answer in grade.answers}
        totals = [f"{getattr(grade, name):g}" for name in TOTALS]
        writer.writerow([grade.submission, grade.student, grade.notebook,
                         *(points.get(column, "") for column in columns), *totals,
                         grade.sandbox, grade.world, grade.world_key, " | ".join(grade.flags)])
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
    score = f"Score: **{grade.score:g} / {grade.max_score:g}** points"
    if grade.answers:
        waiting = f", {grade.pending} not marked yet" if grade.pending else ""
        score += (f" from the tests; written answers **{grade.manual_score:g} / "
                  f"{grade.manual_max:g}**{waiting}; total **{grade.total:g} / "
                  f"{grade.total_max:g}**")
    lines = [f"# Feedback on {grade.notebook or 'your notebook'}", "",
             f"Submission: `{grade.submission}`", ""]
    if grade.world:
        lines += [f"Graded in the world `{grade.world}` (key `{grade.world_key}`)"
                  + (f", as student `{grade.student_id}`" if grade.student_id else
                     ": no student id was found") + ".", ""]
    lines += [score, ""]
    if grade.tests:
        lines += ["| test | points | result |", "|---|---|---|"]
        for test in grade.tests:
            result = "passed" if test.passed else test.message.replace("|", "\\|")
            lines.append(f"| `{test.name}` | {test.points:g} / {test.max_points:g} | {result} |")
        lines.append("")
    if grade.answers:
        lines += ["## Written answers", "", "| answer | points | comment |", "|---|---|---|"]
        for answer in grade.answers:
            got = "not marked yet" if answer.pending else f"{answer.points:g}"
            comment = answer.comment.replace("|", "\\|").replace("\n", " ")
            lines.append(f"| `{answer.name}` | {got} / {answer.max_points:g} | {comment} |")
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
    if grade.skipped:
        lines += [f"For grading, {grade.skipped} of the notebook's own cells that only draw "
                  f"figures or run demos were not run (the tests call your functions on fresh "
                  f"inputs instead); your own cells are never left out.", ""]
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


