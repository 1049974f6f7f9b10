"""Grading, the gather step: one class's grades from the JSON of many ``ivrkit grade`` jobs.

``ivrkit grade`` is one process per machine. A class is spread over machines (or cores) by an
existing runner — GNU parallel, a Slurm job array — each job printing its grades with
``--json``; :func:`read_grades` reads those files back into :class:`NotebookGrade` objects, and
``ivrkit grade --merge json/*.json --out grades/gradebook.csv`` writes the same gradebook and
feedback files that one ``ivrkit grade ... --out`` run over all the submissions would write.

Every file is checked before anything is written: a file that is empty (its job failed), not
JSON, or not a list of grades is refused, naming it; so is a submission graded twice, and two
grades of one notebook against different tests (machines with different ``solutions/``).

Every run that writes a gradebook keeps its grades beside it, in ``grades.json``
(:data:`SAVED`, :func:`saved_text`): the grades as graded (written answers pending), the course
(:class:`ivrkit.grading.course.Course`) and the class list they were graded for. ``ivrkit grade
--from grades/ --manual marks.csv`` reads it back (:func:`read_saved`) and writes the gradebook,
the course totals and the feedback again with the marks merged, without running any kernel;
marked again with a corrected ``marks.csv``, it starts from the same grades.
"""

import json
import math
import os
from pathlib import Path

from dataclasses import dataclass

from ivrkit.coursework import TestResult
from ivrkit.grading.course import Course
from ivrkit.grading.manual import ManualMark
from ivrkit.grading.report import NotebookGrade

_GRADE = {"submission": str, "notebook": str, "score": (int, float), "max_score": (int, float),
          "tests": list, "notes": list, "flags": list, "graded": bool, "sandbox": str}
_TEST = {"name": str, "points": (int, float), "max_points": (int, float), "passed": bool,
         "message": str}


def _check_fields(data, fields, where):
    if not isinstance(data, dict):
        raise ValueError(f"{where} must be a JSON object, got {type(data).__name__}")
    for name, kind in fields.items():
        if name not in data:
            raise ValueError(f"{where} has no {name!r} (was it written by `ivrkit grade "
                             f"--json` of this version?)")
        value = data[name]
        if not isinstance(value, kind) or (kind is not bool and isinstance(value, bool)):
            expected = kind.__name__ if isinstance(kind, type) else "a number"
            raise ValueError(f"{where}: {name!r} must be {expected}, got {value!r}")


def grade_from_dict(data, where="grade"):
    """Return the :class:`NotebookGrade` that ``NotebookGrade.to_dict`` made ``data`` from.

    Raises
    ------
    ValueError
        If a field is missing or of the wrong type, or the score does not add up; the message
        starts with ``where``.

    >>> grade = NotebookGrade("s1.ipynb", "01_x", (TestResult("t", 1.0, 2.0, False, "no"),))
    >>> grade_from_dict(grade.to_dict()) == grade
    True
    >>> grade_from_dict({"submission": "s1.ipynb"}, "json/1.json[0]")
    Traceback (most recent call last):
    ...
    ValueError: json/1.json[0] has no 'notebook' (was it written by `ivrkit grade --json` of this version?)
    """
    _check_fields(data, _GRADE, where)
    tests = []
    for index, test in enumerate(data["tests"]):
        _check_fields(test, _TEST, f"{where} test {index}")
        tests.append(TestResult(test["name"], float(test["points"]), float(test["max_points"]),
                                test["passed"], test["message"]))
    answers = []
    for index, answer in enumerate(data.get("answers", [])):
        _check_fields(answer, {"name": str, "max_points": (int, float), "comment": str},
                      f"{where} answer {index}")
        if answer.get("points") is not None and not isinstance(answer["points"], (int, float)):
            raise ValueError(f"{where} answer {index}: 'points' must be a number or null, got "
                             f"{answer['points']!r}")
        answers.append(ManualMark.from_dict(answer))
    grade = NotebookGrade(data["submission"], data["notebook"], tuple(tests),
                          tuple(map(str, data["notes"])), tuple(map(str, data["flags"])),
                          graded=data["graded"], answers=tuple(answers),
                          option=bool(data.get("option", False)), sandbox=data["sandbox"],
                          student_id=_optional_str(data.get("student_id")),
                          world=str(data.get("world") or ""),
                          world_key=str(data.get("world_key") or ""),
                          skipped=int(data.get("skipped") or 0),
                          seconds=float(data.get("seconds") or 0.0))
    for name, total in (("score", grade.score), ("max_score", grade.max_score)):
        if not math.isclose(data[name], total, abs_tol=1e-9):
            raise ValueError(f"{where}: {name} {data[name]!r} is not the sum of its tests' "
                             f"points ({total:g})")
    return grade


def _optional_str(value):
    return None if value is None else str(value)


def _read(path):
    try:
        text = Path(path).read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as error:
        raise ValueError(f"{path} cannot be read ({error})") from None
    if not text.strip():
        raise ValueError(f"{path} is empty (did its grading job fail? see its log)")
    try:
        data = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{path} is not JSON ({error.msg} at line {error.lineno})") from None
    if isinstance(data, dict) and data.get("format") == FORMAT:
        data = data.get("grades")
    if not isinstance(data, list):
        raise ValueError(f"{path} must hold a list of grades, as `ivrkit grade --json` prints, "
                         f"got a {type(data).__name__}")
    return [grade_from_dict(item, f"{path}[{index}]") for index, item in enumerate(data)]


