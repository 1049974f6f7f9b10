"""Tests of ivrkit.coursework.stages: a later notebook finds the student's earlier function."""

from pathlib import Path

import nbformat
import pytest

from ivrkit.coursework.stages import Stage, find_student_notebook, student_stage

ROOT = Path(__file__).resolve().parents[2]


def _notebook(path, cells):
    """Write a notebook whose ``("solution"|"plain", source)`` cells are given."""
    nb = nbformat.v4.new_notebook()
    for index, (role, source) in enumerate(cells):
        cell = nbformat.v4.new_code_cell(source)
        if role == "solution":
            cell.metadata["nbgrader"] = {"solution": True, "grade": False, "locked": False,
                                         "grade_id": f"cell{index}", "schema_version": 3}
        nb.cells.append(cell)
    nbformat.write(nb, path)
    return path


def reference(x):
    return "reference"


def test_the_students_finished_function_is_used(tmp_path):
    _notebook(tmp_path / "s1234_02_demo.ipynb", [
        ("plain", "import math"),
        ("plain", "raise RuntimeError('a figure cell must never run')"),
        ("solution", "def helper(x):\n    return math.floor(x)\n\ndef stage(x):\n    return helper(x) + 1"),
    ])
    stage = student_stage("02_demo", "stage", reference=reference, folder=tmp_path)
    assert stage.mine and stage(2.5) == 3, stage
    assert stage.label == "your stage"


def test_an_unfinished_function_gives_way_to_the_reference(tmp_path):
    _notebook(tmp_path / "02_demo.ipynb", [
        ("solution", "def stage(x):\n    # YOUR CODE HERE\n    raise NotImplementedError()"),
    ])
    stage = student_stage("02_demo", "stage", reference=reference, folder=tmp_path)
    assert not stage.mine and stage(1) == "reference"
    assert stage.label == "the kit's reference (stage in 02_demo.ipynb is not finished)"


def test_a_missing_notebook_or_function_gives_way_to_the_reference(tmp_path):
    tmp_path = tmp_path / "alone" / "here"  # no folder beside it holds notebooks
    tmp_path.mkdir(parents=True)
    assert student_stage("02_demo", "stage", reference=reference, folder=tmp_path).why == (
        "02_demo not found")
    _notebook(tmp_path / "02_demo.ipynb", [("solution", "def other(x):\n    return x")])
    stage = student_stage("02_demo", "stage", reference=reference, folder=tmp_path)
    assert (stage.mine, stage.why) == (False, "no stage in 02_demo.ipynb")


def test_a_notebook_in_a_folder_beside_this_one_is_found(tmp_path):
    (tmp_path / "ps02").mkdir()
    (tmp_path / "ps03").mkdir()
    path = _notebook(tmp_path / "ps02" / "02_demo.ipynb", [("solution", "def stage(x):\n    return 7")])
    assert find_student_notebook("02_demo", folder=tmp_path / "ps03") == path
    assert find_student_notebook("2_demo", folder=tmp_path / "ps03") is None  # not a separator


def test_an_edited_notebook_is_read_again(tmp_path):
    path = _notebook(tmp_path / "02_demo.ipynb", [("solution", "def stage(x):\n    return 1")])
    assert student_stage("02_demo", "stage", reference=reference, folder=tmp_path)(0) == 1
    _notebook(path, [("solution", "def stage(x):\n    return 22")])
    assert student_stage("02_demo", "stage", reference=reference, folder=tmp_path)(0) == 22


@pytest.mark.parametrize("folder, mine", [("solutions", True), ("notebooks", False)])
@pytest.mark.parametrize("name", ["colour_mask", "closest_point", "locate_spheres"])
def test_real_notebooks_solutions_are_finished_and_released_ones_are_not(folder, mine, name):
    stage = student_stage("02_reconstruction", name, reference=reference, folder=ROOT / folder)
    assert isinstance(stage, Stage) and stage.mine is mine, stage


def test_the_solution_of_02_locates_the_spheres_for_notebook_03():
    import ivrkit

    stage = student_stage("02_reconstruction", "locate_spheres", reference=reference,
                          folder=ROOT / "solutions")
    with ivrkit.Sim(image_size=800) as sim:
        sim.set_joints([0.0, 0.5, -0.4, 0.8])
        located, truth = stage(sim.render(), sim.cameras), sim.truth().spheres
    for colour, centre in truth.items():
        assert located[colour] is not None and abs(located[colour] - centre).max() < 0.05, colour


def test_a_reference_must_be_callable(tmp_path):
    with pytest.raises(TypeError, match="reference must be callable, got int"):
        student_stage("02_demo", "stage", reference=3, folder=tmp_path)


def test_two_loads_with_different_uses_do_not_interfere(tmp_path):
    """Each load gets a namespace of its own: a later load's ``uses`` never reach an earlier
    stage, and the cached notebook keeps none of them."""
    _notebook(tmp_path / "04_demo.ipynb", [
        ("solution", "def helper(x):\n    return closest_point(x)\n\n"
                     "def stage(x):\n    return helper(x) + 1"),
    ])
    first = student_stage("04_demo", "stage", reference=reference, folder=tmp_path,
                          uses={"closest_point": lambda x: 10 * x})
    second = student_stage("04_demo", "stage", reference=reference, folder=tmp_path,
                           uses={"closest_point": lambda x: -x})
    assert (first(2), second(2)) == (21, -1)
    bare = student_stage("04_demo", "stage", reference=reference, folder=tmp_path)
    assert bare.mine
    with pytest.raises(NameError, match="closest_point"):
        bare(2)
    assert first(3) == 31, "a later load changed an earlier stage"
