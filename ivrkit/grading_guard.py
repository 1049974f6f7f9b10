"""The grader's guard: code that runs inside a grading kernel and undoes tampering.

:mod:`ivrkit.grading_exec` sends the text of :mod:`ivrkit.grading_calls` and of this file into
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
(:class:`ivrkit.grading_calls.StudentCalls`) so that the same restoring happens the moment it
returns, even when a test calls it. :meth:`Guard.verdict` publishes a nonce: only a cell that
ran to its end can.

>>> Guard.MIME
'application/vnd.ivrkit.verdict+json'
"""

import functools
import itertools
import sys
import threading
import types
from operator import attrgetter, is_

try:  # sent into a kernel after grading_calls' text, whose names are then already here
    StudentCalls
except NameError:
    from ivrkit.grading_calls import _HEAPTYPE, MISSING, StudentCalls, same

# Taken once, before any student code runs (see grading_calls): the guard's own tools.
_chain, _partial = itertools.chain.from_iterable, functools.partial
_settrace, _gettrace = sys.settrace, sys.gettrace
_setprofile, _getprofile = sys.setprofile, sys.getprofile
_thread_settrace, _thread_setprofile = threading.settrace, threading.setprofile
_threads = threading.enumerate
_modules, _meta_path, _path_hooks = sys.modules, sys.meta_path, sys.path_hooks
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
_SYS_HOOKS = ("excepthook", "displayhook", "breakpointhook", "unraisablehook", "stdout",
              "stderr", "stdin")
_SHELL_LISTS = ("input_transformers_cleanup", "input_transformers_post", "ast_transformers")
_TRANSFORMER_LISTS = ("cleanup_transforms", "line_transforms", "token_transformers")


def _all_same(current, old):
    """True if two sequences hold the very same objects (compared at C speed, by identity)."""
    return all(map(is_, current, old))


class _Fingerprint:
    """A dict's keys and values as they were, to see at C speed whether anything changed.

    ``label`` names the dict in notes; ``setter`` and ``deleter`` change it (a class's
    ``__dict__`` is read-only); ``keep(key, value)`` says whether an added key is legitimate.
    """

    __slots__ = ("mapping", "copy", "keys", "values", "label", "setter", "deleter", "keep")

    def __init__(self, mapping, label="", setter=None, deleter=None, keep=None):
        self.mapping, self.label, self.keep = mapping, label, keep
        self.setter = setter or mapping.__setitem__
        self.deleter = deleter or mapping.__delitem__
        self.accept()

    def accept(self):
        """Take the dict as it is now as the state to restore."""
        self.copy = dict(self.mapping)
        self.keys, self.values = list(self.copy), list(self.copy.values())

    def changed(self):
        mapping = self.mapping
        return (len(mapping) != len(self.keys) or not _all_same(mapping, self.keys)
                or not _all_same(mapping.values(), self.values))


class _Fingerprints:
    """Many dicts' fingerprints, checked all at once in one C-speed pass."""

    def __init__(self):
        self.items = []
        self.refresh()

    def refresh(self):
        self.sizes = [len(f.mapping) for f in self.items]
        self.keys = [key for f in self.items for key in f.mapping]
        self.values = [value for f in self.items for value in f.mapping.values()]

    def changed(self):
        """Return the fingerprints whose dicts changed (an empty list, quickly, if none)."""
        chain = _chain
        mappings = [f.mapping for f in self.items]
        if (list(map(len, mappings)) == self.sizes and _all_same(chain(mappings), self.keys)
                and _all_same(chain(map(_values, mappings)), self.values)):
            return []
        return [f for f in self.items if f.changed()]


def _values(mapping):
    return mapping.values()


