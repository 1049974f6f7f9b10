"""The grader's guard: code that runs inside a grading kernel and undoes tampering.

:mod:`ivrkit.grading.execute` sends the text of :mod:`ivrkit.grading.kernel.calls` and of this file into
each grading kernel and runs them there in a namespace of their own: they are not imported, so
they are not in ``_modules`` for student code to find by name, and they rely on nothing but
the standard library. Before any student code runs, a :class:`Guard` takes a snapshot of what
the tests rely on:

- the module dicts of the protected packages (numpy, ivrkit, builtins, math, ... and every
  package the instructor's cells import), their Python classes' dicts, and the code, defaults
  and closures of their Python functions;
- ``_modules``, the ``sys`` hooks (excepthook, displayhook, trace and profile functions,
  import hooks, standard streams);
- the IPython shell's and kernel's hooks: input and AST transformers, custom exception
  handlers, event callbacks, message handlers, and every method an instance could override;
- the names the instructor's cells bind in the user namespace (test helpers, data).

:meth:`Guard.restore` puts all of it back; the grader runs it before every test and every
instructor cell, and after an instructor cell :meth:`Guard.accept` takes what that cell did as
the new state to keep. Each function the student's cells define is wrapped
(:class:`ivrkit.grading.kernel.calls.StudentCalls`) so that the same restoring happens the moment it
returns, even when a test calls it. :meth:`Guard.verdict` publishes a nonce: only a cell that
ran to its end can.

>>> Guard.MIME
'application/vnd.ivrkit.verdict+json'
"""

import functools
import sys
import types
from operator import attrgetter

try:  # sent into a kernel after the texts of calls.py and hooks.py
    HookState
except NameError:
    from ivrkit.grading.kernel.calls import _HEAPTYPE, MISSING, StudentCalls, same
    from ivrkit.grading.kernel.hooks import HookState, _all_same, _Fingerprint, _Fingerprints

# Taken once, before any student code runs (see calls.py): the guard's own tools.
_partial = functools.partial
_modules = sys.modules
_FunctionType, _ModuleType = types.FunctionType, types.ModuleType
_get_code = attrgetter("__code__")
_get_defaults = attrgetter("__defaults__")
_get_kwdefaults = attrgetter("__kwdefaults__")
_get_contents = attrgetter("cell_contents")

# Packages whose state is kernel machinery or display state, legitimately changed by any cell.
_UNPROTECTED = frozenset({
    "IPython", "ipykernel", "matplotlib", "ipywidgets", "tqdm", "zmq", "tornado", "asyncio",
    "traitlets", "jupyter_client", "jupyter_core", "comm", "jedi", "parso", "prompt_toolkit",
    "pygments", "sys", "os", "threading", "_thread", "__main__", "PIL", "debugpy",
})
PROTECTED = ("builtins", "math", "cmath", "operator", "functools", "itertools", "numbers",
             "fractions", "decimal", "statistics", "random", "dataclasses", "copy", "types",
             "collections", "inspect", "numpy", "ivrkit", "unittest", "pytest")
