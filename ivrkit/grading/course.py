"""The course a class is graded for: which notebooks count, what each is worth, each total.

The course is read from the solution notebooks (:func:`read_course`), never written in code:
each notebook is worth its test cells' points and its written answers' points (nbgrader's
``points``), and a notebook whose metadata says ``"ivrkit": {"option": true}`` is one of the
options. A student's course total (:func:`course_totals`, ``students.csv``) counts every
required notebook and one option, as the original assignment did ("perform ONE of"): a
notebook not handed in counts 0 and is named missing, the better of two options counts, and
the maximum is the same for every student (the required notebooks' and the largest option's).
With a class list every listed student has a row, those who handed in nothing included.

>>> course = Course((CourseNotebook("01_a", False, (("test_a", 4.0),), (("answer_b", 1.0),)),
...                  CourseNotebook("07_x", True, (("test_x", 10.0),))))
>>> course.required_max, course.option_max, course.total_max
(5.0, 10.0, 15.0)
>>> course.find("01").name
'01_a'
"""

import csv
import io
import re
from dataclasses import dataclass
from pathlib import Path

from ivrkit import coursework
from ivrkit.grading.manual import manual_answers


def is_option(solution):
    """Whether a solution notebook is one of the options (``metadata.ivrkit.option``).

    >>> is_option({"metadata": {"ivrkit": {"option": True}}})
    True
    """
    meta = solution.get("metadata", {}).get("ivrkit", {})
    return bool(meta.get("option", False)) if isinstance(meta, dict) else False


@dataclass(frozen=True)
class CourseNotebook:
    """One solution notebook of the course.

    Attributes
    ----------
    name : str
        Its file's stem, e.g. ``"03_angle_estimation"``.
    option : bool
        True for one of the options (a student's best option counts).
    tests : tuple of (str, float)
        ``(grade_id, points)`` of its test cells, in cell order.
    answers : tuple of (str, float)
        ``(grade_id, points)`` of its written answers (marked by hand,
        :mod:`ivrkit.grading.manual`).
    """

    name: str
    option: bool
    tests: tuple = ()
    answers: tuple = ()

    @property
    def max_points(self):
        """All the notebook's points: its tests' and its written answers'."""
        return float(sum(points for _, points in (*self.tests, *self.answers)))

    def to_dict(self):
        """Return the notebook as the JSON object ``grades.json`` keeps."""
        return {"notebook": self.name, "option": self.option,
                "tests": [list(test) for test in self.tests],
                "answers": [list(answer) for answer in self.answers]}

    @classmethod
    def from_dict(cls, data):
        """The inverse of :meth:`to_dict`."""
        return cls(str(data["notebook"]), bool(data["option"]),
                   tuple((str(gid), float(points)) for gid, points in data["tests"]),
                   tuple((str(gid), float(points)) for gid, points in data["answers"]))


@dataclass(frozen=True)
class Course:
    """The course's notebooks, in name order (:class:`CourseNotebook`)."""

    notebooks: tuple

    @property
    def required(self):
        """The notebooks every student must hand in."""
        return tuple(notebook for notebook in self.notebooks if not notebook.option)

    @property
    def options(self):
        """The notebooks of which one counts."""
        return tuple(notebook for notebook in self.notebooks if notebook.option)

    @property
    def required_max(self):
        """The required notebooks' points together."""
        return float(sum(notebook.max_points for notebook in self.required))

    @property
    def option_max(self):
        """What an option is worth (the largest option's points; 0 without options)."""
        return max((notebook.max_points for notebook in self.options), default=0.0)

    @property
    def total_max(self):
        """The course's points: every required notebook and one option."""
        return self.required_max + self.option_max

    def find(self, name):
        """Return the notebook called ``name``: its full name, or its number (``03`` or ``3``).

        Raises
        ------
        ValueError
            If no notebook, or more than one, is called so; the message lists the notebooks.
        """
        found = [notebook for notebook in self.notebooks if notebook.name == name]
        if not found and re.fullmatch(r"\d+", name):
            found = [notebook for notebook in self.notebooks
                     if re.match(r"\d+", notebook.name)
                     and int(re.match(r"\d+", notebook.name).group()) == int(name)]
        if len(found) == 1:
            return found[0]
        names = ", ".join(notebook.name for notebook in self.notebooks)
        if found:
            raise ValueError(f"{name!r} names several notebooks "
                             f"({', '.join(n.name for n in found)}); give the full name")
        raise ValueError(f"no solution notebook is called {name!r}; the notebooks are {names} "
                         f"(the full name, or its number: 03 or 3 for 03_...)")

    def to_dict(self):
        """Return the course as the JSON list ``grades.json`` keeps."""
        return [notebook.to_dict() for notebook in self.notebooks]

    @classmethod
    def from_dict(cls, data):
        """The inverse of :meth:`to_dict`."""
        return cls(tuple(CourseNotebook.from_dict(item) for item in data))


