"""The student's side: ``check_my_work`` runs the visible tests of the open notebook.

It runs in the student's own kernel, on the student's own functions, and shows a table; it never
reads, runs or shows a hidden test. :class:`TestResult` and :func:`explain` (a failed test in a
student's words) are shared with the grader (the instructors' install). Nothing here imports IPython
until a function that displays is called.
"""

import os
import sys
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework.answers import AnswerWatch
from ivrkit.coursework.cells import (cell_points, cell_role, describe_cell, grade_id, python_source,
                                     visible_source)
from ivrkit.coursework.release import read_notebook
from ivrkit.coursework.stages import names_notebook
from ivrkit.coursework.worlds import ID_NAME

HIDDEN_NOTE = ("These are the visible tests only. Hidden tests are run when your work is graded, "
               "so passing all of these does not guarantee full marks.")


@dataclass(frozen=True)
class TestResult:
    """One test cell's result: ``points`` earned of ``max_points``, and why (``message``)."""

    name: str
    points: float
    max_points: float
    passed: bool
    message: str

    def to_dict(self):
        """Return the result as the JSON object ``{"name", "points", ...}``."""
        return {"name": self.name, "points": self.points, "max_points": self.max_points,
                "passed": self.passed, "message": self.message}


def explain(ename, evalue, *, status="error", part="visible", timeout=None):
    """Return in a student's words why a test failed.

    Parameters
    ----------
    ename, evalue : str
        The exception's class name and message ("" when there was none).
    status : str
        ``"error"``, ``"timeout"``, ``"dead"``, ``"not run"`` or ``"incomplete"``.
    part : str
        ``"visible"`` or ``"hidden"``: which part of the test cell failed.
    timeout : float or None, seconds

    >>> explain("NotImplementedError", "")
    'not done yet: the code still raises NotImplementedError (replace that line with your solution)'
    >>> explain("AssertionError", "angle off by 0.3 rad", part="hidden")
    'a hidden test failed: angle off by 0.3 rad'
    """
    where = "a hidden test" if part == "hidden" else "a test"
    if status == "timeout":
        limit = f" {timeout:g} s" if timeout else ""
        return (f"{where} took longer than the{limit} time limit and was stopped; look for an "
                f"endless loop or a much slower method than needed")
    if status == "dead":
        return ("Python stopped or crashed while running this (os._exit, a crash in compiled "
                "code or running out of memory); the tests after it ran in a fresh kernel")
    if status == "not run":
        return "not run: the kernel stopped or hung too many times before this test"
    if status == "incomplete":
        return (f"{where} did not run to its end, so it cannot count (something stopped it "
                f"without an error message)")
    if ename == "NotImplementedError":
        return ("not done yet: the code still raises NotImplementedError (replace that line "
                "with your solution)")
    if ename == "NameError":
        return (f"{evalue}: the test needs something your notebook does not define; did you "
                f"delete or rename a function, or leave a cell unfinished?")
    if ename == "SystemExit":
        return "your code called sys.exit() or exit(), which stops Python; return a value instead"
    if ename == "KeyboardInterrupt":
        return f"{where} was interrupted (it ran too long?)"
    if ename == "AssertionError":
        return f"{where} failed" + (f": {evalue}" if evalue else "")
    return f"{where} raised {ename}" + (f": {evalue}" if evalue else "")


# --- check_my_work: the student's visible tests, in the student's kernel ---------------------

@dataclass(frozen=True)
class CheckResult:
    """The visible tests' results for one notebook, as :func:`check_my_work` found them.

    ``not_run`` says why no test ran (the notebook has not run in this kernel), or is empty.
    """

    notebook: str
    tests: tuple
    warnings: tuple = ()
    not_run: str = ""

    @property
    def passed(self):
        """How many visible tests pass."""
        return sum(test.passed for test in self.tests)

    def text(self):
        """Return the results as a plain-text table."""
        if self.not_run:
            return f"Visible tests of {self.notebook}: not run\n\n{self.not_run}"
        width = max([len(test.name) for test in self.tests] + [4])
        lines = [f"Visible tests of {self.notebook}: {self.passed} of {len(self.tests)} pass", ""]
        for test in self.tests:
            verdict = "pass" if test.passed else f"FAIL  {test.message}"
            lines.append(f"  {test.name:<{width}}  {test.max_points:>4g} pts  {verdict}")
        lines += ["", *(f"WARNING: {warning}" for warning in self.warnings)]
        return "\n".join(lines + ["", HIDDEN_NOTE])

    def html(self):
        """Return the results as an HTML table."""
        from html import escape

        if self.not_run:
            return (f"<p><b>Visible tests of {escape(self.notebook)}: not run</b></p>"
                    f"<p style='color:#b00'>{escape(self.not_run)}</p>")
        rows = "".join(
            f"<tr><td><code>{escape(test.name)}</code></td><td>{test.max_points:g}</td>"
            f"<td style='color:{'green' if test.passed else '#b00'}'>"
            f"{'pass' if test.passed else 'fail: ' + escape(test.message)}</td></tr>"
            for test in self.tests)
        warnings = "".join(f"<p style='color:#b00'><b>Warning:</b> {escape(w)}</p>"
                           for w in self.warnings)
        return (f"<p><b>Visible tests of {escape(self.notebook)}: {self.passed} of "
                f"{len(self.tests)} pass</b></p><table><tr><th>test</th><th>points</th>"
                f"<th>result</th></tr>{rows}</table>{warnings}"
                f"<p><i>{escape(HIDDEN_NOTE)}</i></p>")

    def __repr__(self):
        if self.not_run:
            return f"CheckResult({self.notebook!r}: not run, the notebook has not run here)"
        return f"CheckResult({self.notebook!r}: {self.passed}/{len(self.tests)} visible tests pass)"


