"""Gradescope's ``results.json`` from the grades of one submission's notebooks.

The format is Gradescope's autograder specification
(https://gradescope-autograders.readthedocs.io/en/latest/specs/): a top-level ``score`` and
``output``, and ``tests``, each with ``name``, ``score``, ``max_score``, ``status``, ``output``
and ``visibility``. Here:

- one test a test cell of the solution notebook (``"01_sinusoidal_motion: test_project_point"``),
  its ``output`` the line the feedback file (:func:`ivrkit.grading.report.feedback_text`) gives
  it: ``passed``, or what failed and why;
- a test cell with hidden tests is ``"after_published"``: its row, score and message are shown
  to the student once the instructor publishes the grades; the others are ``"visible"``;
- the top-level ``score`` counts every required notebook and the best of the options (07, 08,
  09: "do one of"), as the course totals do (:func:`ivrkit.grading.report.students_text`);
- written answers are not scored here: they are Gradescope's manual questions, and the
  ``output`` says which and for how many points;
- what is for the instructor only (flags, the sandbox, worlds, the grades as ``--json`` prints
  them) goes in ``extra_data`` and in ``run_autograder``'s stdout (hidden from students).
"""

from pathlib import Path

from ivrkit import coursework

#: The visibilities Gradescope accepts for a test and for the whole result.
VISIBILITIES = ("hidden", "after_due_date", "after_published", "visible")


def hidden_tests(solution):
    """Return the ``grade_id`` of every test cell of a solution notebook that has hidden tests.

    >>> cell = {"cell_type": "code", "source": "assert 1\\n### BEGIN HIDDEN TESTS\\nassert 2\\n"
    ...         "### END HIDDEN TESTS", "metadata": {"nbgrader": {"grade": True,
    ...         "solution": False, "locked": True, "points": 1, "grade_id": "test_a",
    ...         "schema_version": 3}}}
    >>> hidden_tests({"cells": [cell]})
    {'test_a'}
    """
    found = set()
    for index, cell in enumerate(solution.get("cells", [])):
        if coursework.cell_role(cell) != "test":
            continue
        regions = coursework.split_regions(cell.get("source", ""), f"cell {index}")
        if any(kind == coursework.HIDDEN for kind, _, _ in regions):
            found.add(coursework.grade_id(cell))
    return found


def counted(grades):
    """Return the grades whose points count: every required notebook, the best option.

    >>> from ivrkit.grading.report import NotebookGrade
    >>> from ivrkit.coursework import TestResult
    >>> def nb(name, points, option=False):
    ...     return NotebookGrade(f"{name}.ipynb", name, (TestResult("t", points, 9, False, ""),),
    ...                          option=option)
    >>> [g.notebook for g in counted([nb("01_a", 3), nb("07_x", 4, True), nb("08_y", 6, True)])]
    ['01_a', '08_y']
    """
    options = [grade for grade in grades if grade.option and grade.graded]
    best = max(options, key=lambda grade: grade.score, default=None)
    return [grade for grade in grades if not grade.option or grade is best]


def _notebook_output(grade):
    """What the student reads about one notebook at once (the hidden tests' rows wait)."""
    if not grade.graded:
        return f"## {Path(grade.submission).name}: not graded\n\n" + "\n".join(
            f"- {note}" for note in grade.notes) + "\n"
    lines = [f"## {grade.notebook}", ""]
    if grade.world:
        lines += [f"Graded in the world `{grade.world}` (key `{grade.world_key}`)"
                  + (f", as student `{grade.student_id}`" if grade.student_id else
                     ": no student id was found in your notebook") + ".", ""]
    if grade.notes:
        lines += ["What happened while grading:", ""] + [f"- {note}" for note in grade.notes]
        lines.append("")
    if grade.answers:
        names = ", ".join(f"`{answer.name}` ({answer.max_points:g})" for answer in grade.answers)
        lines += [f"Written answers, marked by hand in this assignment's questions: {names}.",
                  ""]
    return "\n".join(lines)


