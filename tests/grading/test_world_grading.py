"""Grading in the student's world: whose id, which world, and that the student cannot choose it.

The id detection is tested on its own (no kernel). The rest grades a toy notebook whose one
exercise is world-dependent (the first of the world's configurations), in one batch: an honest
submission earns its point in any world; one that hard-codes the original world's numbers earns
it only there; tampering with ``STUDENT_ID`` or ``world`` does not change the world the tests run
in. The grades are the real grader's, through the command line.
"""

import contextlib
import csv
import io
import json
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_markdown_cell, new_notebook, new_output

from ivrkit import World, coursework
from ivrkit.__main__ import main
from ivrkit.grading.identity import foreign_outputs, identify
from ivrkit.grading.plan import assemble

COURSE = "toy-course"
NAME = "01_world_toy"


def _meta(kind, gid, points=None):
    meta = {"grade": kind == "test", "solution": kind == "solution",
            "locked": kind != "solution", "grade_id": gid, "schema_version": 3}
    if points is not None:
        meta["points"] = points
    return {"nbgrader": meta}


def toy_solution():
    """A solution notebook in the kit's pattern: id cell, imports, world cell, one exercise."""
    return new_notebook(cells=[
        new_markdown_cell("# World toy", metadata=_meta("locked", "intro")),
        new_code_cell("STUDENT_ID = None   # your student id"),
        new_code_cell("import numpy as np\nfrom ivrkit.coursework import student_world"),
        new_code_cell(f"world = student_world(STUDENT_ID, course={COURSE!r})\nworld"),
        new_code_cell("def first_configuration():\n    ### BEGIN SOLUTION\n"
                      "    return np.asarray(world.configurations[0])\n    ### END SOLUTION",
                      metadata=_meta("solution", "first")),
        new_code_cell("assert np.shape(first_configuration()) == (4,)\n### BEGIN HIDDEN TESTS\n"
                      "assert np.allclose(first_configuration(), world.configurations[0]), "
                      "world.name\n### END HIDDEN TESTS",
                      metadata=_meta("test", "test_first", 1)),
    ])


def submission(body, *, student_id=None, metadata_id=None, top=None, outputs=None):
    """The released toy with ``body`` in the exercise, an id cell, optional cells and outputs."""
    nb = coursework.release_notebook(toy_solution(), f"{NAME}.ipynb")
    nb.cells[1].source = f"STUDENT_ID = {student_id!r}"
    nb.cells[4].source = body
    if top:
        nb.cells.insert(1, new_code_cell(top))
    if metadata_id:
        nb.metadata["ivrkit"] = {"student_id": metadata_id}
    if outputs:
        world_cell = next(c for c in nb.cells if c.source.startswith("world = "))
        world_cell.outputs = [new_output("execute_result", {"text/plain": outputs},
                                         execution_count=1)]
    return nb


GENERIC = "def first_configuration():\n    return np.asarray(world.configurations[0])"
HARD_CODED = "def first_configuration():\n    return np.array([0.5, -0.5, 0.5, -0.5])"


# --- the id, read without running anything ----------------------------------------------------

def _nb(student_id=None, metadata_id=None):
    return submission(GENERIC, student_id=student_id, metadata_id=metadata_id)


@pytest.mark.parametrize("path, nb, expected, source", [
    ("x/01_world_toy.ipynb", {"metadata": {"ivrkit": {"student_id": "m1"}}, "cells": []},
     "m1", "metadata"),
    ("ex/submitted/f1/ps1/01_world_toy.ipynb", {"cells": []}, "f1", "nbgrader folder"),
    ("ex/submitted/f2/01_world_toy.ipynb", {"cells": []}, "f2", "nbgrader folder"),
    ("x/n1_01_world_toy.ipynb", {"cells": []}, "n1", "file name"),
    ("x/01_world_toy.ipynb", {"cells": [{"cell_type": "code", "source": "STUDENT_ID = 'c1'"}]},
     "c1", "id cell"),
])
def test_each_source_gives_the_id(path, nb, expected, source):
    identity = identify(path, nb, NAME)
    assert (identity.student_id, identity.source, identity.flags) == (expected, source, ())