def find_notebook(notebook_name, start=None, *, running=None):
    """Return the path of the notebook ``notebook_name``: the one running, or one near ``start``.

    Looked for, in this order: the notebook this kernel runs (``running``, as JupyterLab, VS Code
    and nbclient tell it), if it is that notebook; ``<name>.ipynb`` or ``<id>_<name>.ipynb`` in
    ``start`` (the notebook's own folder: an nbgrader course, the student kit, a Colab upload);
    then ``notebooks/`` and ``solutions/`` of ``start`` and of its parent (this repository).

    Parameters
    ----------
    notebook_name : str
        ``"03_angle_estimation"``, with or without ``.ipynb``, or just its number (``"03"``).
    start : str or Path, optional
        The working directory by default.
    running : str or Path, optional
        The path of the notebook this kernel runs, where known.

    Returns
    -------
    Path

    Raises
    ------
    FileNotFoundError
        If no such notebook is found; the message says where it looked and what to do.

    >>> find_notebook("99_nothing", start="/")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: check_my_work could not find notebook '99_nothing': ...
    """
    start = Path.cwd() if start is None else Path(start)
    stem = str(notebook_name).removesuffix(".ipynb")
    if running is not None and Path(running).is_file() and _is(Path(running).stem, stem):
        return Path(running)
    here = sorted(path for path in start.glob("*.ipynb") if _is(path.stem, stem))
    if here:
        return here[0]
    for base in (start, start.parent):
        for folder in (base / "notebooks", base / "solutions"):
            found = sorted(path for path in folder.glob("*.ipynb") if _is(path.stem, stem))
            if found:
                return found[0]
    raise FileNotFoundError(
        f"check_my_work could not find notebook {notebook_name!r}: it looked for the notebook "
        f"this kernel runs ({running or 'not known here'}), for {stem}.ipynb or "
        f"<your id>_{stem}.ipynb in {start}, and in notebooks/ or solutions/ there and one "
        f"folder up. Save the notebook in the folder it runs in (on Colab, upload the .ipynb "
        f"to the Files pane), or pass its path: check_my_work({stem!r}, path=\"...\")")


def _is(file_stem, stem):
    """Whether a file called ``file_stem`` is notebook ``stem`` (``"03"`` names ``03_*``)."""
    if stem.isdigit():
        return file_stem.startswith(f"{stem}_") or f"_{stem}_" in file_stem
    return names_notebook(file_stem, stem)


def running_notebook(namespace=None):
    """Return the path of the notebook this kernel runs, where the front end says it, or None.

    JupyterLab and Jupyter Notebook 7 (``jupyter_server`` 2) give it as ``JPY_SESSION_NAME`` in
    the kernel's environment (and IPython as ``__session__``), VS Code as
    ``__vsc_ipynb_file__`` in the namespace; plain Python and nbclient say nothing.

    >>> running_notebook({"__vsc_ipynb_file__": "/home/me/03_angle_estimation.ipynb"})
    PosixPath('/home/me/03_angle_estimation.ipynb')
    """
    namespace = namespace or {}
    for value in (namespace.get("__vsc_ipynb_file__"), namespace.get("__session__"),
                  os.environ.get("JPY_SESSION_NAME")):
        if isinstance(value, str) and value.endswith(".ipynb"):
            return Path(value)
    return None


def _run_visible(source, namespace, name):
    try:
        source = python_source(source)
    except ImportError:  # plain Python without IPython: the source is plain Python too
        pass
    try:
        exec(compile(source, f"<visible test {name}>", "exec"), dict(namespace))
    except (Exception, SystemExit) as error:  # KeyboardInterrupt stops the check, as it should
        return explain(type(error).__name__, str(error))
    return ""


