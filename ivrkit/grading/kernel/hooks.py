"""The grader's hold on Python's and IPython's hooks, inside a grading kernel.

Part of the guard (:mod:`ivrkit.grading.kernel.guard`, which explains the whole): like it, this file is
sent into the grading kernel as text and relies on nothing but the standard library.
:class:`HookState` snapshots and restores ``sys.modules``, the ``sys`` hooks (excepthook,
displayhook, trace and profile functions, import hooks, standard streams) and the IPython
shell's and kernel's hooks (input and AST transformers, custom exception handlers, event
callbacks, message handlers, and every method an instance could override). The fingerprints
here compare dicts by the identity of what they hold, at C speed.

>>> _all_same([print], [print])
True
"""

import itertools
import sys
import threading
import types
from operator import is_

try:  # sent into a kernel after calls.py's text, whose names are then already here
    MISSING
except NameError:
    from ivrkit.grading.kernel.calls import MISSING, same

# Taken once, before any student code runs (see calls.py): the guard's own tools.
_chain = itertools.chain.from_iterable
_settrace, _gettrace = sys.settrace, sys.gettrace
_setprofile, _getprofile = sys.setprofile, sys.getprofile
_thread_settrace, _thread_setprofile = threading.settrace, threading.setprofile
_threads = threading.enumerate
_modules, _meta_path, _path_hooks = sys.modules, sys.meta_path, sys.path_hooks
_ModuleType = types.ModuleType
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


class HookState:
    """The part of the guard that holds ``sys`` and IPython state.

    Expects of the class it is mixed into: ``_shell``, ``_cell_files``, ``_depth`` and
    ``_watch_function`` (see calls.py), ``_is_protected(name)`` and ``_note(text)``.
    """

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
