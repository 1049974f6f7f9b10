"""Display-only cells: marked in the solutions, checked when the plan is made, left out when
grading, and run after all when a student's cell needs what they bind."""

import ast
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook

from ivrkit import coursework
from ivrkit.grading import grade_submission
from ivrkit.grading.display import FLAG, display_cells, is_display_only, needed
from ivrkit.grading.names import read_names
from ivrkit.grading.plan import assemble

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = sorted((ROOT / "solutions").glob("[0-9][0-9]_*.ipynb"))


def _meta(cell, role, gid=None, points=None):
    meta = {"grade": role == "test", "solution": role == "solution",
            "locked": role != "solution", "schema_version": 3, "grade_id": gid or role}
    if points:
        meta["points"] = points
    cell.metadata["nbgrader"] = meta
    return cell


def _display(cell):
    cell.metadata["ivrkit"] = {FLAG: True}
    return cell


def toy(display_source="import sys\nsys.exit('a display cell ran when grading')",
        test_source="assert double(2) == 4"):
    """A solution: imports, a solution cell, a display cell that must not run, a test."""
    return new_notebook(cells=[
        new_markdown_cell("# Toy"),
        new_code_cell("import numpy as np"),
        _meta(new_code_cell("def double(x):\n    ### BEGIN SOLUTION\n    return 2 * x\n"
                            "    ### END SOLUTION"), "solution", "double"),
        _display(new_code_cell(display_source)),
        _meta(new_code_cell(test_source), "test", "test_double", 1)])


# --- the solutions -------------------------------------------------------------------------------

@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda path: path.stem)
def test_each_solutions_display_cells_bind_nothing_a_later_cell_reads(path):
    """The check the planner makes, over each solution: it raises if a marked cell's names are
    read later; and each solution has display cells to leave out."""
    solution = coursework.read_notebook(path)
    marked = display_cells(solution, path.name)
    assert marked, f"{path.name}: expected display-only cells, got none marked"
    for index in marked:
        cell = solution.cells[index]
        assert coursework.cell_role(cell) in ("plain", "locked"), (path.name, index)
        assert cell.get("outputs") is not None  # outputs kept: nbval still checks them
    plan = assemble(solution, solution, path.name)
    assert len(plan.skipped) == len(marked), (plan.skipped, marked)


@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda path: path.stem)
def test_each_solutions_display_cells_change_nothing_later_cells_read(path):
    """What a display cell reads and a later running cell reads too could be changed in place
    (``sim.step()``); in the solutions it is only ever a module, a builtin, the frozen world or
    a function, which the cell calls but cannot change."""
    import builtins

    solution = coursework.read_notebook(path)
    marked = set(display_cells(solution, path.name))
    code = [(index, coursework.full_source(cell.source)) for index, cell in
            enumerate(solution.cells) if cell.cell_type == "code"]
    modules = {alias.asname or alias.name.partition(".")[0]
               for _, source in code for node in ast.walk(ast.parse(source))
               if isinstance(node, (ast.Import, ast.ImportFrom)) for alias in node.names}
    functions = {node.name for _, source in code for node in ast.walk(ast.parse(source))
                 if isinstance(node, ast.FunctionDef)}
    unchangeable = modules | functions | set(dir(builtins)) | {"world", "STUDENT_ID"}
    for index in sorted(marked):
        reads = read_names(solution.cells[index].source)
        later = set().union(*(read_names(source) for other, source in code
                              if other > index and other not in marked))
        assert not (reads & later) - unchangeable, (
            f"{path.name}, cell {index}: display-only, but a later cell that runs reads "
            f"{sorted((reads & later) - unchangeable)}, which it may change in place")


@pytest.mark.parametrize("path", SOLUTIONS, ids=lambda path: path.stem)
def test_the_flag_is_released_with_the_notebook(path):
    solution = coursework.read_notebook(path)
    released = coursework.release_notebook(solution, path.name)
    assert [is_display_only(c) for c in released.cells] == [
        is_display_only(c) for c in solution.cells]