def check_my_work(notebook_name, namespace=None, *, path=None):
    """Run the visible tests of a notebook on your work so far, and show which pass.

    Parameters
    ----------
    notebook_name : str
        The notebook, e.g. ``"03_angle_estimation"`` (or just ``"03"``).
    namespace : dict, optional
        Where your functions live; by default your notebook's (IPython's user namespace).
    path : str or Path, optional
        The notebook file, where it cannot be found (see :func:`find_notebook`).

    Returns
    -------
    CheckResult

    Raises
    ------
    FileNotFoundError
        If the notebook is not found; the message says where it looked.

    >>> check_my_work("99_nothing")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    FileNotFoundError: check_my_work could not find notebook '99_nothing': ...
    """
    shell = _shell()
    if namespace is None:
        # Outside IPython, "your notebook's namespace" is the calling module's.
        namespace = shell.user_ns if shell is not None else sys._getframe(1).f_globals
    if path is not None:
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"path must be a notebook file, got {str(path)!r}")
    else:
        path = find_notebook(notebook_name, running=running_notebook(namespace))
    nb = read_notebook(path)
    missing = unrun_names(nb, namespace)
    if missing:
        return _show(CheckResult(path.stem, (), not_run=not_run_message(missing)), shell)
    tests = []
    with AnswerWatch(nb, namespace) as watch:  # warns of calls of the kit's own answers
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code" or cell_role(cell) != "test":
                continue
            name = grade_id(cell)
            # The hidden parts are cut before anything runs: they are never executed or shown.
            source = visible_source(cell.source, describe_cell(path.name, index, cell))
            message = _run_visible(source, namespace, name)
            points = cell_points(cell)
            tests.append(TestResult(name, 0.0 if message else points, points, not message,
                                    message or "the visible part passes"))
    result = CheckResult(path.stem, tuple(tests), (*watch.warnings, *world_warnings(namespace)))
    return _show(result, shell)


def _show(result, shell):
    if shell is not None:
        from IPython.display import HTML, display

        display(HTML(result.html()))
    else:
        print(result.text())
    return result


def given_names(nb):
    r"""Return the names the notebook's given cells define before its first test, in order.

    The given cells (imports, the student id, the world) are the kit's, not the student's: run
    from the top, they always define these names, so a kernel without them has not run the
    notebook (it was restarted, or ``check_my_work`` was called from elsewhere).

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[
    ...     nbformat.v4.new_code_cell("import numpy as np\nfrom ivrkit import plots\nworld = 1"),
    ...     nbformat.v4.new_code_cell("def mine():\n    raise NotImplementedError()")])
    >>> given_names(nb)
    ['np', 'plots', 'world', 'mine']
    """
    import ast

    names = []
    for cell in nb.cells:
        if cell.cell_type != "code" or "check_my_work(" in cell.source:
            continue
        role = cell_role(cell)
        if role == "test":
            break
        if role == "solution":
            continue
        try:
            tree = ast.parse(python_source(cell.source))
        except (SyntaxError, ImportError):
            continue
        for node in tree.body:
            names += _bound(node)
    return list(dict.fromkeys(names))


def _bound(node):
    """The names one top-level statement binds for certain (not inside an ``if`` or a loop)."""
    import ast

    if isinstance(node, (ast.Import, ast.ImportFrom)):
        return [alias.asname or alias.name.split(".")[0] for alias in node.names
                if alias.name != "*"]
    if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef, ast.ClassDef)):
        return [node.name]
    targets = (node.targets if isinstance(node, ast.Assign)
               else [node.target] if isinstance(node, ast.AnnAssign) and node.value else [])
    return [name.id for target in targets for name in ast.walk(target)
            if isinstance(name, ast.Name)]


def unrun_names(nb, namespace):
    """Return the given cells' names (:func:`given_names`) that ``namespace`` lacks.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("import numpy as np")])
    >>> unrun_names(nb, {}), unrun_names(nb, {"np": None})
    (['np'], [])
    """
    return [name for name in given_names(nb) if name not in namespace]


def not_run_message(missing):
    """Return what to do when the notebook's own cells have not run in this kernel.

    >>> not_run_message(["np", "world"])[:57]
    'The notebook has not run in this kernel (np and world are'
    """
    shown = missing[:4] + (["…"] if len(missing) > 4 else [])
    names = shown[0] if len(shown) == 1 else ", ".join(shown[:-1]) + " and " + shown[-1]
    verb = "is" if len(missing) == 1 else "are"
    return (f"The notebook has not run in this kernel ({names} {verb} not defined: it was "
            f"restarted, or this was called from outside it), so no test was run. Run the "
            f"notebook from the top (Run > Run All Cells; if a cell stops with an error, fix "
            f"that one first), then run this cell again.")


def world_warnings(namespace):
    """Return what the student should know about the world their notebook ran in.

    >>> world_warnings({"STUDENT_ID": None})[0][:40]
    'STUDENT_ID is None: this notebook ran in'
    >>> world_warnings({})
    ()
    """
    if ID_NAME not in namespace:
        return ()
    student_id, world = namespace[ID_NAME], namespace.get("world")
    if student_id is None:
        return (f"{ID_NAME} is None: this notebook ran in the report's original world; put your "
                f"student id in its first cell and run it again from the top (it is graded in "
                f"your own world)",)
    if world is not None and getattr(world, "student_id", student_id) != student_id:
        return (f"world is not the world of {ID_NAME} = {student_id!r} (it is "
                f"{getattr(world, 'name', world)!r}): run the notebook again from the top",)
    return ()


def _shell():
    try:
        from IPython import get_ipython
    except ImportError:
        return None
    return get_ipython()
