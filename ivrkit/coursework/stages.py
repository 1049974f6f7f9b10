"""The student's earlier stages, reused by later notebooks: their own code in the loop.

Notebook 03 estimates joint angles from 3-D sphere positions; those positions should come from
the ``locate_spheres`` the student wrote in notebook 02, so that figures 1–3 show *their* whole
pipeline. :func:`student_stage` finds the student's earlier notebook beside this one, runs its
imports, the cells that only define helpers, and its solution cells (and nothing else: no
figures, no tests) in a namespace of their own, and returns the function. Where the notebook is absent, or the function is missing or
unfinished (it still raises ``NotImplementedError``), the ``reference`` the notebook gives stands
in: a stand-in from the simulator (:mod:`ivrkit.standins`: the truth, pybullet's kinematics),
never an answer. The returned :class:`Stage` says which was used, so that figures can tell
(:attr:`Stage.label`: "your locate_spheres", or the stand-in's own label).

Where the earlier notebook is looked for: ``folder`` (by default the working directory, which
is the notebook's own folder in Jupyter), then the folders beside it (an nbgrader course keeps
each assignment in a folder of its own). A file matches when its name is the notebook's
(``02_reconstruction.ipynb``) or ends with it after a separator
(``s1234_02_reconstruction.ipynb``).

The earlier notebook runs in the world it is given (``world=``, the later notebook's own): its
cells see ``world`` and ``STUDENT_ID`` as this notebook has them, never their own id cell, so
that every stage of the pipeline works in the same student's world.

>>> from ivrkit import standins
>>> stage = student_stage("99_nowhere", "jacobian", reference=standins.jacobian, folder="/")
>>> stage.mine, stage.label
(False, "the simulator's Jacobian (pybullet.calculateJacobian) (99_nowhere not found)")
>>> stage([0.0, 0.0, 0.0, 0.0]).shape
(3, 4)
"""

import ast
import functools
import types
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework.cells import cell_role
from ivrkit.coursework.release import read_notebook
from ivrkit.coursework.worlds import ID_NAME
from ivrkit.world import World

_SEPARATORS = "_-. "


@dataclass(frozen=True)
class Stage:
    """One stage of the pipeline: the student's function, or the kit's reference in its place.

    Calling a Stage calls its function.

    Attributes
    ----------
    function : callable
    name : str
        The function's name in the student's notebook.
    mine : bool
        True if ``function`` is the student's own.
    why : str
        Where it came from: the notebook file, or why the reference stands in.
    """

    function: object
    name: str
    mine: bool
    why: str

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)

    @property
    def label(self):
        """Short text for a figure's title: ``"your locate_spheres"`` or the reference's."""
        if self.mine:
            return f"your {self.name}"
        label = getattr(self.function, "label", None)
        if label is None:
            label = f"the kit's {getattr(self.function, '__name__', 'reference')}"
        return f"{label} ({self.why})"

    def __repr__(self):
        return f"Stage({self.label})"


def find_student_notebook(notebook, folder=None):
    """Return the path of the student's ``notebook`` (e.g. ``"02_reconstruction"``), or None.

    Parameters
    ----------
    notebook : str
        The notebook's name, with or without ``.ipynb``.
    folder : str or Path, optional
        Where to look first; the working directory by default. The folders beside it are
        searched next.

    Returns
    -------
    Path or None

    >>> find_student_notebook("99_nowhere", folder="/") is None
    True
    """
    stem = str(notebook).removesuffix(".ipynb")
    folder = Path.cwd() if folder is None else Path(folder)
    places = [folder] + sorted(p for p in folder.parent.glob("*") if p.is_dir() and p != folder)
    for place in places:
        found = sorted(path for path in place.glob("*.ipynb") if names_notebook(path.stem, stem))
        if found:
            return found[0]
    return None


def names_notebook(file_stem, stem):
    """Whether a file called ``file_stem`` is notebook ``stem``, possibly behind an id prefix.

    >>> names_notebook("s1234_02_reconstruction", "02_reconstruction")
    True
    >>> names_notebook("x02_reconstruction", "02_reconstruction")
    False
    """
    if file_stem == stem:
        return True
    return file_stem.endswith(stem) and file_stem[-len(stem) - 1] in _SEPARATORS