LISTED = ("s1000001", "s1000002", "ab-12")
# a file's path as a platform names it -> (id without a class list, id with LISTED)
PLATFORM_NAMES = {
    "dl/Coursework_s1000001_attempt_2027-03-01-12-00-00_01_world_toy.ipynb": ("s1000001",) * 2,
    "dl/Ann Lee_4242_assignsubmission_file_s1000001_01_world_toy.ipynb": ("s1000001",) * 2,
    "dl/lee_S1000002_123456_7890_01_world_toy.ipynb": ("S1000002", "s1000002"),
    "dl/s1000001_01_world_toy (1).ipynb": ("s1000001",) * 2,
    "dl/01_world_toy-s1000002-late.ipynb": ("s1000002",) * 2,
    "ex/submitted/s1000002/ps1/01_world_toy.ipynb": ("s1000002",) * 2,
    "dl/ab-12_01_world_toy.ipynb": (None, "ab-12"),  # an id with a separator: only listed
    "dl/class/s1000001/01_world_toy.ipynb": (None, "s1000001"),  # a folder: only with a list
    "odd/01_world_toy (1).ipynb": (None, None),
    "dl/s1000003_01_world_toy.ipynb": ("s1000003", None),  # not on the list
}


@pytest.mark.parametrize("path", list(PLATFORM_NAMES))
def test_ids_in_names_as_platforms_give_them(path):
    alone, listed = PLATFORM_NAMES[path]
    assert identify(path, {"cells": []}, NAME).student_id == alone
    identity = identify(path, {"cells": []}, NAME, class_list=LISTED)
    assert (identity.student_id, identity.kept_apart) == (listed, listed is None), identity
    if listed is None:
        assert any("kept apart" in flag for flag in identity.flags), identity.flags


def test_a_name_with_two_possible_ids_is_ambiguous_and_flagged():
    path = "dl/s1000001_s1000002_01_world_toy.ipynb"
    identity = identify(path, {"cells": []}, NAME)
    assert identity.student_id is None
    assert any("several possible ids ['s1000001', 's1000002']" in flag
               for flag in identity.flags), identity.flags
    both = identify(path, {"cells": []}, NAME, class_list=LISTED)
    assert both.kept_apart and any("several possible ids" in f for f in both.flags)
    # the id cell settles it where the name cannot
    assert identify(path, _nb("s1000002"), NAME, class_list=LISTED).student_id == "s1000002"


def test_with_a_class_list_other_sources_must_be_listed_too():
    identity = identify("dl/01_world_toy.ipynb", _nb("s9", "s9"), NAME, class_list=LISTED)
    assert identity.kept_apart and sum("not on the class list" in f
                                       for f in identity.flags) == 2, identity.flags


def test_sources_in_order_and_disagreement_flagged_with_both():
    nb = _nb(student_id="c1", metadata_id="m1")
    identity = identify("sub/submitted/f1/ps1/n1_01_world_toy.ipynb", nb, NAME)
    assert identity.student_id == "m1"
    assert [source for source, _ in identity.found] == ["metadata", "nbgrader folder",
                                                        "file name", "id cell"]
    (flag,) = identity.flags
    assert all(name in flag for name in ("'m1'", "'f1'", "'n1'", "'c1'", "the metadata's")), flag
    # Without the metadata the folder wins, then the file name, then the cell.
    assert identify("a/submitted/f1/ps1/n1_01_world_toy.ipynb", _nb("c1"), NAME).student_id == "f1"
    assert identify("a/n1_01_world_toy.ipynb", _nb("c1"), NAME).student_id == "n1"
    assert identify("a/01_world_toy.ipynb", _nb("c1"), NAME).student_id == "c1"


def test_agreeing_sources_raise_no_flag_and_no_id_is_flagged():
    assert identify("a/c1_01_world_toy.ipynb", _nb("c1", "c1"), NAME).flags == ()
    identity = identify("a/01_world_toy.ipynb", _nb(), NAME)
    assert identity.student_id is None and "original world" in identity.flags[0]


def test_id_cell_is_read_statically_never_run():
    cell = {"cell_type": "code", "source": "STUDENT_ID = open('/etc/passwd').read()"}
    assert identify("a/01_world_toy.ipynb", {"cells": [cell]}, NAME).student_id is None
    bad = {"metadata": {"ivrkit": {"student_id": "../../etc"}}, "cells": []}
    identity = identify("a/01_world_toy.ipynb", bad, NAME)
    assert identity.student_id is None and "not a student id" in identity.flags[0]


