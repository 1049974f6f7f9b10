"""An nbgrader course built from solutions/, end to end: generate, submit, autograde, export,
with the documented ``docs/nbgrader_config.py`` (loaded without an unrecognised-option warning).

nbgrader is optional and heavy, so it lives in an environment of its own: point
``IVRKIT_NBGRADER`` at its ``nbgrader`` executable (``.ci/run`` does). The notebooks run in this
environment's Python, through a ``python3`` kernel spec put first on ``JUPYTER_PATH``, as an
instructor's course would run them in the kit's environment. On CI a missing nbgrader fails.
"""

import csv
import json
import os
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
TOY = ROOT / "tests" / "fixtures" / "solutions" / "01_toy.ipynb"
ASSIGNMENT = "coursework"
#: The course's config file, as the instructors' documentation gives it.
CONFIG = ROOT / "docs" / "nbgrader_config.py"


def _nbgrader():
    named = os.environ.get("IVRKIT_NBGRADER")
    if named:
        return [named]
    if os.environ.get("CI") == "true":
        pytest.fail("IVRKIT_NBGRADER must name an nbgrader executable on CI (see .ci/run)")
    pytest.skip("nbgrader is optional: set IVRKIT_NBGRADER to an nbgrader executable")


def auto_points(path):
    """Points of a notebook's auto-graded test cells."""
    nb = nbformat.read(path, as_version=4)
    return sum(coursework.cell_points(cell) for cell in nb.cells)


@pytest.fixture(scope="module")
def course(tmp_path_factory):
    """A course with every solution notebook (and the toy) as one assignment, two students:
    ``full`` submits the solutions, ``blank`` two released notebooks untouched."""
    command = _nbgrader()
    root = tmp_path_factory.mktemp("course")
    kernels = root / "jupyter" / "kernels" / "python3"
    kernels.mkdir(parents=True)
    (kernels / "kernel.json").write_text(json.dumps({
        "argv": [sys.executable, "-m", "ipykernel_launcher", "-f", "{connection_file}"],
        "display_name": "Python 3 (ivrkit)", "language": "python"}))
    # The documented config file, as it is: the course folder is nbgrader's working folder.
    (root / "nbgrader_config.py").write_bytes(CONFIG.read_bytes())
    notebooks = [*SOLUTIONS, TOY]
    source = root / "source" / ASSIGNMENT
    source.mkdir(parents=True)
    for path in notebooks:
        (source / path.name).write_bytes(path.read_bytes())
    env = dict(os.environ, JUPYTER_PATH=str(root / "jupyter"),
               PATH=f"{Path(command[0]).parent}{os.pathsep}{os.environ['PATH']}")

    def run(*args):
        result = subprocess.run([*command, *args], cwd=root, env=env, capture_output=True,
                                text=True, timeout=1800)
        assert result.returncode == 0, f"nbgrader {' '.join(args)}:\n{result.stderr[-4000:]}"
        refused = [line for line in result.stderr.splitlines() if "not recognized" in line]
        assert refused == [], f"nbgrader {' '.join(args)} refuses {CONFIG}'s options: {refused}"
        return result

    run("db", "assignment", "add", ASSIGNMENT)
    for student in ("full", "blank"):
        run("db", "student", "add", student)
    run("generate_assignment", ASSIGNMENT, "--force")
    for student, folder, handed in (("full", source, notebooks),
                                    ("blank", root / "release" / ASSIGNMENT, notebooks[:1] + [TOY])):
        submitted = root / "submitted" / student / ASSIGNMENT
        submitted.mkdir(parents=True)
        for path in handed:
            (submitted / path.name).write_bytes((folder / path.name).read_bytes())
        (submitted / "timestamp.txt").write_text("2027-01-15 12:00:00.000000 UTC")
    run("autograde", ASSIGNMENT, "--force")
    run("export", "--to", str(root / "grades.csv"))
    return root, notebooks


def test_the_released_assignment_is_ivrkits_release(course):
    root, notebooks = course
    for path in notebooks:
        theirs = nbformat.read(root / "release" / ASSIGNMENT / path.name, as_version=4)
        ours = coursework.release_notebook(nbformat.read(path, as_version=4), path.name)
        assert [c.source for c in theirs.cells] == [c.source for c in ours.cells], path.name


def test_autograde_gives_the_solutions_full_auto_marks_and_blank_notebooks_none(course):
    root, notebooks = course
    with open(root / "grades.csv", newline="") as file:
        rows = {row["student_id"]: row for row in csv.DictReader(file)}
    expected = sum(auto_points(path) for path in notebooks)
    assert float(rows["full"]["raw_score"]) == pytest.approx(expected), (
        f"solutions: expected {expected} auto points, got {rows['full']['raw_score']}")
    assert float(rows["blank"]["raw_score"]) == 0, (
        f"released notebooks: expected 0 points, got {rows['blank']['raw_score']}")


def test_check_my_work_runs_in_the_autograded_notebooks(course):
    """The last cell of every notebook, check_my_work, must not fail inside an nbgrader course."""
    root, notebooks = course
    for path in notebooks:
        graded = nbformat.read(root / "autograded" / "full" / ASSIGNMENT / path.name,
                               as_version=4)
        for cell in graded.cells:
            if cell.cell_type == "code" and "check_my_work(" in cell.source:
                errors = [o for o in cell.get("outputs", []) if o.get("output_type") == "error"]
                assert errors == [], f"{path.name}: check_my_work failed: {errors}"