def results(grades, solutions, *, sandbox="none", why=""):
    """Return ``results.json`` (a dict) for the grades of one submission's notebooks.

    Parameters
    ----------
    grades : sequence of ivrkit.grading.report.NotebookGrade
        The grades of the notebooks the student uploaded.
    solutions : str or pathlib.Path
        The folder of solution notebooks (for which tests are hidden ones).
    sandbox, why : str
        Where the kernels ran and, for ``"none"``, why (:func:`ivrkit.grading.sandbox.choose_sandbox`).

    >>> results([], "solutions")["score"]
    0.0
    """
    tests = []
    for number, grade in enumerate(grades, start=1):
        path = Path(solutions) / f"{grade.notebook}.ipynb"
        hidden = hidden_tests(coursework.read_notebook(path)) if grade.notebook else set()
        if not grade.graded and not grade.tests:
            tests.append({"name": Path(grade.submission).name, "number": str(number),
                          "score": 0.0, "max_score": 0.0, "status": "failed",
                          "output": "; ".join(grade.notes), "visibility": "visible"})
        for index, test in enumerate(grade.tests, start=1):
            tests.append({"name": f"{grade.notebook}: {test.name}",
                          "number": f"{number}.{index}", "score": float(test.points),
                          "max_score": float(test.max_points),
                          "status": "passed" if test.passed else "failed",
                          "output": test.message if not test.passed else "passed",
                          "visibility": "after_published" if test.name in hidden
                          else "visible"})
    parts = [_notebook_output(grade) for grade in grades] or [
        "No notebook (.ipynb) was found in your submission: upload your NN_name.ipynb files."]
    chosen = counted(grades)
    options = [grade.notebook for grade in grades if grade.option and grade.graded]
    if len(options) > 1:
        best = [grade.notebook for grade in chosen if grade.option]
        parts.append(f"You handed in {len(options)} of the options ({', '.join(options)}): the "
                     f"best, {best[0]}, counts.\n")
    parts.append("Tests with hidden checks show their result once grades are published.\n")
    return {"score": float(sum(grade.score for grade in chosen)),
            "output": "\n".join(parts), "output_format": "md",
            "stdout_visibility": "hidden", "tests": tests,
            "extra_data": {"sandbox": sandbox, "no_sandbox_because": why,
                           "grades": [grade.to_dict() for grade in grades]}}


def check_results(data):
    """Raise ValueError unless ``data`` follows Gradescope's ``results.json`` format.

    Checks what Gradescope reads: ``score`` (or a score on every test), each test's ``score``
    and ``max_score`` numbers, ``name`` and ``output`` strings, ``status`` and ``visibility``
    among the documented values.

    >>> check_results({"tests": [{"name": "t", "max_score": 1}]})
    Traceback (most recent call last):
    ...
    ValueError: results.json: test 0 ('t') has no score, and there is no top-level score
    """
    def number(value):
        return isinstance(value, (int, float)) and not isinstance(value, bool)

    if not isinstance(data, dict):
        raise ValueError(f"results.json must be a JSON object, got {type(data).__name__}")
    if "score" in data and not number(data["score"]):
        raise ValueError(f"results.json: score must be a number, got {data['score']!r}")
    for key in ("visibility", "stdout_visibility"):
        if key in data and data[key] not in VISIBILITIES:
            raise ValueError(f"results.json: {key} must be one of {VISIBILITIES}, got "
                             f"{data[key]!r}")
    for index, test in enumerate(data.get("tests", [])):
        where = f"results.json: test {index} ({test.get('name')!r})"
        if "score" not in test and "score" not in data:
            raise ValueError(f"{where} has no score, and there is no top-level score")
        for key in ("score", "max_score"):
            if key in test and not number(test[key]):
                raise ValueError(f"{where}: {key} must be a number, got {test[key]!r}")
        for key in ("name", "output"):
            if key in test and not isinstance(test[key], str):
                raise ValueError(f"{where}: {key} must be a string, got {test[key]!r}")
        if test.get("status", "passed") not in ("passed", "failed"):
            raise ValueError(f"{where}: status must be 'passed' or 'failed', got "
                             f"{test['status']!r}")
        if test.get("visibility", "visible") not in VISIBILITIES:
            raise ValueError(f"{where}: visibility must be one of {VISIBILITIES}, got "
                             f"{test['visibility']!r}")