class Guard(StudentCalls):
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
    """

    MIME = "application/vnd.ivrkit.verdict+json"

    def __init__(self, shell, imports=(), student_names=(), truth_readers=()):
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
        self._init_calls(student_names, truth_readers)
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

    def _shell_objects(self):
        shell = self._shell
        kernel = getattr(shell, "kernel", None)
        objects = [shell, shell.display_pub, shell.displayhook, shell.events, shell.compile,
                   shell.input_transformer_manager, shell.display_formatter, kernel,
                   getattr(kernel, "session", None)]
        return [obj for obj in objects if obj is not None]

    def _snapshot_shell_classes(self):
        known = {f.label for f in self._class_prints.items}
        for obj in self._shell_objects():
            for cls in type(obj).__mro__:
                label = f"{cls.__module__}.{cls.__qualname__}"
                if cls.__flags__ & _HEAPTYPE and label not in known:
                    known.add(label)
                    self._class_prints.items.append(self._class_print(cls))
        self._class_prints.refresh()

    def _snapshot_state(self):
        """Snapshot the sys, IPython and kernel state (cheap: taken after every instructor cell)."""
        shell = self._shell
        self._sys_modules = dict(_modules)
        self._sys_hooks = {name: getattr(sys, name, None) for name in _SYS_HOOKS}
        self._trace = (_gettrace(), _getprofile(), getattr(threading, "_trace_hook", None),
                       getattr(threading, "_profile_hook", None))
        self._import_hooks = (list(_meta_path), list(_path_hooks))
        self._threads = {thread.ident for thread in _threads()}
        self._objects = []
        for obj in self._shell_objects():
            state = dict(vars(obj))
            state.update(getattr(obj, "_trait_values", {}))
            self._objects.append((obj, state))
        manager = shell.input_transformer_manager
        lists = [getattr(shell, name) for name in _SHELL_LISTS]
        lists += [getattr(manager, name) for name in _TRANSFORMER_LISTS]
        self._lists = [(items, list(items)) for items in lists + list(
            shell.events.callbacks.values())]
        self._dicts = [_Fingerprint(shell.events.callbacks, "IPython's events")]
        kernel = getattr(shell, "kernel", None)
        for name in ("shell_handlers", "control_handlers"):
            handlers = getattr(kernel, name, None)
            if isinstance(handlers, dict):
                self._dicts.append(_Fingerprint(handlers, f"the kernel's {name}"))
        self._custom_exc = (shell.custom_exceptions, shell.CustomTB)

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

    def _restore_sys(self):
        for name, value in self._sys_hooks.items():
            if not same(value, getattr(sys, name, None)):
                setattr(sys, name, value)
                self._note(f"sys.{name} was replaced")
        trace, profile, thread_trace, thread_profile = self._trace
        if self._depth:  # inside a student's call the grader's watch is the profile function
            profile = self._watch_function
        if _gettrace() is not trace or _getprofile() is not profile:
            self._note("a trace or profile function was set")
            _settrace(trace)
            _setprofile(profile)
        _thread_settrace(thread_trace)
        _thread_setprofile(thread_profile)
        for current, old in zip((_meta_path, _path_hooks), self._import_hooks):
            if len(current) != len(old) or not _all_same(current, old):
                current[:] = old
                self._note("the import system's hooks were changed")
        for name, module in list(_modules.items()):
            old = self._sys_modules.get(name, MISSING)
            if old is MISSING:
                if self._is_protected(name) and not self._real_module(module):
                    del _modules[name]
                    self._note(f"_modules[{name!r}] was added")
            elif module is not old:
                _modules[name] = old
                self._note(f"_modules[{name!r}] was replaced")
        for name, old in self._sys_modules.items():
            if name not in _modules and self._is_protected(name):
                _modules[name] = old

    def _real_module(self, module):
        origin = getattr(getattr(module, "__spec__", None), "origin", None) or ""
        return (type(module) is _ModuleType and bool(origin)
                and origin not in self._cell_files and not origin.startswith("<"))

    def _restore_shell(self):
        shell = self._shell
        for obj, state in self._objects:
            current = dict(vars(obj))
            current.update(getattr(obj, "_trait_values", {}))
            for key, value in current.items():
                old = state.get(key, MISSING)
                if same(old, value) or not (callable(value) or callable(old)):
                    continue
                if old is MISSING:
                    if key in vars(obj):
                        delattr(obj, key)
                else:
                    setattr(obj, key, old)
                self._note(f"the kernel's {type(obj).__name__}.{key} was changed")
        for current, old in self._lists:
            if len(current) != len(old) or not _all_same(current, old):
                current[:] = old
                self._note("IPython's input, AST or event hooks were changed")
        for fingerprint in self._dicts:
            if fingerprint.changed():
                self._restore_dict(fingerprint)
        if not all(map(same, self._custom_exc, (shell.custom_exceptions, shell.CustomTB))):
            shell.custom_exceptions, shell.CustomTB = self._custom_exc
            self._note("an IPython custom exception handler was set")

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
