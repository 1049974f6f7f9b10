"""The release step: student notebooks written from the instructor's solution notebooks.

``solutions/NN_name.ipynb`` is the single source of every notebook. Its cells carry nbgrader's
metadata (schema version 3) in ``cell.metadata.nbgrader``:

- solution cells (``solution: true``): code between ``### BEGIN SOLUTION`` and
  ``### END SOLUTION`` lines is the worked answer; the rest of the cell (the ``def`` line,
  the docstring) is the student's starting point;
- test cells (``grade: true``, ``locked: true``, ``points``, ``grade_id``): visible asserts,
  then hidden asserts between ``### BEGIN HIDDEN TESTS`` and ``### END HIDDEN TESTS``;
- every other cell is the instructor's text and code, shown to students as it is.

:func:`release_notebook` turns one solution notebook into its student version: each solution
region becomes ``# YOUR CODE HERE`` and ``raise NotImplementedError()`` at the marker's
indentation, hidden-test regions vanish, outputs and execution counts are cleared, and the
metadata stays, so an nbgrader course recognises the cells. :func:`release` does a folder, and
``python -m ivrkit release solutions notebooks [--check]`` does it from the shell.

A marker line is a comment line that says exactly one of the four markers (``### BEGIN
SOLUTION``, ``# BEGIN SOLUTION`` and ``#BEGIN SOLUTION`` are the same marker). Like nbgrader, a
solution cell without markers is replaced whole. Grading (:mod:`ivrkit.grading`) uses the same
parser to take the tests, hidden ones included, from the solution notebook.
"""

import copy
import re
from dataclasses import dataclass
from pathlib import Path

SOLUTION = "SOLUTION"
HIDDEN = "HIDDEN TESTS"
CODE_STUB = ("# YOUR CODE HERE", "raise NotImplementedError()")
MARKDOWN_STUB = "YOUR ANSWER HERE"

# "### BEGIN SOLUTION", "# END HIDDEN TESTS", ...: comment hashes, BEGIN/END, the region's name.
_MARKER = re.compile(r"^(?P<indent>[ \t]*)#+[ \t]*(?P<edge>BEGIN|END)[ \t]+"
                     r"(?P<kind>SOLUTION|HIDDEN TESTS)[ \t]*$")
# A line that mentions a marker without being one, e.g. "x = 1  # BEGIN SOLUTION".
_MENTION = re.compile(r"\b(BEGIN|END)[ \t]+(SOLUTION|HIDDEN TESTS)\b")


# --- cells and their nbgrader roles ---------------------------------------------------------

def nbgrader_metadata(cell):
    """Return the cell's ``metadata.nbgrader`` dict, or an empty dict when it has none.

    >>> import nbformat
    >>> nbgrader_metadata(nbformat.v4.new_code_cell("x = 1"))
    {}
    """
    value = cell.get("metadata", {}).get("nbgrader")
    return value if isinstance(value, dict) else {}


def cell_role(cell):
    """Return what a cell is for: ``"solution"``, ``"test"``, ``"locked"`` or ``"plain"``.

    A test cell is graded (``grade: true``) and holds no solution; a solution cell holds the
    student's answer (a manually graded answer, ``grade`` and ``solution`` both true, is a
    solution cell too); a locked cell is read-only instructor material.

    >>> import nbformat
    >>> cell = nbformat.v4.new_code_cell("assert f(1) == 2")
    >>> cell.metadata["nbgrader"] = {"grade": True, "solution": False, "locked": True,
    ...                              "grade_id": "test_f", "points": 1, "schema_version": 3}
    >>> cell_role(cell)
    'test'
    """
    meta = nbgrader_metadata(cell)
    if meta.get("solution"):
        return "solution"
    if meta.get("grade"):
        return "test"
    if meta.get("locked"):
        return "locked"
    return "plain"


def grade_id(cell):
    """Return the cell's nbgrader ``grade_id``, or None.

    >>> import nbformat
    >>> grade_id(nbformat.v4.new_markdown_cell("# Title")) is None
    True
    """
    value = nbgrader_metadata(cell).get("grade_id")
    return value if isinstance(value, str) and value else None


def describe_cell(notebook_name, index, cell):
    """Return how error messages name a cell: ``"03_x.ipynb, cell 4 (grade_id 'angles')"``.

    >>> import nbformat
    >>> describe_cell("01_x.ipynb", 2, nbformat.v4.new_code_cell(""))
    '01_x.ipynb, cell 2'
    """
    gid = grade_id(cell)
    return f"{notebook_name}, cell {index}" + (f" (grade_id {gid!r})" if gid else "")