def course_notebook(solution, name):
    """Return the :class:`CourseNotebook` of a solution notebook.

    Parameters
    ----------
    solution : nbformat.NotebookNode
    name : str
        The notebook's name (its file's stem).
    """
    tests = tuple((coursework.grade_id(cell), float(coursework.cell_points(cell)))
                  for cell in solution.cells if coursework.cell_role(cell) == "test")
    answers = tuple((answer.name, answer.max_points) for answer in manual_answers(solution))
    return CourseNotebook(name, is_option(solution), tests, answers)


def read_course(solutions):
    """Read the course from a folder of solution notebooks, checking that it is one.

    Parameters
    ----------
    solutions : str or Path
        The folder (``--solutions``).

    Returns
    -------
    Course

    Raises
    ------
    ValueError
        If ``solutions`` is not a folder, holds no notebooks, or a notebook in it cannot be
        read, has no graded cells, or has solution cells without solution regions (``### BEGIN
        SOLUTION``: the released student notebooks); the message names the folder or the
        notebook.

    >>> read_course("no/such/folder")
    Traceback (most recent call last):
    ...
    ValueError: --solutions must be a folder of solution notebooks, got 'no/such/folder' (no such folder)
    """
    folder = Path(solutions)
    expected = f"--solutions must be a folder of solution notebooks, got '{solutions}'"
    if not folder.is_dir():
        raise ValueError(f"{expected} (no such folder)")
    paths = sorted(folder.glob("*.ipynb"))
    if not paths:
        raise ValueError(f"{expected}: it holds no .ipynb files")
    notebooks = []
    for path in paths:
        try:
            solution = coursework.read_notebook(path)
        except Exception as error:  # noqa: BLE001 - any unreadable notebook is named
            raise ValueError(f"{expected}: {path.name} cannot be read ({error})") from None
        notebook = course_notebook(solution, path.stem)
        if not notebook.tests and not notebook.answers:
            raise ValueError(f"{expected}: {path.name} has no graded cells (nbgrader "
                             f"\"grade\": true)")
        exercises = [cell for cell in solution.cells
                     if coursework.nbgrader_metadata(cell).get("solution")]
        if exercises and not any("BEGIN SOLUTION" in cell.source for cell in exercises):
            raise ValueError(f"{expected}: {path.name} has no solution regions (### BEGIN "
                             f"SOLUTION) in its solution cells, as the released student "
                             f"notebooks have none")
        notebooks.append(notebook)
    return Course(tuple(notebooks))


# --- each student's course total ------------------------------------------------------------

@dataclass(frozen=True)
class StudentTotal:
    """One student's course total.

    Attributes
    ----------
    student : str
    points : dict
        ``notebook name -> total`` of each notebook handed in and graded.
    not_graded : tuple of str
        Notebooks handed in that the grader could not grade (they count 0).
    required : float
        The required notebooks' points, 0 for each not handed in.
    option : str
        The option that counted, or ``""`` when none was handed in.
    option_points : float
    total, total_max : float
    pending : int
        Written answers not marked yet.
    missing : tuple of str
        The required notebooks not handed in, then ``"an option (...)"`` if none was.
    flags : tuple of str
        A notebook handed in more than once (the last by file name counts).
    """

    student: str
    points: dict
    not_graded: tuple
    required: float
    option: str
    option_points: float
    total: float
    total_max: float
    pending: int
    missing: tuple
    flags: tuple


def _option_missing(course):
    return f"an option ({' or '.join(notebook.name for notebook in course.options)})"


def _student_total(student, grades, course):
    by_notebook, flags = {}, []
    for grade in sorted(grades, key=lambda grade: grade.submission):
        by_notebook.setdefault(grade.notebook, []).append(grade)
    for name, handed in by_notebook.items():
        if len(handed) > 1:
            flags.append(f"handed in {name} {len(handed)} times "
                         f"({', '.join(grade.submission for grade in handed)}): the last counts")
    last = {name: handed[-1] for name, handed in by_notebook.items()}
    points = {name: grade.total for name, grade in last.items() if grade.graded}
    not_graded = tuple(name for name, grade in last.items() if not grade.graded)
    required = sum(points.get(notebook.name, 0.0) for notebook in course.required)
    tried = [(points[notebook.name], notebook.name) for notebook in course.options
             if notebook.name in points]
    option_points, option = max(tried, default=(0.0, ""))
    missing = [notebook.name for notebook in course.required if notebook.name not in last]
    if course.options and not any(notebook.name in last for notebook in course.options):
        missing.append(_option_missing(course))
    pending = sum(grade.pending for grade in last.values() if grade.graded)
    return StudentTotal(student, points, not_graded, float(required), option,
                        float(option_points), float(required + option_points), course.total_max,
                        pending, tuple(missing), tuple(flags))