def student_stage(notebook, name, *, reference, folder=None, world=None, uses=None):
    """Return the student's function ``name`` from their earlier ``notebook``, or ``reference``.

    Parameters
    ----------
    notebook : str
        The earlier notebook, e.g. ``"02_reconstruction"``.
    name : str
        The function the student wrote there, e.g. ``"locate_spheres"``.
    reference : callable
        What stands in where the student's is absent or unfinished: in the notebooks, a
        stand-in from the simulator (:mod:`ivrkit.standins`), never an answer; its ``label``
        (if it has one) titles the figures.
    folder : str or Path, optional
        Where the student's notebooks are (see :func:`find_student_notebook`).
    world : ivrkit.World, optional
        The world the earlier notebook's cells run in (its ``world`` and ``STUDENT_ID``);
        :meth:`ivrkit.World.original` by default.
    uses : dict str -> callable, optional
        The earlier notebook's own earlier stages, by the name its cells call them: 04's
        ``locate_target`` calls ``closest_point``, which 04 loads from 02 in a cell that
        records (not run here), so a later notebook passes ``uses={"closest_point": ...}``.
        Given to the student's function only, never to ``reference``.

    Returns
    -------
    Stage

    Raises
    ------
    TypeError
        If ``reference`` is not callable.
    """
    if not callable(reference):
        raise TypeError(f"reference must be callable, got {type(reference).__name__}")
    if world is None:
        world = World.original()
    elif not isinstance(world, World):
        raise TypeError(f"world must be an ivrkit.World, got {type(world).__name__}")
    path = find_student_notebook(notebook, folder)
    if path is None:
        return Stage(reference, name, False, f"{notebook} not found")
    stat = path.stat()
    function, why = _load(str(path.resolve()), stat.st_mtime_ns, stat.st_size, name, world)
    if function is None:
        return Stage(reference, name, False, why)
    return Stage(_rebound(function, name, uses or {}), name, True, why)


def _rebound(function, name, uses):
    """``function`` (the notebook's ``name``) with a namespace of its own: a copy of the cached
    notebook's, in which every function the notebook defined is rebound to the copy, and
    ``uses`` is bound.

    The notebook's cells run once (:func:`_load` caches them); each load then gets its own
    globals, so that one notebook's ``uses`` never reach another's stage.

    >>> namespace = {"x": 1}
    >>> exec("def f():\\n    return g()\\ndef g():\\n    return x", namespace)
    >>> mine = _rebound(namespace["f"], "f", {"x": 2})
    >>> mine(), namespace["f"]()
    (2, 1)
    """
    cached = function.__globals__
    namespace = dict(cached)
    for key, value in cached.items():
        if isinstance(value, types.FunctionType) and value.__globals__ is cached:
            copy = types.FunctionType(value.__code__, namespace, value.__name__,
                                      value.__defaults__, value.__closure__)
            copy.__kwdefaults__ = value.__kwdefaults__
            copy.__dict__.update(value.__dict__)
            copy.__qualname__, copy.__doc__ = value.__qualname__, value.__doc__
            namespace[key] = copy
    namespace.update(uses)
    return namespace[name]


@functools.lru_cache(maxsize=32)
def _load(path, mtime, size, name, world):
    """``(function, why)`` from the notebook at ``path``; ``(None, why)`` if there is none."""
    nb = read_notebook(path)
    namespace = {"__name__": f"student_{Path(path).stem}", "world": world,
                 ID_NAME: world.student_id}
    defined_in = None
    for cell in nb.cells:
        if cell.cell_type != "code":
            continue
        source = _plain(cell.source)
        if not (cell_role(cell) == "solution" or _only_definitions(source)):
            continue
        try:
            exec(compile(source, f"<{Path(path).name}>", "exec"), namespace)
        except Exception:  # an unfinished or broken cell: what it defined before failing stays
            pass
        if defined_in is None and name in _defined(source):
            defined_in = source
    function = namespace.get(name)
    if not callable(function) or defined_in is None:
        return None, f"no {name} in {Path(path).name}"
    if _unfinished(defined_in, name):
        return None, f"{name} in {Path(path).name} is not finished"
    return function, Path(path).name


def _plain(source):
    """The cell without IPython's ``%`` and ``!`` lines, which plain Python cannot run."""
    return "\n".join(line for line in source.splitlines()
                     if not line.lstrip().startswith(("%", "!")))


def _only_definitions(source):
    """Whether a cell only imports and defines (the imports cell, a cell of helpers the solution
    cells use): running it draws nothing and runs no test.

    >>> _only_definitions("import numpy as np\\ndef f(x):\\n    return x"), _only_definitions("f(1)")
    (True, False)
    """
    try:
        body = ast.parse(source).body
    except SyntaxError:
        return False
    return bool(body) and all(isinstance(node, (ast.Import, ast.ImportFrom, ast.FunctionDef,
                                                ast.ClassDef)) for node in body)


def _defined(source):
    try:
        body = ast.parse(source).body
    except SyntaxError:
        return set()
    return {node.name for node in body if isinstance(node, (ast.FunctionDef, ast.ClassDef))}


def _unfinished(source, name):
    """Whether function ``name`` in ``source`` still raises ``NotImplementedError``."""
    for node in ast.walk(ast.parse(source)):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return any(isinstance(inner, ast.Raise) and "NotImplementedError" in ast.unparse(inner)
                       for inner in ast.walk(node))
    return False
