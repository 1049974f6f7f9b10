"""A student who restarts the kernel and runs only a notebook's last cell is told to run it from the top.

Issue 23's bar, on the real solution notebooks: in a fresh kernel, their last cell
(``check_my_work``) gives the "run it from the top" message and no failed test.
"""

from pathlib import Path

import nbclient
import nbformat
import pytest

SOLUTIONS = Path(__file__).resolve().parents[2] / "solutions"
NOTEBOOKS = sorted(SOLUTIONS.glob("[0-9][0-9]_*.ipynb"))


def _last_cell_alone(path):
    """Run only the last code cell of ``path`` in a fresh kernel; return its text outputs."""
    notebook = nbformat.read(path, as_version=4)
    last = [cell for cell in notebook.cells if cell.cell_type == "code"][-1]
    alone = nbformat.v4.new_notebook(metadata=notebook.metadata)
    alone.cells = [nbformat.from_dict(last)]
    nbclient.NotebookClient(alone, kernel_name="python3", timeout=300,
                            resources={"metadata": {"path": str(path.parent)}}).execute()
    texts = []
    for output in alone.cells[0].outputs:
        texts.append(output.get("text", ""))
        texts.extend(str(value) for value in output.get("data", {}).values())
    return last.source, "\n".join(texts)


def test_every_solution_notebook_is_found():
    assert len(NOTEBOOKS) == 9, [path.name for path in NOTEBOOKS]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda path: path.stem[:2])
def test_the_last_cell_alone_says_run_the_notebook_from_the_top(path):
    source, shown = _last_cell_alone(path)
    assert "check_my_work" in source, source
    assert "Run the notebook from the top" in shown, shown
    assert "not run" in shown and "failed" not in shown.lower(), shown
