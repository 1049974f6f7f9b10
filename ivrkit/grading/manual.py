"""Manually graded answers: the written parts of a notebook, marked by the instructor.

A solution notebook's written answers are cells in nbgrader's schema that are both a solution
and graded (``"solution": true, "grade": true``, with ``points``). The grader cannot mark them:
each becomes a :class:`ManualMark`, *pending* until the instructor's marks are merged from a CSV
file (``python -m ivrkit grade ... --manual marks.csv``, or onto the last grading without
running it again: ``python -m ivrkit grade --from grades/ --manual marks.csv``) with the columns

    student,notebook,grade_id,points,comment
    s1234567,03_angle_estimation,answer_angle_range,1.5,"right range, no reason given"

one row per answer marked (``comment`` may be empty). ``student`` is the id the grader found
(the gradebook's ``student`` column); ``notebook`` the solution notebook's name or its number
(``03`` or ``3`` for ``03_angle_estimation``); ``grade_id`` a written answer's (the marks table
at the top of each solution notebook lists them, and :func:`check_marks`'s errors do). Every row
is checked before anything is merged, and before any grading starts (:func:`check_marks`): a bad
row raises a ``ValueError`` naming its row and column and what it may be, and nothing is
half-merged.

>>> import nbformat
>>> cell = nbformat.v4.new_markdown_cell("### BEGIN SOLUTION\\nBecause.\\n### END SOLUTION")
>>> cell.metadata["nbgrader"] = {"solution": True, "grade": True, "points": 2,
...                              "grade_id": "answer_why", "schema_version": 3}
>>> manual_answers(nbformat.v4.new_notebook(cells=[cell]))
(ManualMark('answer_why', pending of 2),)
"""

import csv
import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

from ivrkit import coursework

#: The columns a marks file must have.
COLUMNS = ("student", "notebook", "grade_id", "points", "comment")


@dataclass(frozen=True)
class ManualMark:
    """One written answer: ``points`` of ``max_points`` once marked (None while pending)."""

    name: str
    max_points: float
    points: float = None
    comment: str = ""

    @property
    def pending(self):
        """True until the instructor's mark is merged."""
        return self.points is None

    def to_dict(self):
        """Return the answer as the JSON object ``--json`` prints."""
        return {"name": self.name, "max_points": self.max_points, "points": self.points,
                "comment": self.comment}

    @classmethod
    def from_dict(cls, data):
        """The inverse of :meth:`to_dict`."""
        return cls(str(data["name"]), float(data["max_points"]),
                   None if data.get("points") is None else float(data["points"]),
                   str(data.get("comment", "")))

    def __repr__(self):
        got = "pending" if self.pending else f"{self.points:g}"
        return f"ManualMark({self.name!r}, {got} of {self.max_points:g})"


def manual_answers(solution):
    """Return the written answers of a solution notebook, pending, in cell order.

    Parameters
    ----------
    solution : nbformat.NotebookNode

    Returns
    -------
    tuple of ManualMark
    """
    answers = []
    for cell in solution.cells:
        meta = coursework.nbgrader_metadata(cell)
        if meta.get("solution") and meta.get("grade") and coursework.grade_id(cell):
            answers.append(ManualMark(coursework.grade_id(cell), float(meta.get("points", 0))))
    return tuple(answers)


def read_marks(path):
    """Read and check an instructor's marks file.

    Parameters
    ----------
    path : str or Path
        A CSV file with the columns :data:`COLUMNS`.

    Returns
    -------
    dict
        ``(student, notebook, grade_id) -> (points, comment, row)``.

    Raises
    ------
    ValueError
        If a column is missing, or a row is incomplete, repeated or has points that are not a
        number >= 0; the message names the file, the row (counting the header as row 1) and the
        column.
    """
    path = Path(path)
    with open(path, newline="", encoding="utf-8-sig") as file:
        reader = csv.DictReader(file)
        missing = [column for column in COLUMNS if column not in (reader.fieldnames or [])]
        if missing:
            raise ValueError(f"{path}: the marks file must have the columns {', '.join(COLUMNS)}; "
                             f"missing {', '.join(missing)}")
        marks = {}
        for row_number, row in enumerate(reader, start=2):
            for column in COLUMNS[:4]:
                if not (row.get(column) or "").strip():
                    raise ValueError(f"{path}, row {row_number}, column {column}: must not be "
                                     f"empty")
            key = tuple(row[column].strip() for column in COLUMNS[:3])
            text = row["points"].strip()
            try:
                points = float(text)
            except ValueError:
                points = math.nan
            if not math.isfinite(points) or points < 0:
                raise ValueError(f"{path}, row {row_number}, column points: must be a number "
                                 f">= 0, got {text!r}")
            if key in marks:
                raise ValueError(f"{path}, row {row_number}: {key[0]}'s {key[2]} in {key[1]} is "
                                 f"marked twice (also in row {marks[key][2]})")
            marks[key] = (points, (row.get("comment") or "").strip(), row_number)
    return marks