def check_nbgrader_metadata(nb, notebook_name="notebook"):
    """Check that the notebook's nbgrader metadata can be released and graded; return ``nb``.

    Raises
    ------
    ValueError
        If two cells share a ``grade_id``, a test cell has no ``grade_id``, or a test cell's
        ``points`` is not a non-negative number.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("assert True")])
    >>> nb.cells[0].metadata["nbgrader"] = {"grade": True, "solution": False, "points": -1,
    ...                                     "grade_id": "t", "schema_version": 3}
    >>> check_nbgrader_metadata(nb, "01_x.ipynb")
    Traceback (most recent call last):
    ...
    ValueError: 01_x.ipynb, cell 0 (grade_id 't'): points must be a non-negative number, got -1
    """
    seen = {}
    for index, cell in enumerate(nb.cells):
        where = describe_cell(notebook_name, index, cell)
        gid = grade_id(cell)
        if gid is not None:
            if gid in seen:
                raise ValueError(f"{where}: grade_id must be unique, but cell {seen[gid]} "
                                 f"has it too")
            seen[gid] = index
        if cell_role(cell) != "test":
            continue
        if gid is None:
            raise ValueError(f"{where}: a test cell must have a grade_id, got none")
        points = nbgrader_metadata(cell).get("points")
        if isinstance(points, bool) or not isinstance(points, (int, float)) or not points >= 0:
            raise ValueError(f"{where}: points must be a non-negative number, got {points!r}")
    return nb


def cell_points(cell):
    """Return a test cell's points as a float (0 for any other cell).

    >>> import nbformat
    >>> cell_points(nbformat.v4.new_code_cell("pass"))
    0.0
    """
    return float(nbgrader_metadata(cell).get("points", 0)) if cell_role(cell) == "test" else 0.0


# --- marker regions ---------------------------------------------------------------------------

def split_regions(source, where="cell"):
    """Split a cell's source into regions: ``[(kind, indent, lines), ...]``.

    ``kind`` is None for plain text, ``"SOLUTION"`` or ``"HIDDEN TESTS"`` for a marked region
    (whose ``lines`` exclude the two marker lines); ``indent`` is the BEGIN marker's.

    Raises
    ------
    ValueError
        For a BEGIN without its END, an END without its BEGIN, a region inside another, or a
        marker that shares its line with code; the message starts with ``where``.

    >>> split_regions("def f():\\n    ### BEGIN SOLUTION\\n    return 1\\n    ### END SOLUTION")
    [(None, '', ['def f():']), ('SOLUTION', '    ', ['    return 1'])]
    >>> split_regions("### BEGIN SOLUTION\\nx = 1", where="01_x.ipynb, cell 3")
    Traceback (most recent call last):
    ...
    ValueError: 01_x.ipynb, cell 3: '### BEGIN SOLUTION' on line 1 has no matching '### END SOLUTION'
    """
    regions = [(None, "", [])]
    open_kind, open_line = None, 0
    for number, line in enumerate(source.split("\n"), start=1):
        match = _MARKER.match(line)
        if match is None:
            if _MENTION.search(line):
                raise ValueError(f"{where}: line {number} mentions a marker but is not a marker "
                                 f"line; put '### {_MENTION.search(line).group(0)}' on a line "
                                 f"of its own (got {line.strip()!r})")
            regions[-1][2].append(line)
            continue
        edge, kind = match.group("edge"), match.group("kind")
        if edge == "BEGIN":
            if open_kind is not None:
                raise ValueError(f"{where}: '### BEGIN {kind}' on line {number} is inside the "
                                 f"'### BEGIN {open_kind}' region of line {open_line}; regions "
                                 f"cannot nest")
            open_kind, open_line = kind, number
            regions.append((kind, match.group("indent"), []))
        else:
            if open_kind != kind:
                expected = f"'### END {open_kind}'" if open_kind else "no END marker"
                raise ValueError(f"{where}: '### END {kind}' on line {number} has no matching "
                                 f"'### BEGIN {kind}' (expected {expected})")
            open_kind = None
            regions.append((None, "", []))
    if open_kind is not None:
        raise ValueError(f"{where}: '### BEGIN {open_kind}' on line {open_line} has no matching "
                         f"'### END {open_kind}'")
    return [region for region in regions if region[0] is not None or region[2]]


