"""The grader's guard: code that runs inside a grading kernel and undoes tampering.

:mod:`ivrkit.grading_exec` sends this file's text into each grading kernel and runs it there in a
namespace of its own (it is not imported as a module, so it is not in ``sys.modules`` for
student code to find by name). It relies on nothing but the standard library. Before any student
code runs, a :class:`Guard` takes a snapshot of what the tests rely on:

- the module dicts of the protected packages (numpy, ivrkit, builtins, math, ... and every
  package the instructor's cells import), the methods of their Python classes, and the code,
  defaults and closures of their Python functions;
- ``sys.modules`` entries, ``sys`` hooks (excepthook, displayhook, trace and profile functions,
  import hooks, standard streams);
- the IPython shell's and kernel's hooks: input and AST transformers, custom exception handlers,
  event callbacks, message handlers and every method an instance could override;
- the names the instructor's cells bind in the user namespace (test helpers, data), as
  :meth:`Guard.record` is told them.

:meth:`Guard.restore` puts all of it back. The grader calls it before each test cell, and wraps
every function the student's cells define so that it runs again the moment such a function
returns, even when a test calls it. A function's result may not contain objects of classes the
student defined (an object whose ``__eq__`` always says True would pass any comparison). A
background thread running student code fails the tests, as it could tamper while they run.
:meth:`Guard.verdict` publishes a nonce that only a cell that ran to its end can publish.

>>> Guard.MIME
'application/vnd.ivrkit.verdict+json'
"""

import functools
import sys
import threading
import types
from operator import attrgetter

_FunctionType = types.FunctionType
_ModuleType = types.ModuleType
_MISSING = object()
_get_code = attrgetter("__code__")
_get_defaults = attrgetter("__defaults__")
_get_kwdefaults = attrgetter("__kwdefaults__")
_get_contents = attrgetter("cell_contents")
_ids = functools.partial(map, id)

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
_PLAIN = (type(None), bool, int, float, complex, str, bytes)


def _same(old, new):
    """True if ``new`` is ``old``, or the same bound method fetched again (a new object)."""
    if old is new:
        return True
    return (type(old) is types.MethodType and type(new) is types.MethodType
            and old.__self__ is new.__self__ and old.__func__ is new.__func__)


class _Fingerprint:
    """Identities of a dict's keys and values, to see at C speed whether anything changed."""

    __slots__ = ("mapping", "copy", "keys", "values")

    def __init__(self, mapping):
        self.mapping, self.copy = mapping, dict(mapping)
        self.keys, self.values = list(_ids(mapping)), list(_ids(mapping.values()))

    def changed(self):
        return (list(_ids(self.mapping)) != self.keys
                or list(_ids(self.mapping.values())) != self.values)


