"""Tests for ivrkit.coursework: the release step from solutions/ to notebooks/."""

import copy
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework
from ivrkit.__main__ import main

ROOT = Path(__file__).resolve().parents[2]
TOY = ROOT / "tests" / "fixtures" / "solutions" / "01_toy.ipynb"
REAL_SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))


@pytest.fixture
def toy():
    return nbformat.read(TOY, as_version=4)


def by_id(nb, gid):
    return next(cell for cell in nb.cells if coursework.grade_id(cell) == gid)


def code_cell(source, **nbgrader):
    cell = nbformat.v4.new_code_cell(source)
    if nbgrader:
        cell.metadata["nbgrader"] = {"grade": False, "solution": False, "locked": False,
                                     "schema_version": 3, **nbgrader}
    return cell


def notebook(*cells):
    return nbformat.v4.new_notebook(cells=list(cells))


def test_solution_region_becomes_stub_at_marker_indentation(toy):
    student = coursework.release_notebook(toy, "01_toy.ipynb")
    source = by_id(student, "double").source
    assert source.splitlines() == ["def double(x):", '    """Return 2 x."""',
                                   "    # YOUR CODE HERE", "    raise NotImplementedError()"], (
        f"expected the def line, docstring and an indented stub, got {source!r}")
    assert by_id(student, "answer").source == "# YOUR CODE HERE\nraise NotImplementedError()"


def test_hidden_tests_removed_and_visible_kept(toy):
    student = coursework.release_notebook(toy, "01_toy.ipynb")
    for cell in student.cells:
        assert "HIDDEN" not in cell.source and "BEGIN SOLUTION" not in cell.source, (
            f"markers left in {coursework.grade_id(cell)}: {cell.source!r}")
    assert by_id(student, "test_double").source == "assert close(double(1.0), 2.0)"
    assert "norm([1, 1])" not in by_id(student, "test_norm").source


def test_outputs_and_counts_cleared_metadata_kept(toy):
    executed = copy.deepcopy(toy)
    for cell in executed.cells:
        if cell.cell_type == "code":
            cell.outputs = [nbformat.v4.new_output("stream", text="hi\n")]
            cell.execution_count = 7
            cell.metadata["execution"] = {"iopub.status.busy": "2024-01-01"}
    student = coursework.release_notebook(executed, "01_toy.ipynb")
    for before, after in zip(toy.cells, student.cells):
        assert after.metadata == before.metadata, "release must keep nbgrader metadata as it is"
        if after.cell_type == "code":
            assert after.outputs == [] and after.execution_count is None


def test_release_leaves_its_input_unchanged(toy):
    before = copy.deepcopy(toy)
    coursework.release_notebook(toy)
    assert toy == before


def test_release_writes_same_bytes_every_run(tmp_path):
    first, second = tmp_path / "a", tmp_path / "b"
    coursework.release(TOY.parent, first)
    coursework.release(TOY.parent, second)
    one, two = (first / TOY.name).read_bytes(), (second / TOY.name).read_bytes()
    assert one == two and one.endswith(b"\n")
    result = coursework.release(TOY.parent, first)
    assert result.unchanged == (first / TOY.name,) and not result.written


def test_solution_cell_without_markers_is_replaced_whole():
    nb = notebook(code_cell("x = 1", solution=True, grade_id="x"))
    assert coursework.release_notebook(nb).cells[0].source == (
        "# YOUR CODE HERE\nraise NotImplementedError()")


def test_markdown_answer_and_prose():
    answer = nbformat.v4.new_markdown_cell("Why?\n### BEGIN SOLUTION\nBecause.\n### END SOLUTION")
    answer.metadata["nbgrader"] = {"grade": False, "solution": True, "grade_id": "why",
                                   "schema_version": 3}
    prose = nbformat.v4.new_markdown_cell("Write code between BEGIN SOLUTION and END SOLUTION.")
    student = coursework.release_notebook(notebook(answer, prose))
    assert student.cells[0].source == "Why?\nYOUR ANSWER HERE"
    assert student.cells[1].source == prose.source


@pytest.mark.parametrize("source, message", [
    ("### BEGIN SOLUTION\nx = 1", r"'### BEGIN SOLUTION' on line 1 has no matching "
                                  r"'### END SOLUTION'"),
    ("x = 1\n### END SOLUTION", r"'### END SOLUTION' on line 2 has no matching"),
    ("### BEGIN SOLUTION\n### BEGIN SOLUTION\n### END SOLUTION\n### END SOLUTION",
     r"'### BEGIN SOLUTION' on line 2 is inside the '### BEGIN SOLUTION' region of line 1"),
    ("### BEGIN SOLUTION\n### BEGIN HIDDEN TESTS\n### END HIDDEN TESTS\n### END SOLUTION",
     r"'### BEGIN HIDDEN TESTS' on line 2 is inside"),
    ("x = 1  # BEGIN SOLUTION", r"line 1 mentions a marker but is not a marker line"),
])
def test_broken_markers_name_notebook_and_cell(source, message):
    nb = notebook(code_cell(source, solution=True, grade_id="s"))
    with pytest.raises(ValueError, match=r"^03_bad\.ipynb, cell 0 \(grade_id 's'\): " + message):
        coursework.release_notebook(nb, "03_bad.ipynb")


