"""The bench's grading section, on a reduced class: one student submitting notebook 01."""

import shutil
from pathlib import Path

import nbformat
import pytest
from nbformat.v4 import new_code_cell, new_notebook

from ivrkit import bench
from ivrkit.bench import cli
from ivrkit.bench.grading import STUDENTS_PER_HOUR, measure_grading

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = "01_sinusoidal_motion"


def test_the_section_is_wired_in_and_left_out_of_quick():
    assert "grading" in bench.SECTIONS and "grading" in cli.QUICK_SKIPS


def test_one_student_one_notebook_yields_the_rows(tmp_path):
    """The real grader, in the sandbox, on the solution of 01: full marks, and every row."""
    shutil.copy(ROOT / "solutions" / f"{NOTEBOOK}.ipynb", tmp_path)
    section = measure_grading(tmp_path, students=((1, 1),))
    rows = {row.name: row for row in section.rows}
    assert section.key == "grading"
    assert list(rows) == ["grading, seconds per student, --jobs 1",
                          "grading, students per hour, --jobs 1",
                          f"grading {NOTEBOOK}, seconds"]
    per_student = rows["grading, seconds per student, --jobs 1"].value
    per_hour = rows["grading, students per hour, --jobs 1"].value
    assert per_student > 0 and per_hour == pytest.approx(3600.0 / per_student)
    # The notebook's kernels ran within the grader's wall clock.
    assert 0 < rows[f"grading {NOTEBOOK}, seconds"].value <= per_student
    assert "load average" in rows["grading, seconds per student, --jobs 1"].note


def test_the_target_applies_to_two_jobs():
    section = bench.Section("grading", "t", [bench.Row("grading, students per hour, --jobs 2",
                                                       120.0, limit=STUDENTS_PER_HOUR,
                                                       below=False)])
    assert section.rows[0].meets


def test_a_grader_that_fails_a_solution_is_not_timed(tmp_path):
    """A solution whose own test fails: the section raises, naming the notebook."""
    cell = new_code_cell("assert 1 == 2, 'this solution fails its own test'")
    cell.metadata["nbgrader"] = {"grade": True, "solution": False, "locked": True, "points": 1,
                                 "grade_id": "test_fails", "schema_version": 3}
    nbformat.write(new_notebook(cells=[cell]), tmp_path / "01_broken.ipynb")
    with pytest.raises(RuntimeError, match=r"did not give every solution full marks.*01_broken: "
                                           r"0 / 1 \(test_fails"):
        measure_grading(tmp_path, students=((1, 1),))
