"""Notebook cells in the nbgrader schema, and the marker regions inside them.

A cell's role comes from ``cell.metadata.nbgrader`` (schema version 3): a solution cell holds
the student's answer, a test cell (``grade: true``) holds points and asserts, a locked cell is
read-only instructor material. Inside cells, ``### BEGIN SOLUTION`` / ``### END SOLUTION`` and
``### BEGIN HIDDEN TESTS`` / ``### END HIDDEN TESTS`` mark regions. A marker line is a comment
line that says exactly one of the four markers (``### BEGIN SOLUTION``, ``# BEGIN SOLUTION`` and
``#BEGIN SOLUTION`` are the same marker). The release step (:mod:`ivrkit.coursework`) and
grading (the instructors' install) both read cells through these functions.
"""

import re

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


def python_source(source):
    """Return ``source`` as plain Python: IPython's magics and ``!`` lines made into calls.

    >>> python_source("%matplotlib inline\\nx = 1")
    "get_ipython().run_line_magic('matplotlib', 'inline')\\nx = 1"
    """
    from IPython.core.inputtransformer2 import TransformerManager

    return TransformerManager().transform_cell(source).rstrip("\n")
