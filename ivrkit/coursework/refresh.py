"""Store the reference outputs that nbval checks: ``python -m ivrkit refresh solutions/*.ipynb``.

nbval (``pytest --nbval-lax``) runs every solution notebook and compares the outputs of the cells
tagged ``nbval-check-output`` (cell metadata, invisible to students) with the outputs stored in
the notebook. This command executes
each notebook in a fresh kernel and stores exactly those outputs; every other output is cleared,
so the solution notebooks stay small and diff well. Run it after changing a marked cell.
"""

import sys
from pathlib import Path

#: The cell tag nbval checks the outputs of (``--nbval-lax``).
TAG = "nbval-check-output"


def refresh_notebook(path, *, timeout=600):
    """Execute one notebook and keep only the outputs of its cells tagged :data:`TAG`.

    Parameters
    ----------
    path : str or Path
        The notebook, executed in its own folder and rewritten in place.
    timeout : float, seconds
        Per-cell limit.

    Returns
    -------
    checked : int
        How many cells now carry reference outputs.

    Raises
    ------
    nbclient.exceptions.CellExecutionError
        If a cell fails: reference outputs come only from a notebook that runs cleanly.
    """
    import nbclient
    import nbformat

    path = Path(path)
    original = nbformat.read(path, as_version=4)
    executed = nbformat.from_dict(original)
    nbclient.NotebookClient(executed, timeout=timeout, kernel_name="python3",
                            resources={"metadata": {"path": str(path.parent)}}).execute()
    checked = 0
    for before, after in zip(original.cells, executed.cells):
        if before.cell_type != "code":
            continue
        if TAG in before.metadata.get("tags", ()):
            # nbval treats a cell with outputs but no execution count as never run.
            before.execution_count = after.execution_count
            before.outputs = [output for output in after.outputs
                              if output.output_type in ("stream", "execute_result")
                              and output.get("name", "stdout") != "stderr"]
            checked += 1
        else:
            before.execution_count = None
            before.outputs = []
    nbformat.write(original, path)
    return checked


def add_arguments(parser):
    """Arguments of ``python -m ivrkit refresh``."""
    parser.add_argument("notebooks", nargs="+", type=Path, help="solution notebooks to refresh")
    parser.add_argument("--timeout", type=float, default=600, help="per-cell limit, seconds")


def run(args):
    """Refresh each notebook; report how many checked cells each has."""
    for path in args.notebooks:
        if not path.is_file():
            print(f"ivrkit refresh: no such notebook: {path}", file=sys.stderr)
            return 2
        print(f"{path}: {refresh_notebook(path, timeout=args.timeout)} checked cell(s)")
    return 0
