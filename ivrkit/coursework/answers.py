"""Before submitting: does a graded function call the kit's own answer to its exercise?

Each graded solution cell names, in ``metadata["ivrkit"]["kit_answers"]``, the kit functions that
implement its exercise's method (the student notebook carries the same metadata). The grader
scores a function that reaches them 0 on that exercise (the grader, instructors' install);
:class:`AnswerWatch` lets :func:`ivrkit.coursework.check_my_work` warn the student first, by
watching the visible tests run: a call of a listed function while one of the exercise's own
functions is on the stack is a warning.

>>> import nbformat
>>> cell = nbformat.v4.new_code_cell("def norm(v):\\n    return float(np.linalg.norm(v))")
>>> cell.metadata["ivrkit"] = {"kit_answers": ["numpy.linalg.norm"]}
>>> cell.metadata["nbgrader"] = {"solution": True, "grade_id": "norm", "schema_version": 3}
>>> import numpy as np
>>> namespace = {"np": np}
>>> exec(cell.source, namespace)
>>> watch = AnswerWatch(nbformat.v4.new_notebook(cells=[cell]), namespace)
>>> with watch:
...     _ = namespace["norm"]([3.0, 4.0])
>>> print(*watch.warnings)
norm() calls numpy.linalg.norm(), the kit's own answer to its exercise: it will score 0 there when graded
"""

import ast
import importlib
import sys
import types

from ivrkit.coursework.cells import cell_role, full_source


def listed_answers(cell):
    """The kit functions a solution cell's metadata lists as its exercise's answer: its
    ``kit_answers``, then its ``simulator_answers`` (the simulator's own way to the result)."""
    names = []
    for key in ("kit_answers", "simulator_answers"):
        listed = cell.get("metadata", {}).get("ivrkit", {}).get(key, [])
        if isinstance(listed, list):
            names += [name for name in listed if isinstance(name, str)]
    return names


def resolve_name(dotted):
    """Return what a dotted name (``"numpy.linalg.norm"``) or ``"module:path"`` names, or None.

    >>> resolve_name("ivrkit.world.arm.jacobian").__name__
    'jacobian'
    >>> resolve_name("ivrkit.no_such_module.f") is None
    True
    """
    module, _, path = dotted.partition(":")
    parts = dotted.split(".") if not path else [module, *path.split(".")]
    for cut in range(len(parts), 0, -1):
        try:
            value = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        try:
            for part in parts[cut:]:
                value = getattr(value, part, None)
        except ImportError:  # a reference module, in the student kit (which does not hold it)
            return None
        return value
    return None


def _code(value):
    """The Python code object behind a function, a method or a C wrapper of one, or None."""
    for attribute in ("__func__", "_implementation", "__wrapped__"):
        value = getattr(value, attribute, None) or value
    code = getattr(value, "__code__", None)
    return code if isinstance(code, types.CodeType) else None


def _defined(source):
    try:
        return [node.name for node in ast.parse(source).body
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef))]
    except SyntaxError:
        return []


class AnswerWatch:
    """A context manager: while it is active, note calls of an exercise's kit answers made from
    inside that exercise's own functions.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        The notebook, for its solution cells' ``kit_answers``.
    namespace : dict
        Where the student's functions live.
    """

    def __init__(self, nb, namespace):
        self.warnings = []
        self._answers = {}   # id(code of a kit answer) -> (label, exercise)
        self._mine = {}      # id(code of a student's function) -> (name, exercise)
        for index, cell in enumerate(nb.cells):
            if cell.cell_type != "code" or cell_role(cell) != "solution":
                continue
            listed = listed_answers(cell)
            if not listed:
                continue
            for dotted in listed:
                code = _code(resolve_name(dotted))
                if code is not None:
                    self._answers[id(code)] = (f"{dotted.replace(':', '.')}()", index)
            for name in _defined(full_source(cell.source)):
                code = _code(namespace.get(name))
                if code is not None:
                    self._mine[id(code)] = (name, index)
        self._previous = None

    def _profile(self, frame, event, arg):
        if event != "call" or id(frame.f_code) not in self._answers:
            return
        label, exercise = self._answers[id(frame.f_code)]
        caller, depth = frame.f_back, 0
        while caller is not None and depth < 200:
            name, owner = self._mine.get(id(caller.f_code), (None, None))
            if owner == exercise:
                warning = (f"{name}() calls {label}, the kit's own answer to its exercise: it "
                           f"will score 0 there when graded")
                if warning not in self.warnings:
                    self.warnings.append(warning)
                return
            caller, depth = caller.f_back, depth + 1

    def __enter__(self):
        self._previous = sys.getprofile()
        if self._answers and self._mine:
            sys.setprofile(self._profile)
        return self

    def __exit__(self, *exc_info):
        sys.setprofile(self._previous)
        return False