def _join(regions, keep):
    lines = []
    for kind, indent, body in regions:
        lines.extend(keep(kind, indent, body))
    return "\n".join(lines)


def student_source(source, *, markdown=False, where="cell"):
    """Return the student's version of a cell's source: solutions stubbed, hidden tests gone.

    >>> print(student_source("def f():\\n    ### BEGIN SOLUTION\\n    return 1\\n"
    ...                      "    ### END SOLUTION"))
    def f():
        # YOUR CODE HERE
        raise NotImplementedError()
    """
    def keep(kind, indent, body):
        if kind == SOLUTION:
            return [MARKDOWN_STUB] if markdown else [indent + line for line in CODE_STUB]
        return [] if kind == HIDDEN else body
    return _join(split_regions(source, where), keep)


def visible_source(source, where="cell"):
    """Return a test cell's source without its hidden tests.

    >>> visible_source("assert f(1) == 2\\n### BEGIN HIDDEN TESTS\\nassert f(2) == 3\\n"
    ...                "### END HIDDEN TESTS")
    'assert f(1) == 2'
    """
    return _join(split_regions(source, where), lambda kind, _, body: [] if kind == HIDDEN else body)


def full_source(source, where="cell"):
    """Return a cell's source with every region kept and only the marker lines removed.

    >>> full_source("assert f(1) == 2\\n### BEGIN HIDDEN TESTS\\nassert f(2) == 3\\n"
    ...             "### END HIDDEN TESTS")
    'assert f(1) == 2\\nassert f(2) == 3'
    """
    return _join(split_regions(source, where), lambda kind, _, body: body)


# --- notebooks ----------------------------------------------------------------------------------

def _student_cell(cell, where):
    role = cell_role(cell)
    markdown = cell.cell_type == "markdown"
    if markdown and role != "solution":
        return cell.source  # prose may talk about the markers; only answer cells are cut
    kinds = {kind for kind, _, _ in split_regions(cell.source, where)}
    if role == "test" and SOLUTION in kinds:
        raise ValueError(f"{where}: a test cell cannot hold a '### BEGIN SOLUTION' region")
    if role == "solution" and HIDDEN in kinds:
        raise ValueError(f"{where}: a solution cell cannot hold a '### BEGIN HIDDEN TESTS' "
                         f"region (students' code replaces it when grading)")
    if role == "solution" and SOLUTION not in kinds:
        # nbgrader's rule: an answer cell without markers is the answer as a whole.
        return MARKDOWN_STUB if markdown else "\n".join(CODE_STUB)
    return student_source(cell.source, markdown=markdown, where=where)


def release_notebook(nb, notebook_name="notebook"):
    """Return the student version of a solution notebook (a new notebook; ``nb`` is unchanged).

    Parameters
    ----------
    nb : nbformat.NotebookNode
        A solution notebook (nbformat 4).
    notebook_name : str
        The name error messages give the notebook.

    Returns
    -------
    nbformat.NotebookNode
        Solutions replaced by ``# YOUR CODE HERE`` / ``raise NotImplementedError()``, hidden
        tests removed, outputs, execution counts and run timings cleared, metadata kept.

    Raises
    ------
    ValueError
        For unbalanced or nested markers, or invalid nbgrader metadata, naming notebook and cell.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
    ...     "def double(x):\\n    ### BEGIN SOLUTION\\n    return 2 * x\\n    ### END SOLUTION")])
    >>> nb.cells[0].metadata["nbgrader"] = {"grade": False, "solution": True, "locked": False,
    ...                                     "grade_id": "double", "schema_version": 3}
    >>> print(release_notebook(nb).cells[0].source)
    def double(x):
        # YOUR CODE HERE
        raise NotImplementedError()
    """
    check_nbgrader_metadata(nb, notebook_name)
    student = copy.deepcopy(nb)
    for index, cell in enumerate(student.cells):
        cell.source = _student_cell(cell, describe_cell(notebook_name, index, cell))
        cell.metadata.pop("execution", None)  # run timings differ on every run
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
    return student


def notebook_text(nb):
    """Return the notebook as the exact text ivrkit writes: nbformat's JSON, sorted keys, ``\\n``.

    >>> import nbformat
    >>> notebook_text(nbformat.v4.new_notebook()).endswith("}\\n")
    True
    """
    import nbformat

    text = nbformat.writes(nb, version=4)
    return text if text.endswith("\n") else text + "\n"