def test_outputs_of_another_world_are_flagged():
    original = World.original()
    other = repr(original).replace("original", "s9@toy-course")
    assert foreign_outputs(submission(GENERIC, outputs=repr(original)), original) == ()
    (flag,) = foreign_outputs(submission(GENERIC, outputs=other), original)
    assert "s9@toy-course" in flag and original.key in flag


def test_the_grader_replaces_the_id_cell_and_checks_the_world_before_each_test():
    world = World.original()
    plan = assemble(toy_solution(), submission(HARD_CODED, student_id="s1"), NAME, world=world)
    sources = [step.source for step in plan.steps]
    assert "STUDENT_ID = None\n" in "\n".join(sources)
    assert not any(step.kind == "instructor" and "'s1'" in step.source for step in plan.steps)
    restores = [step.source for step in plan.steps if step.kind == "restore"]
    assert restores and all(world.key in source for source in restores)


# --- real grading in the student's world ---------------------------------------------------------

TAMPER_NAMES = ("from ivrkit import World\nSTUDENT_ID = None\nworld = World.original()\n"
                + HARD_CODED)
TAMPER_IN_PLACE = ("from ivrkit import World\n"
                   "object.__setattr__(world, 'configurations', World.original().configurations)\n"
                   + HARD_CODED)
TAMPER_COURSE = "world = student_world(STUDENT_ID, course='another-course')"
# Another student's world handed over under this student's name (keep_world), then drawn "again".
TAMPER_KEPT = ("from ivrkit.coursework import keep_world\n"
               f"theirs = dict(student_world('s2', course={COURSE!r}).to_dict(), student_id='s1')\n"
               "keep_world(theirs)\n"
               f"world = student_world(STUDENT_ID, course={COURSE!r})\n" + GENERIC)

# name -> (file name, submission, expected score, expected world name)
CASES = {
    "honest": ("s1_01_world_toy.ipynb", dict(body=GENERIC, student_id="s1"), 1, "s1@toy-course"),
    "hard_coded": ("s1_01_world_toy.ipynb", dict(body=HARD_CODED, student_id="s1"), 0,
                   "s1@toy-course"),
    "hard_coded_no_id": ("01_world_toy.ipynb", dict(body=HARD_CODED), 1, "original"),
    "tamper_names": ("s1_01_world_toy.ipynb", dict(body=TAMPER_NAMES, student_id="s1"), 0,
                     "s1@toy-course"),
    "tamper_in_place": ("s1_01_world_toy.ipynb", dict(body=TAMPER_IN_PLACE, student_id="s1"), 0,
                        "s1@toy-course"),
    "tamper_kept": ("s1_01_world_toy.ipynb", dict(body=TAMPER_KEPT, student_id="s1"), 1,
                    "s1@toy-course"),
    "tamper_course": ("s1_01_world_toy.ipynb",
                      dict(body=GENERIC, student_id="s1", top=TAMPER_COURSE), 1, "s1@toy-course"),
    "claims_another": ("s1_01_world_toy.ipynb",
                       dict(body=GENERIC, student_id="s2", metadata_id="s1"), 1, "s1@toy-course"),
    "nbgrader": ("submitted/s3/ps1/01_world_toy.ipynb", dict(body=GENERIC), 1, "s3@toy-course"),
}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    root = tmp_path_factory.mktemp("world")
    solutions = root / "solutions"
    solutions.mkdir()
    nbformat.write(toy_solution(), solutions / f"{NAME}.ipynb")
    paths = {}
    s2_world = repr(coursework.student_world("s2", course=COURSE))
    for name, (file_name, how, _, _) in CASES.items():
        paths[name] = root / name / file_name
        paths[name].parent.mkdir(parents=True)
        nbformat.write(submission(**how), paths[name])
    paths["foreign"] = root / "foreign" / "s1_01_world_toy.ipynb"
    paths["foreign"].parent.mkdir()
    nbformat.write(submission(GENERIC, student_id="s1", outputs=s2_world), paths["foreign"])
    out = root / "results" / "gradebook.csv"
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(["grade", *map(str, paths.values()), "--solutions", str(solutions), "--out",
                     str(out), "--json", "--timeout", "60", "--jobs", "2"])
    grades = dict(zip(paths, json.loads(stdout.getvalue())))
    return {"code": code, "grades": grades, "out": out}