# --- the check -----------------------------------------------------------------------------------

def test_a_marked_cell_whose_name_a_test_reads_is_refused_by_name():
    nb = toy(display_source="run = [1, 2]", test_source="assert double(len(run)) == 4")
    with pytest.raises(ValueError, match=r"toy\.ipynb, cell 3 is marked display-only .* binds "
                                         r"'run', which toy\.ipynb, cell 4 \(grade_id "
                                         r"'test_double'\) reads"):
        assemble(nb, nb, "toy.ipynb")


def test_a_name_bound_again_before_it_is_read_is_no_dependency():
    nb = toy(display_source="run = [1, 2]", test_source="run = [3]\nassert double(run[0]) == 6")
    assert display_cells(nb, "toy.ipynb") == (3,)


@pytest.mark.parametrize("role", ["solution", "test"])
def test_only_an_instructors_cell_can_be_marked(role):
    cell = _display(_meta(new_code_cell("x = 1"), role, "x", 1))
    with pytest.raises(ValueError, match=f"must mark an instructor's cell .* got a {role} cell"):
        is_display_only(cell, "toy.ipynb, cell 2")


def test_the_flag_must_be_a_bool():
    cell = new_code_cell("plot()")
    cell.metadata["ivrkit"] = {FLAG: "yes"}
    with pytest.raises(ValueError, match="display_only must be true or false, got 'yes'"):
        is_display_only(cell, "toy.ipynb, cell 2")


def test_a_skipped_cell_needed_by_one_that_runs_is_run_with_what_it_needs():
    cells = [("a", "run = demo()"), ("b", "label = run.name"), (None, "print(label)")]
    assert needed(cells, {"a", "b"}) == {"a", "b"}
    assert needed(cells[:2], {"a", "b"}) == set()


@pytest.mark.parametrize("source, reads", [
    ("x = y + 1\nz = x", {"y"}),
    ("with open(p) as f:\n    data = f.read()\nprint(data)", {"open", "p", "print"}),
    ("for t, image in frames:\n    show(image, t)", {"frames", "show"}),
    ("def f(a):\n    return a * k\n", {"k"}),
    ("total = sum(v for v in values)", {"sum", "values"}),
    ("x += 1", {"x"}),
    ("items[0] = 1", {"items"}),
    ("import numpy as np\nnp.zeros(3)", set()),
])
def test_read_names_are_what_a_cell_needs_from_before(source, reads):
    assert read_names(source) == reads


# --- grading -------------------------------------------------------------------------------------

def _grade(tmp_path, solution, submission):
    (tmp_path / "solutions").mkdir()
    nbformat.write(solution, tmp_path / "solutions" / "01_toy.ipynb")
    path = tmp_path / "s1_01_toy.ipynb"
    nbformat.write(submission, path)
    return grade_submission(path, tmp_path / "solutions", timeout=30, sandbox="none")


def test_a_display_cell_is_not_run_when_grading(tmp_path):
    """The display cell would end the kernel; left out, the solution earns full marks, and
    the feedback says a cell was left out."""
    grade = _grade(tmp_path, toy(), toy())
    assert (grade.score, grade.max_score, grade.skipped) == (1, 1, 1), (grade.tests, grade.notes)
    from ivrkit.grading.report import feedback_text
    assert "1 of the notebook's own cells that only draw" in feedback_text(grade)


def test_a_display_cell_a_students_cell_needs_runs(tmp_path):
    """A cell the student added reads the display cell's name: the planner runs that cell, so
    the student's code sees what it saw in their notebook."""
    solution = toy(display_source="offset = 0")
    submission = toy(display_source="offset = 0")
    submission.cells[2].source = "def double(x):\n    return 2 * x + offset"
    submission.cells.insert(4, new_code_cell("offset = offset"))
    grade = _grade(tmp_path, solution, submission)
    assert (grade.score, grade.skipped) == (1, 0), (grade.tests, grade.notes)