def read_notebook(path):
    """Read a notebook file as nbformat 4.

    >>> read_notebook("no/such/file.ipynb")
    Traceback (most recent call last):
    ...
    FileNotFoundError: notebook 'no/such/file.ipynb' does not exist
    """
    import nbformat

    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"notebook '{path}' does not exist")
    return nbformat.read(path, as_version=4)


def released_text(solution_path):
    """Return the text :func:`release` writes for one solution notebook file.

    >>> released_text("no/such/file.ipynb")
    Traceback (most recent call last):
    ...
    FileNotFoundError: notebook 'no/such/file.ipynb' does not exist
    """
    solution_path = Path(solution_path)
    return notebook_text(release_notebook(read_notebook(solution_path), solution_path.name))


@dataclass(frozen=True)
class ReleaseResult:
    """What :func:`release` did or, with ``check=True``, would do.

    ``written``: student notebooks written (with ``check``: that would be written) because
    they were missing or different; ``orphaned``: notebooks in the student folder without a
    solution; ``unchanged``: already up to date. Paths are :class:`pathlib.Path`.
    """

    written: tuple
    orphaned: tuple
    unchanged: tuple

    @property
    def stale(self):
        """The student notebooks that are not what release would write."""
        return self.written + self.orphaned

    def __repr__(self):
        return (f"ReleaseResult(written={len(self.written)}, orphaned={len(self.orphaned)}, "
                f"unchanged={len(self.unchanged)})")


def release(src_dir, dst_dir, *, check=False):
    """Write the student version of every ``src_dir/*.ipynb`` into ``dst_dir``.

    Parameters
    ----------
    src_dir, dst_dir : str or pathlib.Path
        The solution folder and the student folder (created if missing).
    check : bool
        Write nothing; only report which student notebooks are out of date.

    Returns
    -------
    ReleaseResult

    Raises
    ------
    FileNotFoundError
        If ``src_dir`` is not a folder.
    ValueError
        If a solution notebook's markers or metadata are broken (see :func:`release_notebook`).

    >>> release("no/such/folder", "notebooks")
    Traceback (most recent call last):
    ...
    FileNotFoundError: src_dir must be a folder of solution notebooks, got 'no/such/folder'
    """
    src_dir, dst_dir = Path(src_dir), Path(dst_dir)
    if not src_dir.is_dir():
        raise FileNotFoundError(f"src_dir must be a folder of solution notebooks, got "
                                f"'{src_dir}'")
    written, unchanged = [], []
    sources = sorted(src_dir.glob("*.ipynb"))
    for solution in sources:
        target = dst_dir / solution.name
        text = released_text(solution)
        if target.is_file() and target.read_text(encoding="utf-8") == text:
            unchanged.append(target)
            continue
        written.append(target)
        if not check:
            dst_dir.mkdir(parents=True, exist_ok=True)
            target.write_text(text, encoding="utf-8", newline="\n")
    names = {solution.name for solution in sources}
    orphaned = [path for path in sorted(dst_dir.glob("*.ipynb")) if path.name not in names]
    return ReleaseResult(tuple(written), tuple(orphaned), tuple(unchanged))


# --- command line --------------------------------------------------------------------------------

def add_arguments(parser):
    """Add the ``release`` command's arguments to an argparse parser."""
    parser.add_argument("solutions", help="folder of solution notebooks (e.g. solutions)")
    parser.add_argument("notebooks", help="folder to write the student notebooks to")
    parser.add_argument("--check", action="store_true",
                        help="write nothing; exit 1 and name the student notebooks that are "
                             "out of date")


def run(args):
    """Run ``python -m ivrkit release``; return the exit code (0 ok, 1 stale or failed)."""
    import sys

    try:
        result = release(args.solutions, args.notebooks, check=args.check)
    except (OSError, ValueError) as error:
        print(f"ivrkit release: {error}", file=sys.stderr)
        return 1
    if args.check:
        for path in result.written:
            print(f"stale: {path} differs from what release would write")
        for path in result.orphaned:
            print(f"stale: {path} has no solution notebook in {args.solutions}")
        if result.stale:
            print(f"run `python -m ivrkit release {args.solutions} {args.notebooks}` to update",
                  file=sys.stderr)
            return 1
        print(f"{len(result.unchanged)} student notebooks up to date")
        return 0
    for path in result.written:
        print(f"wrote {path}")
    for path in result.orphaned:
        print(f"warning: {path} has no solution notebook in {args.solutions}", file=sys.stderr)
    print(f"{len(result.written)} written, {len(result.unchanged)} already up to date")
    return 0