class Guard(StudentCalls, HookState):
    """Snapshot the state tests rely on in this kernel, and put it back on demand.

    Parameters
    ----------
    shell : IPython.core.interactiveshell.InteractiveShell
        The kernel's shell (``get_ipython()``).
    imports : sequence of str
        Modules the instructor's cells and tests import or use; imported now (where they
        import) so that they are protected from the first student cell on.
    student_names : sequence of str
        Names the solution cells bind: the student's to define, never restored.
    truth_readers : sequence of str
        ``"module:qualified.name"`` of the functions that read the simulator's ground truth;
        a student's function that calls one directly fails (it must work from its inputs).
    kit_answers : dict, optional
        ``{function name: (exercise, [dotted names])}``: for each function a solution cell
        defines, its exercise (the cell's ``grade_id``) and the kit functions that are the
        exercise's answer; a student's function that reaches them fails (see ``calls.py``).
    """

    MIME = "application/vnd.ivrkit.verdict+json"

    def __init__(self, shell, imports=(), student_names=(), truth_readers=(), kit_answers=None):
        import importlib

        for name in [*imports, *(reader.partition(":")[0] for reader in truth_readers)]:
            try:
                importlib.import_module(name)
            except Exception:  # an instructor cell would fail on it too; not ours to judge
                pass
        self._shell, self._ns = shell, shell.user_ns
        self._publish = shell.display_pub.publish
        self._cell_files = shell.compile._filename_map
        self._notes, self._protected = [], {}
        self._init_calls(student_names, truth_readers, kit_answers)
        tops = {name.partition(".")[0] for name in imports} | set(PROTECTED)
        self._packages = frozenset(tops - _UNPROTECTED)
        self._modules, self._functions, self._cells, self._caches = [], [], [], []
        self._module_prints, self._class_prints = _Fingerprints(), _Fingerprints()
        self._known = set()
        self._scan_modules()
        self._snapshot_shell_classes()
        self._restored = True  # no student code has run yet
        self.accept(name for name in self._ns if not name.startswith("_"))

    # --- snapshot ---------------------------------------------------------------------------

    def _is_protected(self, name):
        return name.partition(".")[0] in self._packages

    def _scan_modules(self):
        """Fingerprint the protected modules imported since the last scan."""
        new = [(name, module) for name, module in list(_modules.items())
               if name not in self._known and isinstance(module, _ModuleType)
               and self._is_protected(name)]
        self._module_count = len(_modules)
        if not new:
            return
        values = []
        for name, module in new:
            self._known.add(name)
            self._modules.append((name, module, type(module)))
            self._module_prints.items.append(_Fingerprint(
                vars(module), name, keep=lambda key, value, name=name:
                _modules.get(f"{name}.{key}") is value))
            for value in list(vars(module).values()):
                if isinstance(value, type) and getattr(value, "__module__", None) == name:
                    if value.__flags__ & _HEAPTYPE:
                        self._class_prints.items.append(self._class_print(value))
                        values.extend(vars(value).values())
                else:
                    values.append(value)
        self._add_functions(values)
        self._module_prints.refresh()
        self._class_prints.refresh()

    def _add_functions(self, values):
        seen = set(map(id, self._functions))
        for value in values:
            value = getattr(value, "__func__", value)  # classmethod, staticmethod
            if hasattr(value, "cache_clear") and hasattr(value, "cache_info"):
                self._caches.append(value)  # functools.lru_cache: results can be poisoned
            # numpy's dispatchers and functools wrappers call a function kept as an attribute.
            for candidate in (value, getattr(value, "_implementation", None),
                              getattr(value, "__wrapped__", None)):
                if type(candidate) is _FunctionType and id(candidate) not in seen:
                    seen.add(id(candidate))
                    self._functions.append(candidate)
                    self._cells.extend(cell for cell in candidate.__closure__ or ()
                                       if self._filled(cell))
        self._accept_functions()

    def _accept_functions(self):
        self._function_values = tuple(list(map(get, self._functions))
                                      for get in (_get_code, _get_defaults, _get_kwdefaults))
        self._cell_values = list(map(_get_contents, self._cells))

    @staticmethod
    def _class_print(cls):
        return _Fingerprint(cls.__dict__, cls.__qualname__,
                            _partial(type.__setattr__, cls),
                            _partial(type.__delattr__, cls))

    @staticmethod
    def _filled(cell):
        try:
            cell.cell_contents
        except ValueError:
            return False
        return True

    def _functions_changed(self):
        return not all(_all_same(map(get, self._functions), values) for get, values in
                       zip((_get_code, _get_defaults, _get_kwdefaults), self._function_values))

    def _cells_changed(self):
        try:
            return not _all_same(map(_get_contents, self._cells), self._cell_values)
        except ValueError:  # a cell was emptied
            return True

    def record(self, names):
        """Protect the current values of ``names`` in the user namespace (an instructor's)."""
        for name in names:
            if name in self._student_names or name not in self._ns:
                continue
            value = self._ns[name]
            self._protected[name] = value
            if isinstance(value, type):
                self._trusted_types.add(value)

    def accept(self, names=()):
        """After an instructor's cell: its names and what it changed are the state to keep.

        Only right after :meth:`restore` (which the grader runs before each instructor cell):
        what student code did before the cell must not become the state to keep.
        """
        if not self._restored:
            raise RuntimeError("the grader's restore step before this cell did not complete")
        self._restored = False
        self.record(names)
        for prints in (self._module_prints, self._class_prints):
            changed = prints.changed()
            for fingerprint in changed:
                fingerprint.accept()
            if changed:
                prints.refresh()
        if self._functions_changed() or self._cells_changed():
            self._accept_functions()
        if len(_modules) != self._module_count:
            self._scan_modules()
        self._snapshot_state()

    # --- restore ------------------------------------------------------------------------------

    def _note(self, text, name=""):
        # Library internals change as libraries work; only changes to public names are told.
        if text not in self._notes and not any(part.startswith("_") for part in
                                               name.split(".") if part):
            self._notes.append(text)

    def _restore_dict(self, fingerprint):
        """Put a changed dict back; return True if it keeps legitimately added keys."""
        mapping, old, label = fingerprint.mapping, fingerprint.copy, fingerprint.label
        kept = False
        for key in [key for key in list(mapping) if key not in old]:
            if fingerprint.keep is not None and fingerprint.keep(key, mapping[key]):
                kept = True
                continue
            fingerprint.deleter(key)
            self._note(f"{label}.{key} was added", f"{label}.{key}")
        for key, value in old.items():
            if not same(value, mapping.get(key, MISSING)):
                fingerprint.setter(key, value)
                self._note(f"{label}.{key} was replaced or deleted", f"{label}.{key}")
        if kept:
            fingerprint.accept()
        return kept

    def _restore_modules(self):
        for name, module, module_type in self._modules:
            if type(module) is not module_type:
                module.__class__ = module_type
                self._note(f"the type of module {name} was changed")
        for prints in (self._module_prints, self._class_prints):
            if any([self._restore_dict(f) for f in prints.changed()]):
                prints.refresh()  # submodules imported since: the new state to keep
        tampered = False
        if self._functions_changed():
            tampered = True
            for function, code, defaults, kwdefaults in zip(self._functions,
                                                            *self._function_values):
                if function.__code__ is not code:
                    self._note(f"the code of {function.__qualname__} was replaced",
                               function.__qualname__)
                    function.__code__ = code
                function.__defaults__, function.__kwdefaults__ = defaults, kwdefaults
        if self._cells_changed():
            tampered = True
            for cell, value in zip(self._cells, self._cell_values):
                cell.cell_contents = value
            self._note("a closure of a protected function was changed")
        if tampered:
            for cache in self._caches:  # results computed by tampered code must go
                cache.cache_clear()

    def _put_back(self, values):
        ns = self._ns
        for name, value in values.items():
            if not same(value, ns.get(name, MISSING)):
                if value is MISSING:
                    del ns[name]
                else:
                    ns[name] = value
                self._note(f"the instructor's name {name!r} was rebound or deleted", name)

    def restore(self):
        """Put everything snapshotted back; raise RuntimeError if student threads still run.

        The instructor's names get the values their cells last gave them, and the functions
        the student defined since the last restore are wrapped.
        """
        self._restore_sys()
        self._restore_modules()
        self._restore_shell()
        self._put_back(self._protected)
        self._wrap_namespace()
        self._check_threads()
        self._restored = True

    def _after_call(self, names):
        # After a student's function: the instructor's names as they were when it was called
        # (the caller, a test, may have rebound them itself), everything else as snapshotted.
        self._restore_sys()
        self._restore_modules()
        self._restore_shell()
        self._put_back(names)
        self._check_threads()

    def verdict(self, nonce):
        """Publish ``nonce`` and the tampering undone so far: this cell ran to its end."""
        self._publish({self.MIME: {"nonce": nonce, "notes": list(self._notes)}}, metadata={})
