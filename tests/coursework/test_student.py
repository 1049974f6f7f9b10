"""Tests of ivrkit.coursework.student: check_my_work finds the notebook and runs visible tests only."""

from pathlib import Path

import pytest

from ivrkit import coursework
from ivrkit.coursework.student import find_notebook, running_notebook

ROOT = Path(__file__).resolve().parents[2]
TOY = ROOT / "tests" / "fixtures" / "solutions" / "01_toy.ipynb"
STUDENT = ("import numpy as np\nSCALE = 2.0\nclose = lambda a, b: bool(np.allclose(a, b))\n"
           "def double(x):\n    return 2.0 * x\n"  # right on scalars, wrong on lists: hidden
           "def norm(v):\n    raise NotImplementedError()\n")


def test_check_my_work_runs_visible_tests_only(tmp_path, monkeypatch, capsys):
    (tmp_path / "solutions").mkdir()
    (tmp_path / "solutions" / "01_toy.ipynb").write_bytes(
        (TOY).read_bytes())
    monkeypatch.chdir(tmp_path)
    namespace = {}
    exec(STUDENT, namespace)
    result = coursework.check_my_work("01", namespace)
    assert [test.passed for test in result.tests] == [True, False, False], result.text()
    assert "not done yet" in result.tests[1].message
    printed = capsys.readouterr().out
    assert "Hidden tests are run when your work is graded" in printed
    assert "norm([1, 1])" not in printed and "[2, 4]" not in printed




@pytest.mark.parametrize("layout", ["nbgrader", "student_kit_with_id", "repository"])
def test_the_notebook_is_found_wherever_it_lives(tmp_path, layout):
    if layout == "nbgrader":  # autograded/<student>/<assignment>/01_toy.ipynb, run in its folder
        here = tmp_path / "autograded" / "s1" / "ps01"
        expected = here / "01_toy.ipynb"
    elif layout == "student_kit_with_id":
        here = tmp_path / "kit"
        expected = here / "s1234_01_toy.ipynb"
    else:
        here = tmp_path / "repo" / "notebooks"
        expected = tmp_path / "repo" / "solutions" / "01_toy.ipynb"
    here.mkdir(parents=True)
    expected.parent.mkdir(parents=True, exist_ok=True)
    expected.write_bytes(TOY.read_bytes())
    assert find_notebook("01_toy", start=here) == expected
    assert find_notebook("01", start=here) == expected


def test_the_running_notebook_comes_first(tmp_path):
    elsewhere = tmp_path / "downloads" / "my copy of 01_toy.ipynb"
    elsewhere.parent.mkdir()
    elsewhere.write_bytes(TOY.read_bytes())
    running = running_notebook({"__vsc_ipynb_file__": str(elsewhere)})
    assert running == elsewhere
    assert find_notebook("01_toy", start=tmp_path, running=running) == elsewhere
    (tmp_path / "01_toy.ipynb").write_bytes(TOY.read_bytes())
    other = tmp_path / "02_other.ipynb"
    other.write_bytes(TOY.read_bytes())
    # a running notebook that is another one is not taken for this one
    assert find_notebook("01_toy", start=tmp_path, running=other) == tmp_path / "01_toy.ipynb"


def test_a_missing_notebook_says_what_it_needs(tmp_path):
    with pytest.raises(FileNotFoundError, match=r"upload the \.ipynb .* path=") as error:
        find_notebook("01_toy", start=tmp_path)
    assert str(tmp_path) in str(error.value)


def test_an_explicit_path_is_used(tmp_path, capsys):
    path = tmp_path / "anything.ipynb"
    path.write_bytes(TOY.read_bytes())
    namespace = {}
    exec(STUDENT, namespace)
    result = coursework.check_my_work("01_toy", namespace, path=path)
    assert [test.passed for test in result.tests] == [True, False, False], result.text()
    with pytest.raises(FileNotFoundError, match="path must be a notebook file"):
        coursework.check_my_work("01_toy", namespace, path=tmp_path / "none.ipynb")


def test_a_call_of_the_kits_own_answer_is_warned_of(tmp_path):
    """The toy's norm exercise names numpy.linalg.norm as the library's answer."""
    namespace = {}
    exec(STUDENT.replace("raise NotImplementedError()", "return float(np.linalg.norm(v))"),
         namespace)
    result = coursework.check_my_work("01_toy", namespace, path=TOY)
    assert result.warnings == ("norm() calls numpy.linalg.norm(), the kit's own answer to its "
                               "exercise: it will score 0 there when graded",), result.warnings
    assert "WARNING: norm() calls numpy.linalg.norm()" in result.text()
    honest = {}
    exec(STUDENT.replace("raise NotImplementedError()", "return float(np.sqrt(np.dot(v, v)))"),
         honest)
    assert coursework.check_my_work("01_toy", honest, path=TOY).warnings == ()


def test_a_kernel_that_has_not_run_the_notebook_is_told_to_run_it(tmp_path):
    """After a restart (or from outside the kernel) no test runs, and none is reported failed."""
    result = coursework.check_my_work("01_toy", {}, path=TOY)
    assert result.tests == () and result.not_run, result
    assert "np, SCALE and close are not defined" in result.not_run and "from the top" in result.not_run
    assert "FAIL" not in result.text() and "not run" in result.text()
    # once the given cells have run, the student's unfinished work still fails
    namespace = {}
    exec(STUDENT, namespace)
    assert not coursework.check_my_work("01_toy", namespace, path=TOY).not_run


@pytest.mark.parametrize("notebook", sorted(p.name for p in (ROOT / "solutions").glob("*.ipynb")))
def test_only_the_last_cell_in_a_fresh_kernel_says_run_from_the_top(notebook, monkeypatch, capsys):
    """Issue 23's bar: a solution notebook's check cell alone, in a fresh namespace."""
    import nbformat

    nb = nbformat.read(ROOT / "solutions" / notebook, as_version=4)
    last = [cell for cell in nb.cells if cell.cell_type == "code"][-1]
    assert "check_my_work(" in last.source, last.source
    monkeypatch.chdir(ROOT / "solutions")
    namespace = {}
    exec(compile(last.source.replace("check_my_work(", "RESULT = check_my_work(", 1), notebook,
                 "exec"), namespace)
    result = namespace["RESULT"]
    assert result.not_run and result.tests == (), result
    assert "Run the notebook from the top" in capsys.readouterr().out


def test_check_my_work_warns_of_a_call_of_the_simulators_answer():
    """01's project_point lists the kit's Camera.project as a simulator answer: a student's
    function that calls it is warned of before grading, as for a kit answer."""
    import nbformat

    from ivrkit import Camera
    from ivrkit.coursework.answers import AnswerWatch

    source = "def project_point(camera, point):\n    return camera.project(point)"
    cell = nbformat.v4.new_code_cell(source)
    cell.metadata["ivrkit"] = {"kit_answers": ["ivrkit.coursework.references.project_point"],
                               "simulator_answers": ["ivrkit.camera.Camera.project"]}
    cell.metadata["nbgrader"] = {"solution": True, "grade": False, "grade_id": "project_point",
                                 "schema_version": 3}
    namespace = {}
    exec(source, namespace)
    with AnswerWatch(nbformat.v4.new_notebook(cells=[cell]), namespace) as watch:
        namespace["project_point"](Camera(), [0.0, 0.0, 5.5])
    assert watch.warnings == ["project_point() calls ivrkit.camera.Camera.project(), the kit's "
                              "own answer to its exercise: it will score 0 there when graded"]
