"""Grading: the solution's display-only cells, which the grader does not run.

Much of a solution notebook's time goes on cells that only draw a figure or run a long demo
(the report's figures over 30 s of simulation) whose results no test reads: marks come from
tests that call the student's functions on fresh inputs. Such a cell says so in its metadata,
``"ivrkit": {"display_only": true}`` (beside nbgrader's, which stays as it is), and the grader
leaves it out. Students, nbval and CI still run every cell; the flag is released with the
notebook (it changes nothing there).

A mark cannot silently change, because a cell is left out only when both hold:

- the solution marks it, and only an instructor's cell can be marked (never a solution or a
  test cell, and never a cell the student wrote: students' cells always run);
- no later cell that runs reads a name the cell binds (:func:`display_cells` checks the
  solution's own cells when the plan is made, and a marked cell that breaks this is an error
  naming the notebook, the cell and the name); when a student's cell (or the student's version
  of a solution cell) needs such a name after all, the planner runs the cell for that submission
  (:func:`ivrkit.grading.plan.assemble`).

What a display cell changes in place (``sim.step()`` on a simulator a later cell uses) is not a
binding; a cell that does that must not be marked. The solutions' display cells draw or record
on simulators, recordings and figures of their own.
"""

from ivrkit import coursework
from ivrkit.grading.names import bound_names, read_names

#: The metadata key, under ``metadata["ivrkit"]``, that marks a cell display-only.
FLAG = "display_only"


def is_display_only(cell, where="cell"):
    """Whether a cell is marked display-only (``metadata.ivrkit.display_only``).

    Raises
    ------
    ValueError
        If the flag is not a bool, or marks a cell that is not an instructor's code cell.

    >>> import nbformat
    >>> cell = nbformat.v4.new_code_cell("plt.show()")
    >>> cell.metadata["ivrkit"] = {"display_only": True}
    >>> is_display_only(cell), is_display_only(nbformat.v4.new_code_cell("x = 1"))
    (True, False)
    """
    value = cell.get("metadata", {}).get("ivrkit", {}).get(FLAG, False)
    if not isinstance(value, bool):
        raise ValueError(f"{where}: metadata ivrkit.{FLAG} must be true or false, got {value!r}")
    if value and cell.get("cell_type") != "code":
        raise ValueError(f"{where}: metadata ivrkit.{FLAG} marks a code cell, got a "
                         f"{cell.get('cell_type')} cell")
    role = coursework.cell_role(cell)
    if value and role not in ("plain", "locked"):
        raise ValueError(f"{where}: metadata ivrkit.{FLAG} must mark an instructor's cell "
                         f"(plain or locked), got a {role} cell: students' cells and tests "
                         f"always run")
    return value


def display_cells(solution, notebook_name="notebook"):
    """Return the indexes of a solution's cells the grader leaves out, checked.

    Parameters
    ----------
    solution : nbformat.NotebookNode
        The solution notebook.
    notebook_name : str
        Its name, for messages.

    Returns
    -------
    tuple of int
        Indexes into ``solution.cells`` of the display-only cells, in order.

    Raises
    ------
    ValueError
        If a marked cell binds a name that a later cell which runs reads (a test, an
        instructor's cell, a solution cell's reference code) before binding it again; the
        message names the notebook, both cells and the name.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in
    ...                                      ("run = demo()", "plot(run)", "assert f(2) == 4")])
    >>> for cell in nb.cells[:2]:
    ...     cell.metadata["ivrkit"] = {"display_only": True}
    >>> display_cells(nb, "01_x.ipynb")
    (0, 1)
    >>> nb.cells[2].source = "assert f(run) == 4"
    >>> display_cells(nb, "01_x.ipynb")
    Traceback (most recent call last):
    ...
    ValueError: 01_x.ipynb, cell 0 is marked display-only (metadata ivrkit.display_only) but binds 'run', which 01_x.ipynb, cell 2 reads when grading; unmark it, or bind 'run' in a cell that runs
    """
    marked, stale = [], {}
    for index, cell in enumerate(solution.cells):
        where = coursework.describe_cell(notebook_name, index, cell)
        if cell.get("cell_type") != "code":
            continue
        source = coursework.full_source(cell.get("source", ""), where)
        if is_display_only(cell, where):
            marked.append(index)
            stale.update(dict.fromkeys(bound_names(source), index))
            continue
        for name in sorted(read_names(source) & stale.keys()):
            binder = solution.cells[stale[name]]
            raise ValueError(
                f"{coursework.describe_cell(notebook_name, stale[name], binder)} is marked "
                f"display-only (metadata ivrkit.{FLAG}) but binds {name!r}, which {where} "
                f"reads when grading; unmark it, or bind {name!r} in a cell that runs")
        for name in bound_names(source):
            stale.pop(name, None)
    return tuple(marked)


def needed(sources, skipped):
    """Return which of the skipped cells a run of cells needs after all.

    Parameters
    ----------
    sources : sequence of (str or None, str)
        The cells in the order they would run, each ``(key, source)``: ``key`` names a skipped
        cell (and its source is what it would bind), None a cell that runs.
    skipped : set
        The keys of the cells left out.

    Returns
    -------
    set
        The keys of skipped cells whose names a running cell reads, with the skipped cells
        those need in turn: the planner runs them.

    >>> needed([("a", "run = demo()"), (None, "mine = run")], {"a"})
    {'a'}
    >>> needed([("a", "run = demo()"), (None, "run = 1\\nmine = run")], {"a"})
    set()
    """
    skipped, wanted = set(skipped), set()
    while True:
        stale, found = {}, set()
        for key, source in sources:
            if key in skipped:
                stale.update(dict.fromkeys(bound_names(source), key))
                continue
            found |= {stale[name] for name in read_names(source) & stale.keys()}
            for name in bound_names(source):
                stale.pop(name, None)
        if not found:
            return wanted
        wanted |= found
        skipped -= found
