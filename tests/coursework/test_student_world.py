"""The notebooks in the student's world: the id cell, ``student_world`` and the earlier stages.

Notebooks 01-09 open with ``STUDENT_ID = None`` as their first code cell, build ``world`` from it,
and take every simulator, signal and table from that world; ``student_stage`` runs an earlier
notebook's cells in the later one's world. Hidden tests may draw motions of their own
(``random_sinusoids``, ``sinusoids``), never the world's signals from ``ivrkit.trajectories``.
"""

import re
from pathlib import Path

import nbformat
import pytest

from ivrkit import World, coursework
from ivrkit.coursework import student_stage, student_world

ROOT = Path(__file__).resolve().parents[2]
IN_WORLDS = [path for path in sorted((ROOT / "solutions").glob("0[1-9]_*.ipynb"))]
#: What a test may take from ivrkit.trajectories: motions of its own, seeded or drawn.
TESTS_OWN_MOTIONS = {"random_sinusoids", "sinusoids"}


def test_none_is_the_original_world_and_ids_are_checked():
    assert student_world(None) == World.original()
    with pytest.raises(TypeError, match="student_id must be a string"):
        student_world(1234567)
    with pytest.raises(ValueError, match="student_id must be letters, digits"):
        student_world("s1 234")
    with pytest.raises(ValueError, match="course must be letters"):
        coursework.course_name("my course")


def test_a_world_handed_over_is_returned_for_its_student_and_course_only():
    theirs = World.for_student("s4242", course="ivr-kept")
    coursework.keep_world(theirs.to_dict())
    assert student_world("s4242", course="ivr-kept") == theirs
    assert student_world("s4242", course="ivr-kept-too").key != theirs.key
    with pytest.raises(ValueError, match="world must be a student's world, got the original"):
        coursework.keep_world(World.original())
    with pytest.raises(TypeError, match="world must be an ivrkit.World or its to_dict"):
        coursework.keep_world("s4242")


def test_course_is_read_from_the_world_cell():
    assert coursework.course_name() == coursework.DEFAULT_COURSE
    assert coursework.course_in_source('world = student_world(STUDENT_ID, course="c-2")') == "c-2"
    assert coursework.course_in_source("world = student_world(STUDENT_ID)") is None


def test_a_students_world_is_theirs_and_the_same_every_time():
    mine = student_world("s1234567", course="ivr-2027")
    assert mine == student_world("s1234567", course="ivr-2027")
    assert mine.name == "s1234567@ivr-2027" and mine.key != World.original().key
    assert mine.key != student_world("s7654321", course="ivr-2027").key


@pytest.mark.parametrize("path", IN_WORLDS, ids=lambda path: path.stem)
def test_notebook_runs_in_the_world_of_its_id_cell(path):
    nb = nbformat.read(path, as_version=4)
    code = [cell.source for cell in nb.cells if cell.cell_type == "code"]
    assert coursework.id_in_source(code[0]) is None and code[0].startswith("STUDENT_ID = None")
    assert any(source.startswith("world = student_world(STUDENT_ID, course=")
               for source in code[:4])
    text = "\n".join(code)
    # The one other world a notebook may show is 07's box in the arm's way, and only where the
    # student has no world of their own: `near = world if world.student_id is not None else ...`.
    for other in set(re.findall(r"ivrkit\.Sim\(world=(\w+)", text)) - {"world"}:
        assert re.search(rf"{other} = world if world\.student_id is not None else", text), \
            f"a Sim outside the world: world={other}"
    assert not re.search(r"ivrkit\.Sim\((?!world=)", text), "a Sim outside the world"
    assert "trajectories." not in text, "signals or paths not from the world"
    for names in re.findall(r"from ivrkit\.trajectories import ([^\n#]+)", text):
        imported = {name.split(" as ")[0].strip() for name in names.split(",")}
        assert imported <= TESTS_OWN_MOTIONS, f"signals not from the world: {sorted(imported)}"
    # (a stand-in made for the open Sim, `reference=standins.sphere_positions(sim)`, nests a call)
    assert not re.search(r"student_stage\((?!(?:[^()]|\([^()]*\))*world=world)", text)
    released = nbformat.read(ROOT / "notebooks" / path.name, as_version=4)
    first = next(cell for cell in released.cells if cell.cell_type == "code")
    assert first.source.startswith("STUDENT_ID = None")


def test_earlier_stage_runs_in_the_later_notebooks_world(tmp_path):
    nb = nbformat.v4.new_notebook(cells=[
        nbformat.v4.new_code_cell("STUDENT_ID = 'someone-else'"),
        nbformat.v4.new_code_cell("world = 'not this one'"),
        nbformat.v4.new_code_cell("def first():\n    return world.configurations[0], STUDENT_ID",
                                  metadata={"nbgrader": {"solution": True, "grade": False,
                                                         "grade_id": "first",
                                                         "schema_version": 3}})])
    nbformat.write(nb, tmp_path / "02_earlier.ipynb")
    world = World.original()
    stage = student_stage("02_earlier", "first", reference=len, folder=tmp_path, world=world)
    assert stage.mine and stage() == (world.configurations[0], None)
    with pytest.raises(TypeError, match="world must be an ivrkit.World"):
        student_stage("02_earlier", "first", reference=len, folder=tmp_path, world="original")


def test_class_list_gives_each_student_notebooks_with_their_id(tmp_path):
    from ivrkit.coursework.kit import write_student_notebooks
    from ivrkit.coursework.worlds import read_class_list
    from ivrkit.grading.identity import identify

    (tmp_path / "class.txt").write_text("s1234567\n\n# tutor\ns7654321\n")
    ids = read_class_list(tmp_path / "class.txt")
    released = ROOT / "notebooks" / "01_sinusoidal_motion.ipynb"
    written = write_student_notebooks([released], tmp_path / "students", ids)
    assert [path.parent.name for path in written] == ids
    for path, student_id in zip(written, ids):
        nb = nbformat.read(path, as_version=4)
        identity = identify(path, nb, "01_sinusoidal_motion")
        assert (identity.student_id, identity.source, identity.flags) == (
            student_id, "metadata", ())
        first = next(cell for cell in nb.cells if cell.cell_type == "code")
        assert coursework.id_in_source(first.source) == student_id
    (tmp_path / "bad.txt").write_text("s1\ns 2\n")
    with pytest.raises(ValueError, match="line 2"):
        read_class_list(tmp_path / "bad.txt")
