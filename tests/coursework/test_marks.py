"""Each solution notebook's marks table says what its cells' nbgrader metadata says.

A notebook opens with a table of its exercises and written answers and a ``**total**`` row whose
first bold number is the notebook's marks: the points of its test cells (auto-graded) and of its
markdown answer cells (``grade`` and ``solution`` true, marked by hand) together. Where the rows
name their cells (``| what | `grade_id` | auto or manual | points |``), each row must match its
cell. Notebooks without such a table are left out.
"""

import re
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
_ROW = re.compile(r"^\|[^|]*\|\s*`(?P<id>[\w-]+)`\s*\|\s*(?P<kind>auto|manual)\s*\|\s*"
                  r"(?P<points>[\d.]+)\s*\|\s*$")
_TOTAL = re.compile(r"^\|\s*\*\*total\*\*\s*\|.*?\*\*(?P<points>[\d.]+)\*\*")


def _table(nb):
    """``({grade_id: (kind, points)}, total)`` from the first markdown cell, or None."""
    first = next((cell for cell in nb.cells if cell.cell_type == "markdown"), None)
    if first is None or "**total**" not in first.source:
        return None
    rows, total = {}, None
    for line in first.source.splitlines():
        if match := _ROW.match(line.strip()):
            rows[match["id"]] = (match["kind"], float(match["points"]))
        elif match := _TOTAL.match(line.strip()):
            total = float(match["points"])
    return rows, total


def _graded(nb):
    """``{grade_id: (kind, points)}`` from the cells' nbgrader metadata."""
    graded = {}
    for cell in nb.cells:
        meta = coursework.nbgrader_metadata(cell)
        if not meta.get("grade"):
            continue
        kind = "manual" if cell.cell_type == "markdown" and meta.get("solution") else "auto"
        graded[meta["grade_id"]] = (kind, float(meta.get("points", 0)))
    return graded


@pytest.mark.parametrize("solution", SOLUTIONS, ids=lambda path: path.name)
def test_the_marks_table_matches_the_graded_cells(solution):
    nb = nbformat.read(solution, as_version=4)
    table = _table(nb)
    if table is None:
        pytest.skip(f"{solution.name} has no marks table yet")
    rows, total = table
    graded = _graded(nb)
    assert total == sum(points for _, points in graded.values()), (
        f"{solution.name}: the total row says {total}, the graded cells add up to "
        f"{sum(points for _, points in graded.values())}")
    if rows:
        assert rows == graded, f"{solution.name}: the marks table and the graded cells differ"


def test_manual_answers_are_nbgrader_answer_cells():
    for solution in SOLUTIONS:
        for cell in nbformat.read(solution, as_version=4).cells:
            meta = coursework.nbgrader_metadata(cell)
            if cell.cell_type == "markdown" and meta.get("solution"):
                assert meta.get("grade") is True and meta.get("locked") is False, (solution, meta)
                assert meta["grade_id"].startswith("answer_") and meta.get("points", 0) > 0
                assert "### BEGIN SOLUTION" in cell.source and "### END SOLUTION" in cell.source


def test_task_2_1_is_worth_15_marks():
    totals = {}
    for solution in SOLUTIONS:
        if solution.name[:2] in ("01", "02", "03"):
            table = _table(nbformat.read(solution, as_version=4))
            if table is None:
                pytest.skip(f"{solution.name} has no marks table yet")
            totals[solution.name] = table[1]
    assert sum(totals.values()) == 15, totals