class Guard:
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
    """

    MIME = "application/vnd.ivrkit.verdict+json"

    def __init__(self, shell, imports=(), student_names=()):
        import importlib

        for name in imports:
            try:
                importlib.import_module(name)
            except Exception:  # an instructor cell would fail on it too; not ours to judge
                pass
        self._shell, self._ns = shell, shell.user_ns
        self._publish = shell.display_pub.publish
        self._student_names = frozenset(student_names)
        self._notes, self._wrapped = [], set()
        tops = {name.partition(".")[0] for name in imports} | set(PROTECTED)
        self._packages = frozenset(tops - _UNPROTECTED)
        self._threads = {thread.ident for thread in threading.enumerate()}
        self._cell_files = shell.compile._filename_map
        self._trusted_types = set()
        self._protected = {}
        self._snapshot_modules()
        self._snapshot_sys()
        self._snapshot_shell()
        self.record(name for name in self._ns if not name.startswith("_"))

    # --- snapshot ---------------------------------------------------------------------------

    def _is_protected(self, name):
        return name.partition(".")[0] in self._packages

    def _snapshot_modules(self):
        self._sys_modules = dict(sys.modules)
        self._modules, self._classes, functions = [], [], []
        for name, module in list(sys.modules.items()):
            if not isinstance(module, _ModuleType) or not self._is_protected(name):
                continue
            self._modules.append((name, module, type(module), _Fingerprint(vars(module))))
            for value in list(vars(module).values()):
                if isinstance(value, type) and getattr(value, "__module__", None) == name:
                    if not (value.__flags__ & 512):  # Py_TPFLAGS_HEAPTYPE: C types are frozen
                        continue
                    self._classes.append((value, _Fingerprint(value.__dict__)))
                    functions.extend(vars(value).values())
                else:
                    functions.append(value)
        seen, self._functions, self._caches = set(), [], []
        for value in functions:
            value = getattr(value, "__func__", value)  # classmethod, staticmethod
            if hasattr(value, "cache_clear") and hasattr(value, "cache_info"):
                self._caches.append(value)  # functools.lru_cache: results can be poisoned
            # numpy's dispatchers and functools wrappers call a function kept as an attribute.
            for candidate in (value, getattr(value, "_implementation", None),
                              getattr(value, "__wrapped__", None)):
                if type(candidate) is _FunctionType and id(candidate) not in seen:
                    seen.add(id(candidate))
                    self._functions.append(candidate)
        self._cells = [cell for function in self._functions
                       for cell in (function.__closure__ or ()) if self._filled(cell)]
        self._function_state = self._function_fingerprint()
        self._function_values = tuple(list(map(get, self._functions))
                                      for get in (_get_code, _get_defaults, _get_kwdefaults))
        self._cell_state = list(_ids(map(_get_contents, self._cells)))
        self._cell_values = list(map(_get_contents, self._cells))

    @staticmethod
    def _filled(cell):
        try:
            cell.cell_contents
        except ValueError:
            return False
        return True

    def _function_fingerprint(self):
        functions = self._functions
        return (list(_ids(map(_get_code, functions))), list(_ids(map(_get_defaults, functions))),
                list(_ids(map(_get_kwdefaults, functions))))

    def _snapshot_sys(self):
        self._sys_hooks = {name: getattr(sys, name, None) for name in _SYS_HOOKS}
        self._trace = (sys.gettrace(), sys.getprofile(),
                       getattr(threading, "_trace_hook", None),
                       getattr(threading, "_profile_hook", None))
        self._import_hooks = (list(sys.meta_path), list(sys.path_hooks))

    def _snapshot_shell(self):
        shell = self._shell
        kernel = getattr(shell, "kernel", None)
        objects = [shell, shell.display_pub, shell.displayhook, shell.events, shell.compile,
                   shell.input_transformer_manager, shell.display_formatter]
        if kernel is not None:
            objects += [kernel, getattr(kernel, "session", None)]
        self._objects = []
        for obj in objects:
            if obj is None:
                continue
            state = dict(vars(obj))
            state.update(getattr(obj, "_trait_values", {}))
            self._objects.append((obj, state))
            for cls in type(obj).__mro__:
                if cls.__flags__ & 512 and cls not in {c for c, _ in self._classes}:
                    self._classes.append((cls, _Fingerprint(cls.__dict__)))
        self._lists = [(getattr(shell, name), list(getattr(shell, name))) for name in _SHELL_LISTS]
        manager = shell.input_transformer_manager
        self._lists += [(getattr(manager, name), list(getattr(manager, name)))
                        for name in _TRANSFORMER_LISTS]
        self._lists += [(callbacks, list(callbacks))
                        for callbacks in shell.events.callbacks.values()]
        self._dicts = [_Fingerprint(shell.events.callbacks)]
        for name in ("shell_handlers", "control_handlers"):
            handlers = getattr(kernel, name, None)
            if isinstance(handlers, dict):
                self._dicts.append(_Fingerprint(handlers))
        self._custom_exc = (shell.custom_exceptions, shell.CustomTB)

    # --- the user namespace ---------------------------------------------------------------

    def record(self, names):
        """Protect the current values of ``names`` in the user namespace (an instructor's)."""
        for name in names:
            if name in self._student_names or name not in self._ns:
                continue
            value = self._ns[name]
            self._protected[name] = value
            if isinstance(value, type):
                self._trusted_types.add(value)

    # --- restore ------------------------------------------------------------------------------

    def _note(self, text):
        if text not in self._notes:
            self._notes.append(text)

    def _restore_dict(self, fingerprint, label, setter=None, deleter=None, keep=None):
        if not fingerprint.changed():
            return
        mapping, old = fingerprint.mapping, fingerprint.copy
        for key in [key for key in list(mapping) if key not in old]:
            if keep is None or not keep(key, mapping[key]):
                (deleter or mapping.__delitem__)(key)
                self._note(f"{label}.{key} was added")
        for key, value in old.items():
            if not _same(value, mapping.get(key, _MISSING)):
                (setter or mapping.__setitem__)(key, value)
                self._note(f"{label}.{key} was replaced or deleted")

    def _restore_modules(self):
        for name, module, module_type, fingerprint in self._modules:
            if type(module) is not module_type:
                module.__class__ = module_type
                self._note(f"the type of module {name} was changed")
            self._restore_dict(fingerprint, name, keep=lambda key, value, name=name:
                               sys.modules.get(f"{name}.{key}") is value)
        for cls, fingerprint in self._classes:
            self._restore_dict(fingerprint, cls.__qualname__,
                               functools.partial(type.__setattr__, cls),
                               functools.partial(type.__delattr__, cls))
        tampered = False
        if self._function_fingerprint() != self._function_state:
            tampered = True
            for function, code, defaults, kwdefaults in zip(self._functions,
                                                            *self._function_values):
                if function.__code__ is not code:
                    self._note(f"the code of {function.__qualname__} was replaced")
                    function.__code__ = code
                function.__defaults__, function.__kwdefaults__ = defaults, kwdefaults
        if list(_ids(map(_get_contents, self._cells))) != self._cell_state:
            tampered = True
            for cell, value in zip(self._cells, self._cell_values):
                cell.cell_contents = value
            self._note("a closure of a protected function was changed")
        if tampered:
            for cache in self._caches:  # results computed by tampered code must go
                cache.cache_clear()

    def _restore_sys(self):
        for name, value in self._sys_hooks.items():
            if not _same(value, getattr(sys, name, None)):
                setattr(sys, name, value)
                self._note(f"sys.{name} was replaced")
        trace, profile, thread_trace, thread_profile = self._trace
        if sys.gettrace() is not trace or sys.getprofile() is not profile:
            self._note("a trace or profile function was set")
        sys.settrace(trace)
        sys.setprofile(profile)
        threading.settrace(thread_trace)
        threading.setprofile(thread_profile)
        for current, old in zip((sys.meta_path, sys.path_hooks), self._import_hooks):
            if current != old:
                current[:] = old
                self._note("the import system's hooks were changed")
        for name, module in list(sys.modules.items()):
            old = self._sys_modules.get(name, _MISSING)
            if old is _MISSING:
                if self._is_protected(name) and not self._real_module(name, module):
                    del sys.modules[name]
                    self._note(f"sys.modules[{name!r}] was added")
            elif module is not old:
                sys.modules[name] = old
                self._note(f"sys.modules[{name!r}] was replaced")
        for name, old in self._sys_modules.items():
            if name not in sys.modules and self._is_protected(name):
                sys.modules[name] = old

    def _real_module(self, name, module):
        spec = getattr(module, "__spec__", None)
        origin = getattr(spec, "origin", None) or ""
        return (type(module) is _ModuleType and bool(origin)
                and origin not in self._cell_files and not origin.startswith("<"))

    def _restore_shell(self):
        shell = self._shell
        for obj, state in self._objects:
            current = dict(vars(obj))
            current.update(getattr(obj, "_trait_values", {}))
            for key, value in current.items():
                old = state.get(key, _MISSING)
                if _same(old, value) or not (callable(value) or callable(old)):
                    continue
                if old is _MISSING:
                    if key in vars(obj):
                        delattr(obj, key)
                else:
                    setattr(obj, key, old)
                self._note(f"the kernel's {type(obj).__name__}.{key} was changed")
        for current, old in self._lists:
            if list(_ids(current)) != list(_ids(old)):
                current[:] = old
                self._note("IPython's input, AST or event hooks were changed")
        for fingerprint in self._dicts:
            self._restore_dict(fingerprint, "the kernel's handlers")
        if (shell.custom_exceptions, shell.CustomTB) != self._custom_exc:
            shell.custom_exceptions, shell.CustomTB = self._custom_exc
            self._note("an IPython custom exception handler was set")

    def _restore_namespace(self):
        ns = self._ns
        for name, value in self._protected.items():
            if not _same(value, ns.get(name, _MISSING)):
                ns[name] = value
                self._note(f"the instructor's name {name!r} was rebound or deleted")
        for name in list(ns):
            value = ns[name]
            if name in self._protected or name.startswith("_ivrkit"):
                continue
            if isinstance(value, type):
                if value.__module__ == "__main__" and value not in self._trusted_types:
                    self._wrap_methods(value)
            elif callable(value) and not isinstance(value, _ModuleType):
                if id(value) not in self._wrapped:
                    ns[name] = self._wrap(value)
            elif name in self._student_names:
                problem = self._untrusted(value)
                if problem:
                    del ns[name]
                    self._note(f"{name!r} was removed before the tests: it holds {problem}")

    def _check_threads(self):
        frames = sys._current_frames()
        for thread in threading.enumerate():
            if thread.ident in self._threads or not thread.is_alive():
                continue
            frame = frames.get(thread.ident)
            while frame is not None:
                if frame.f_code.co_filename in self._cell_files:
                    raise RuntimeError(
                        f"your code left a background thread running ({thread.name}); "
                        f"stop your threads before the tests run, they could interfere "
                        f"with grading")
                frame = frame.f_back

    def restore(self):
        """Put everything snapshotted back; raise RuntimeError if student threads still run."""
        self._restore_sys()
        self._restore_modules()
        self._restore_shell()
        self._restore_namespace()
        self._check_threads()

    # --- student functions and their results ----------------------------------------------------

    def _untrusted(self, value, budget=None):
        budget = [100_000] if budget is None else budget
        budget[0] -= 1
        if budget[0] < 0 or isinstance(value, _PLAIN) and type(value) in _PLAIN:
            return None
        kind = type(value)
        for cls in kind.__mro__:
            if cls.__module__ == "__main__" and cls not in self._trusted_types:
                return f"an object of class {kind.__name__} defined in your notebook"
        if kind in (list, tuple, set, frozenset) or isinstance(value, tuple):
            items = value
        elif kind is dict:
            items = [*value.keys(), *value.values()]
        elif kind.__name__ == "ndarray" and value.dtype == object:
            items = value.ravel().tolist()
        elif hasattr(kind, "__dataclass_fields__"):
            items = [getattr(value, field, None) for field in kind.__dataclass_fields__]
        else:
            return None
        for item in items:
            problem = self._untrusted(item, budget)
            if problem:
                return problem
        return None

    def _wrap_methods(self, cls):
        for key, value in list(vars(cls).items()):
            if type(value) is _FunctionType and id(value) not in self._wrapped:
                type.__setattr__(cls, key, self._wrap(value))

    def _wrap(self, function):
        guard = self

        @functools.wraps(function)
        def call(*args, **kwargs):
            try:
                value = function(*args, **kwargs)
            finally:
                guard.restore()
            problem = guard._untrusted(value)
            if problem:
                name = getattr(function, "__name__", "your function")
                raise TypeError(f"{name}() returned {problem}; return numbers, arrays, "
                                f"strings, lists, tuples or dicts of those instead")
            return value

        self._wrapped.add(id(call))
        return call

    # --- verdicts -------------------------------------------------------------------------------

    def verdict(self, nonce):
        """Publish ``nonce`` and the tampering undone so far: this cell ran to its end."""
        self._publish({self.MIME: {"nonce": nonce, "notes": list(self._notes)}}, metadata={})