def course_totals(grades, course, class_list=None):
    """Return each student's :class:`StudentTotal`: the listed students in the list's order,
    else every student id found, sorted.

    Grades without a student id (none found, or kept apart) count for no one.

    Parameters
    ----------
    grades : list of ivrkit.grading.NotebookGrade
    course : Course
    class_list : sequence of str, optional

    Returns
    -------
    list of StudentTotal

    >>> course = Course((CourseNotebook("01_a", False, (("t", 10.0),)),
    ...                  CourseNotebook("07_x", True, (("t", 10.0),))))
    >>> [(t.student, t.total, t.total_max, t.missing) for t in course_totals([], course, ["s1"])]
    [('s1', 0.0, 20.0, ('01_a', 'an option (07_x)'))]
    """
    names = {notebook.name for notebook in course.notebooks}
    mine = {}
    for grade in grades:
        if grade.student and grade.notebook in names:
            mine.setdefault(grade.student, []).append(grade)
    students = list(class_list) if class_list is not None else sorted(mine)
    return [_student_total(student, mine.get(student, []), course) for student in students]


def students_text(grades, course, class_list=None):
    """Return the course totals as CSV (``students.csv``): a row a student.

    Columns: ``student``; every notebook's total (empty: not handed in; ``not graded``);
    ``required`` and ``required_max``; ``best_option`` (the option that counted, or ``none
    handed in``), ``option_points``, ``option_max``; ``total`` and ``total_max`` (the same for
    every student); ``pending`` (written answers not marked yet); ``missing`` (what was not
    handed in, ``; ``-separated) and ``flags``.

    >>> from ivrkit.coursework import TestResult
    >>> from ivrkit.grading.report import NotebookGrade
    >>> course = Course((CourseNotebook("01_a", False, (("t", 10.0),)),
    ...                  CourseNotebook("07_x", True, (("t", 10.0),)),
    ...                  CourseNotebook("08_y", True, (("t", 10.0),))))
    >>> def nb(notebook, points):
    ...     return NotebookGrade(f"s1_{notebook}.ipynb", notebook,
    ...                          (TestResult("t", points, 10.0, points == 10, ""),), student_id="s1")
    >>> print(students_text([nb("07_x", 4), nb("08_y", 9)], course, ["s1", "s2"]).strip())
    student,01_a,07_x,08_y,required,required_max,best_option,option_points,option_max,total,total_max,pending,missing,flags
    s1,,4,9,0,10,08_y,9,10,9,20,0,01_a,
    s2,,,,0,10,none handed in,0,10,0,20,0,01_a; an option (07_x or 08_y),
    """
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    names = [notebook.name for notebook in course.notebooks]
    writer.writerow(["student", *names, "required", "required_max", "best_option",
                     "option_points", "option_max", "total", "total_max", "pending", "missing",
                     "flags"])
    for total in course_totals(grades, course, class_list):
        cells = [f"{total.points[name]:g}" if name in total.points else
                 "not graded" if name in total.not_graded else "" for name in names]
        option = total.option or ("" if not course.options else "not graded" if any(
            notebook.name in total.not_graded for notebook in course.options) else
            "none handed in")
        writer.writerow([total.student, *cells, f"{total.required:g}",
                         f"{course.required_max:g}", option, f"{total.option_points:g}",
                         f"{course.option_max:g}", f"{total.total:g}", f"{total.total_max:g}",
                         total.pending, "; ".join(total.missing), " | ".join(total.flags)])
    return out.getvalue()


def course_feedback_text(total, course):
    """Return a student's course total as Markdown, in words meant for the student.

    >>> course = Course((CourseNotebook("01_a", False, (("t", 10.0),)),))
    >>> print(course_feedback_text(course_totals([], course, ["s1"])[0], course))  # doctest: +ELLIPSIS
    # Your course total, s1
    <BLANKLINE>
    Total: **0 / 10** points...
    """
    lines = [f"# Your course total, {total.student}", "",
             f"Total: **{total.total:g} / {total.total_max:g}** points (required notebooks "
             f"{total.required:g} / {course.required_max:g}"
             + (f", option {total.option_points:g} / {course.option_max:g})" if course.options
                else ")") + ".", "", "| notebook | points |", "|---|---|"]
    for notebook in course.required:
        lines.append(f"| {notebook.name} | {_row(total, notebook)} |")
    for notebook in course.options:
        if notebook.name in total.points or notebook.name in total.not_graded:
            counted = " (counts: the better of your options)" if notebook.name == total.option \
                else ""
            lines.append(f"| {notebook.name} (option) | {_row(total, notebook)}{counted} |")
    if course.options and not total.option:
        lines.append(f"| option | none handed in: counts 0 / {course.option_max:g} |")
    lines.append("")
    if total.missing:
        lines += [f"Not handed in, counted as 0: {', '.join(total.missing)}.", ""]
    if total.pending:
        lines += [f"Written answers not marked yet: {total.pending}; the total will rise by what "
                  f"they earn.", ""]
    return "\n".join(lines)


def _row(total, notebook):
    if notebook.name in total.points:
        return f"{total.points[notebook.name]:g} / {notebook.max_points:g}"
    if notebook.name in total.not_graded:
        return f"handed in but not graded (see its feedback): counts 0 / {notebook.max_points:g}"
    return f"not handed in: counts 0 / {notebook.max_points:g}"