def test_region_in_the_wrong_kind_of_cell():
    test = code_cell("### BEGIN SOLUTION\nx = 1\n### END SOLUTION", grade=True, locked=True,
                     grade_id="t", points=1)
    with pytest.raises(ValueError, match=r"cell 0 \(grade_id 't'\): a test cell cannot hold"):
        coursework.release_notebook(notebook(test), "nb.ipynb")
    answer = code_cell("### BEGIN HIDDEN TESTS\nx = 1\n### END HIDDEN TESTS", solution=True,
                       grade_id="s")
    with pytest.raises(ValueError, match=r"a solution cell cannot hold a '### BEGIN HIDDEN"):
        coursework.release_notebook(notebook(answer), "nb.ipynb")


@pytest.mark.parametrize("cells, message", [
    ([code_cell("", solution=True, grade_id="a"), code_cell("", solution=True, grade_id="a")],
     r"cell 1 \(grade_id 'a'\): grade_id must be unique, but cell 0 has it too"),
    ([code_cell("assert 1", grade=True, points=1)], r"cell 0: a test cell must have a grade_id"),
    ([code_cell("assert 1", grade=True, points="2", grade_id="t")],
     r"points must be a non-negative number, got '2'"),
])
def test_broken_metadata(cells, message):
    with pytest.raises(ValueError, match=message):
        coursework.release_notebook(notebook(*cells), "nb.ipynb")


def test_check_mode_names_stale_files(tmp_path, capsys):
    out = tmp_path / "notebooks"
    assert main(["release", str(TOY.parent), str(out), "--check"]) == 1
    assert f"stale: {out / TOY.name} is missing" in capsys.readouterr().out
    assert not out.exists(), "--check must write nothing"
    assert main(["release", str(TOY.parent), str(out)]) == 0
    assert main(["release", str(TOY.parent), str(out), "--check"]) == 0
    (out / TOY.name).write_text((out / TOY.name).read_text() + " ")
    assert main(["release", str(TOY.parent), str(out), "--check"]) == 1
    assert f"stale: {out / TOY.name} differs" in capsys.readouterr().out
    assert main(["release", str(TOY.parent), str(out)]) == 0
    (out / "99_orphan.ipynb").write_text("{}")
    assert main(["release", str(TOY.parent), str(out), "--check"]) == 1
    assert "99_orphan.ipynb has no solution notebook" in capsys.readouterr().out


def test_cli_reports_broken_solutions(tmp_path, capsys):
    (tmp_path / "sol").mkdir()
    nb = notebook(code_cell("### BEGIN SOLUTION", solution=True, grade_id="s"))
    nbformat.write(nb, tmp_path / "sol" / "01_x.ipynb")
    assert main(["release", str(tmp_path / "sol"), str(tmp_path / "out")]) == 1
    assert "01_x.ipynb, cell 0 (grade_id 's'): '### BEGIN SOLUTION' on line 1" in (
        capsys.readouterr().err)


@pytest.mark.parametrize("solution", REAL_SOLUTIONS or [pytest.param(None, marks=pytest.mark.skip(
    reason="no solutions/*.ipynb yet"))], ids=lambda path: getattr(path, "name", "none"))
def test_student_notebook_in_sync_with_solution(solution):
    student = ROOT / "notebooks" / solution.name
    assert student.is_file(), (f"{student} is missing; run `python -m ivrkit release solutions "
                               f"notebooks`")
    assert student.read_text(encoding="utf-8") == coursework.released_text(solution), (
        f"{student} differs from what release writes from {solution}; run "
        f"`python -m ivrkit release solutions notebooks`")


def _nbgrader_command():
    """``nbgrader`` as a command: importable here, or named by IVRKIT_NBGRADER; else None."""
    import importlib.util
    import os
    import sys

    if importlib.util.find_spec("nbgrader") is not None:
        return [sys.executable, "-m", "nbgrader"]
    executable = os.environ.get("IVRKIT_NBGRADER")
    return [executable] if executable and Path(executable).is_file() else None


@pytest.mark.skipif(_nbgrader_command() is None, reason=(
    "nbgrader is not installed in this environment (it is optional; set IVRKIT_NBGRADER to an "
    "nbgrader executable in another environment to run this check)"))
@pytest.mark.parametrize("solution", [TOY, *REAL_SOLUTIONS], ids=lambda path: path.name)
def test_nbgrader_generate_assignment_accepts_solution(solution, tmp_path):
    import os
    import subprocess

    command = _nbgrader_command()
    (tmp_path / "source" / "ps").mkdir(parents=True)
    (tmp_path / "source" / "ps" / solution.name).write_bytes(solution.read_bytes())
    # nbgrader runs its database migrations with the `alembic` script installed beside it.
    env = dict(os.environ, PATH=f"{Path(command[0]).parent}{os.pathsep}{os.environ['PATH']}")
    result = subprocess.run([*command, "generate_assignment", "ps", "--create", "--force",
                             f"--CourseDirectory.root={tmp_path}"], cwd=tmp_path, env=env,
                            capture_output=True, text=True, timeout=600)
    released = tmp_path / "release" / "ps" / solution.name
    assert result.returncode == 0 and released.is_file(), result.stderr[-3000:]
    theirs = nbformat.read(released, as_version=4)
    ours = coursework.release_notebook(nbformat.read(solution, as_version=4), solution.name)
    assert [cell.source for cell in theirs.cells] == [cell.source for cell in ours.cells], (
        "nbgrader's student version differs from ivrkit's")