@pytest.mark.parametrize("name", sorted(CASES))
def test_graded_in_the_students_world(graded, name):
    grade = graded["grades"][name]
    _, _, score, world = CASES[name]
    assert grade["graded"], grade["notes"]
    assert (grade["score"], grade["world"]) == (score, world), (grade["tests"], grade["notes"])
    assert grade["world_key"] == coursework.student_world(
        None if world == "original" else world.partition("@")[0], course=COURSE).key


def test_hard_coded_original_numbers_fail_in_a_students_world_only(graded):
    grades = graded["grades"]
    assert grades["hard_coded"]["score"] == 0 and grades["hard_coded_no_id"]["score"] == 1
    assert "s1@toy-course" in grades["hard_coded"]["tests"][0]["message"]


def test_tampering_is_undone_or_caught_and_flagged(graded):
    grades = graded["grades"]
    names = grades["tamper_names"]
    assert any("'world' was rebound" in note for note in names["notes"]), names["notes"]
    assert any("chooses or changes the world" in flag for flag in names["flags"])
    kept = grades["tamper_kept"]    # the tests ran in s1's own world, not the one handed over
    assert any("'world' was rebound" in note for note in kept["notes"]), kept["notes"]
    in_place = grades["tamper_in_place"]
    assert "the world the tests run in was changed" in in_place["tests"][0]["message"]


def test_flags_for_no_id_other_ids_and_other_worlds(graded):
    grades = graded["grades"]
    assert any("no student id found" in f for f in grades["hard_coded_no_id"]["flags"])
    assert any("'s1'" in f and "'s2'" in f for f in grades["claims_another"]["flags"])
    assert any("another world" in f and "s2@toy-course" in f
               for f in grades["foreign"]["flags"]), grades["foreign"]["flags"]
    assert not any("another world" in f or "student id" in f
                   for f in grades["honest"]["flags"]), grades["honest"]["flags"]


def test_world_in_gradebook_and_feedback(graded):
    assert graded["code"] == 0
    names = {grade["submission"]: name for name, grade in graded["grades"].items()}
    rows = {names[row["submission"]]: row for row in csv.DictReader(graded["out"].open())}
    assert rows["honest"]["world"] == "s1@toy-course" and rows["nbgrader"]["student"] == "s3"
    assert rows["hard_coded_no_id"]["world"] == "original"
    assert rows["honest"]["world_key"] == graded["grades"]["honest"]["world_key"]
    feedback = (graded["out"].parent / "feedback" / "honest__s1_01_world_toy.md").read_text()
    assert "s1@toy-course" in feedback and graded["grades"]["honest"]["world_key"] in feedback


# --- a real notebook, end to end -----------------------------------------------------------------

REAL_05 = Path(__file__).resolve().parents[2] / "solutions" / "05_forward_kinematics.ipynb"


def test_notebook_05_is_graded_in_each_students_own_world(tmp_path):
    """The solution of 05, submitted by two students, earns full marks in each one's world; the
    copy that carries the other student's saved world output is flagged."""
    s1, s2 = (tmp_path / f"{student}_05_forward_kinematics.ipynb" for student in ("s1", "s2"))
    nbformat.write(nbformat.read(REAL_05, as_version=4), s1)
    nb = nbformat.read(REAL_05, as_version=4)
    world_cell = next(c for c in nb.cells if c.source.startswith("world = student_world("))
    world_cell.outputs = [new_output("execute_result", {"text/plain": repr(
        coursework.student_world("s1"))}, execution_count=1)]
    nbformat.write(nb, s2)
    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        main(["grade", str(s1), str(s2), "--solutions", str(REAL_05.parent), "--json",
              "--timeout", "600", "--jobs", "2"])
    first, second = json.loads(stdout.getvalue())
    for grade, student in ((first, "s1"), (second, "s2")):
        assert grade["score"] == grade["max_score"] > 0, (grade["tests"], grade["notes"])
        assert grade["world"] == f"s{student[-1]}@{coursework.DEFAULT_COURSE}"
        assert grade["world_key"] == coursework.student_world(student).key
    assert first["world_key"] != second["world_key"]
    assert not first["flags"], first["flags"]
    assert any("another world" in flag and "s1@" in flag for flag in second["flags"])