def read_grades(paths):
    """Read the grades of many ``ivrkit grade --json`` outputs, ordered by submission path.

    Parameters
    ----------
    paths : sequence of str or pathlib.Path
        The JSON files, one per grading job.

    Returns
    -------
    list of NotebookGrade
        Sorted by submission path, as ``submitted/*/*.ipynb`` lists them.

    Raises
    ------
    ValueError
        Naming the file: if one is empty, not JSON or not a list of grades, if a submission
        is in two files (or twice in one), or if two files graded a notebook against
        different tests.

    >>> read_grades([])
    Traceback (most recent call last):
    ...
    ValueError: --merge needs at least one JSON file of grades
    """
    if not paths:
        raise ValueError("--merge needs at least one JSON file of grades")
    seen, tests_of, grades = {}, {}, []
    for path in paths:
        for index, grade in enumerate(_read(path)):
            where = f"{path}[{index}]"
            key = os.path.normpath(grade.submission)
            if key in seen:
                raise ValueError(f"submission {grade.submission!r} is graded twice: in "
                                 f"{seen[key]} and in {where}")
            seen[key] = where
            if grade.graded and grade.tests:
                tests = tuple((test.name, test.max_points) for test in grade.tests)
                first = tests_of.setdefault(grade.notebook, (tests, where))
                if first[0] != tests:
                    raise ValueError(f"{first[1]} and {where} graded {grade.notebook} against "
                                     f"different tests ({list(first[0])} vs {list(tests)}); "
                                     f"did every machine have the same solutions/?")
            grades.append(grade)
    return sorted(grades, key=lambda grade: grade.submission)


#: The file beside the gradebook that keeps a run's grades, course and class list.
SAVED = "grades.json"
#: What ``grades.json`` says it is.
FORMAT = "ivrkit grades 1"


@dataclass(frozen=True)
class Saved:
    """A run's grades as ``grades.json`` keeps them (:func:`read_saved`)."""

    grades: list
    course: Course
    class_list: tuple | None
    gradebook: str
    solutions: str


def saved_text(grades, course, *, class_list=None, gradebook="gradebook.csv", solutions=""):
    """Return ``grades.json``: the grades as graded, the course and the class list, as JSON.

    >>> from ivrkit.grading.course import CourseNotebook
    >>> text = saved_text([], Course((CourseNotebook("01_a", False, (("t", 1.0),)),)))
    >>> json.loads(text)["course"]
    [{'notebook': '01_a', 'option': False, 'tests': [['t', 1.0]], 'answers': []}]
    """
    return json.dumps({"format": FORMAT, "gradebook": str(gradebook), "solutions": str(solutions),
                       "class_list": None if class_list is None else list(class_list),
                       "course": course.to_dict(), "grades": [g.to_dict() for g in grades]},
                      indent=1)


def read_saved(path):
    """Read the grades a run kept: ``path`` is ``grades.json`` or the folder that holds it.

    Returns
    -------
    Saved

    Raises
    ------
    ValueError
        If there is no such file, or it is not what :func:`saved_text` writes; the message
        names it.

    >>> read_saved("no/such/folder")
    Traceback (most recent call last):
    ...
    ValueError: --from: no/such/folder/grades.json does not exist (an `ivrkit grade ... --out no/such/folder/gradebook.csv` run writes it)
    """
    path = Path(path)
    if path.suffix != ".json":
        path = path / SAVED
    if not path.is_file():
        raise ValueError(f"--from: {path} does not exist (an `ivrkit grade ... --out "
                         f"{path.parent / 'gradebook.csv'}` run writes it)")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as error:
        raise ValueError(f"--from: {path} cannot be read ({error})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ValueError(f"--from: {path} is not the grades.json an `ivrkit grade --out` run "
                         f"writes (no \"format\": {FORMAT!r})")
    try:
        course = Course.from_dict(data["course"])
    except (KeyError, TypeError, ValueError) as error:
        raise ValueError(f"--from: {path}: its course cannot be read ({error!r})") from None
    class_list = data.get("class_list")
    return Saved(_read(path), course, None if class_list is None else tuple(class_list),
                 str(data.get("gradebook") or "gradebook.csv"), str(data.get("solutions") or ""))


def check_course(grades, course, solutions):
    """Check that the grades were graded against ``course``'s notebooks and tests.

    Raises
    ------
    ValueError
        Naming the first grade whose notebook the course does not have, or whose tests differ.
    """
    notebooks = {notebook.name: notebook for notebook in course.notebooks}
    for grade in grades:
        if not grade.graded or not grade.notebook:
            continue
        notebook = notebooks.get(grade.notebook)
        tests = tuple((test.name, test.max_points) for test in grade.tests)
        if notebook is None or (grade.tests and tests != notebook.tests):
            raise ValueError(f"{grade.submission} was graded against {grade.notebook}'s tests "
                             f"{list(tests)}, which the solutions in {solutions} "
                             + ("do not have" if notebook is None else
                                f"give as {list(notebook.tests)}")
                             + "; pass the --solutions the grading used")


def add_arguments(parser):
    """Add ``--merge JSON ...`` and ``--from FOLDER`` to the ``grade`` command's parser."""
    parser.add_argument("--from", dest="from_folder", metavar="FOLDER",
                        help="instead of grading, read the grades the last `--out FOLDER/...` "
                             "run kept in FOLDER/grades.json, merge --manual's marks and write "
                             "the gradebook, course totals and feedback again (no kernel runs)")
    parser.add_argument("--merge", nargs="+", metavar="JSON",
                        help="instead of grading, read the grades that `ivrkit grade --json` "
                             "jobs printed into these files, and write them as one run would")