def check_marks(marks, course, *, handed_in=None, class_list=None, path="marks"):
    """Check marks against the course before any grading; return them with full notebook names.

    Parameters
    ----------
    marks : dict
        What :func:`read_marks` returned.
    course : ivrkit.grading.course.Course
        The course (:func:`ivrkit.grading.course.read_course`): its notebooks' written answers
        and their points.
    handed_in : set of (str, str), optional
        ``(student, notebook)`` of every submission to be graded; a row naming another is
        refused.
    class_list : sequence of str, optional
        The class's ids; a row naming another student is refused.
    path : str or Path
        The marks file, for the messages.

    Returns
    -------
    dict
        As ``marks``, keyed by ``(student, full notebook name, grade_id)``.

    Raises
    ------
    ValueError
        Naming the row and column: a notebook the course does not have (with the notebooks'
        names), a ``grade_id`` that is not one of its written answers (with theirs), points
        above the answer's, a student not on the class list or without that submission, a row
        that repeats another once the notebook is named in full.

    >>> from ivrkit.grading.course import Course, CourseNotebook
    >>> course = Course((CourseNotebook("03_angles", False, (), (("answer_range", 2.0),)),))
    >>> check_marks({("s1", "03", "answer_range"): (2.0, "", 2)}, course)
    {('s1', '03_angles', 'answer_range'): (2.0, '', 2)}
    >>> check_marks({("s1", "03", "answer_rnage"): (2.0, "", 2)}, course)
    Traceback (most recent call last):
    ...
    ValueError: marks, row 2, column grade_id: 03_angles has no written answer 'answer_rnage'; its written answers are answer_range
    """
    checked = {}
    for (student, name, gid), (points, comment, row) in marks.items():
        where = f"{path}, row {row}"
        try:
            notebook = course.find(name)
        except ValueError as error:
            raise ValueError(f"{where}, column notebook: {error}") from None
        answers = dict(notebook.answers)
        if gid not in answers:
            listed = ", ".join(answers) or "none (it has no written answers)"
            raise ValueError(f"{where}, column grade_id: {notebook.name} has no written answer "
                             f"{gid!r}; its written answers are {listed}")
        if points > answers[gid]:
            raise ValueError(f"{where}, column points: {gid} is worth at most "
                             f"{answers[gid]:g}, got {points:g}")
        if class_list is not None and student not in class_list:
            raise ValueError(f"{where}, column student: {student!r} is not on the class list")
        if handed_in is not None and (student, notebook.name) not in handed_in:
            who = sorted(s for s, n in handed_in if n == notebook.name)
            raise ValueError(f"{where}, column student: no submission of {notebook.name} by "
                             f"{student!r} is graded (the students whose {notebook.name} is: "
                             f"{', '.join(who[:20]) or 'none'}{' ...' if len(who) > 20 else ''})")
        key = (student, notebook.name, gid)
        if key in checked:
            raise ValueError(f"{where}: {student}'s {gid} in {notebook.name} is marked twice "
                             f"(also in row {checked[key][2]})")
        checked[key] = (points, comment, row)
    return checked


def apply_marks(grades, marks):
    """Return ``grades`` with the marks merged into their written answers.

    Every row must name a graded submission's answer, with at most its points; otherwise a
    ``ValueError`` names the row, and no grade is changed.

    Parameters
    ----------
    grades : list of NotebookGrade
    marks : str or Path or dict
        The marks file (see :func:`read_marks`), or what :func:`read_marks` or
        :func:`check_marks` returned.

    Returns
    -------
    list of NotebookGrade
    """
    path = marks if not isinstance(marks, dict) else "marks"
    marks = read_marks(marks) if not isinstance(marks, dict) else marks
    answers = {}
    for index, grade in enumerate(grades):
        for answer in grade.answers:
            answers[(grade.student, grade.notebook, answer.name)] = (index, answer)
    for key, (points, _, row) in marks.items():
        where = f"{path}, row {row}"
        if key not in answers:
            known = sorted({(s, n) for s, n, _ in answers})
            raise ValueError(f"{where}: no graded submission has student {key[0]!r}, notebook "
                             f"{key[1]!r} and written answer {key[2]!r} (submissions with "
                             f"written answers: {known[:10]})")
        limit = answers[key][1].max_points
        if points > limit:
            raise ValueError(f"{where}, column points: {key[2]} is worth at most {limit:g}, got "
                             f"{points:g}")
    merged = [list(grade.answers) for grade in grades]
    for key, (points, comment, _) in marks.items():
        index, answer = answers[key]
        position = merged[index].index(answer)
        merged[index][position] = dataclasses.replace(answer, points=points, comment=comment)
    return [dataclasses.replace(grade, answers=tuple(new)) for grade, new in zip(grades, merged)]
