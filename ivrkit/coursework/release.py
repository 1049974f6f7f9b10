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
solution cell without markers is replaced whole. Grading (the instructors' install) uses the same
parser to take the tests, hidden ones included, from the solution notebook.
"""

import argparse
import copy
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework.cells import (CODE_STUB, HIDDEN, MARKDOWN_STUB, SOLUTION, cell_role,
                                     check_nbgrader_metadata, describe_cell, split_regions,
                                     student_source)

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
    parser.add_argument("--student-kit", metavar="DIR",
                        help="also write what students get into DIR: the notebooks, ivrkit's "
                             "wheel, environment.txt, binder/ and a student README (no "
                             "solutions)")
    parser.add_argument("--title", default="IVR",
                        help="the kit README's title (not the course that seeds the worlds: "
                             "that is the notebooks' world cell's course=)")
    parser.add_argument("--course", help=argparse.SUPPRESS)  # renamed --title: it seeded nothing
    parser.add_argument("--class-list", metavar="IDS.txt",
                        help="with --student-kit: one student id a line; each student gets a "
                             "kit of their own, DIR-students/<id>.zip, their notebooks with "
                             "their id written in (the id cell and metadata "
                             "ivrkit.student_id); the shared kit DIR lists no one")


def run(args):
    """Run ``python -m ivrkit release``; return the exit code (0 ok, 1 stale or failed)."""
    import sys

    if getattr(args, "course", None):
        print("ivrkit release: --course is now --title: it only ever titled the kit's README. "
              "The course that seeds the students' worlds is the one the solution notebooks' "
              "world cell names (student_world(STUDENT_ID, course=...)), read by the grader "
              "too", file=sys.stderr)
        return 2
    try:
        result = release(args.solutions, args.notebooks, check=args.check)
    except (OSError, ValueError) as error:
        print(f"ivrkit release: {error}", file=sys.stderr)
        return 1
    if args.check:
        for path in result.written:
            state = "differs from" if path.is_file() else "is missing, unlike"
            print(f"stale: {path} {state} what release would write")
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
    if getattr(args, "student_kit", None):
        from ivrkit.coursework.kit import write_student_kit  # builds a wheel: only when asked

        try:
            ids = []
            if getattr(args, "class_list", None):
                from ivrkit.coursework.worlds import read_class_list

                ids = read_class_list(args.class_list)
            files = write_student_kit([*result.written, *result.unchanged], args.student_kit,
                                      title=args.title, student_ids=ids)
        except (OSError, RuntimeError, ValueError) as error:
            print(f"ivrkit release: --student-kit: {error}", file=sys.stderr)
            return 1
        zips = [path for path in files if path.suffix == ".zip"]
        print(f"wrote the student kit in {args.student_kit}: {len(files) - len(zips)} files"
              + (f"; and {len(zips)} students' own kits in {zips[0].parent}" if zips else ""))
    print(f"{len(result.written)} written, {len(result.unchanged)} already up to date")
    return 0
