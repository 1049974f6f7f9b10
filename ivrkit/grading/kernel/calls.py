"""The grader's watch on the student's functions, inside a grading kernel.

Part of the guard (:mod:`ivrkit.grading.kernel.guard`, which explains the whole): like it, this file is
sent into the grading kernel as text and relies on nothing but the standard library.
:class:`StudentCalls` wraps every function the student's cells define. While a wrapped function
runs, a profile function watches for direct calls to the simulator's ground truth, and for calls,
by any route, to the kit's own answer to that function's exercise (the functions the solution
cell's ``metadata.ivrkit.kit_answers`` lists, and the private helpers of their modules that they
call): a graded function that reaches its own exercise's answer fails, with a message naming the
call. An answer is recognised by what it is, not only by which object it is: code compiled again
from an answer's own file (its module imported a second time, under any name) and code that does
what an answer's does (:func:`fingerprint`: a copy of its source compiled anew, anywhere but in
the notebook's own cells, whose copies the similarity report finds) count as that answer, and the
message names the route. The kit's answers to *other* exercises may stand in for earlier
stages. When a wrapped function returns, the guard puts back whatever it changed, and its result
is refused if it holds objects of the student's own classes (an ``__eq__`` that always says True
would pass any comparison).

>>> same(print, print)
True
"""

import dis
import functools
import importlib
import os
import sys
import threading
import types

MISSING = object()
_PLAIN = (type(None), bool, int, float, complex, str, bytes)
# Taken once, before any student code runs: the guard never looks these up again, so a student
# who replaces sys.setprofile, types.MethodType or functools.wraps changes nothing here. (The
# builtins, len and all included, are a snapshot too: the grader runs this code with a copy.)
_setprofile, _getprofile = sys.setprofile, sys.getprofile
_current_frames = sys._current_frames
_threads = threading.enumerate
_wraps = functools.wraps
_FunctionType, _MethodType, _CodeType, _ModuleType = (types.FunctionType, types.MethodType,
                                                      types.CodeType, types.ModuleType)
_modules = sys.modules
_realpath = os.path.realpath
_instructions = dis.get_instructions
_CONST_OPS, _NAME_OPS = frozenset(dis.hasconst), frozenset(dis.hasname)
_JUMP_OPS = frozenset(dis.hasjrel) | frozenset(dis.hasjabs)
_SAME_OP = {"LOAD_METHOD": "LOAD_ATTR"}  # see fingerprint()
_DROPPED_OPS = frozenset({"PUSH_NULL", "EXTENDED_ARG"})
_HEAPTYPE = 1 << 9  # a class defined in Python (C types cannot be patched or spoofed)


def same(old, new):
    """True if ``new`` is ``old``, or the same bound method fetched again (a new object)."""
    if old is new:
        return True
    return (type(old) is _MethodType and type(new) is _MethodType
            and old.__self__ is new.__self__ and old.__func__ is new.__func__)


def _resolve(dotted):
    """The object a dotted name (``"ivrkit.vision.joint_angles"``) or ``"module:path"`` names."""
    module, _, path = dotted.partition(":")
    if not path:  # the longest importable prefix is the module, the rest attributes
        parts = dotted.split(".")
        for cut in range(len(parts) - 1, 0, -1):
            try:
                importlib.import_module(".".join(parts[:cut]))
            except Exception:
                continue
            module, path = ".".join(parts[:cut]), ".".join(parts[cut:])
            break
    value = _modules.get(module)
    if value is None:
        try:
            value = importlib.import_module(module)
        except Exception:
            return None
    for part in path.split("."):
        value = getattr(value, part, None)
    return value


def fingerprint(code):
    """What a code object does, whatever its file, line numbers, name or docstring.

    Its instructions (:func:`dis.get_instructions`), each with the constant it loads in place
    of the constant's index (nested code objects by their own fingerprints), the name it uses,
    or the instruction it jumps to: equal for an answer and a copy of its source compiled
    anew, in a copy of its module's namespace. CPython compiles a call of an imported module's
    function (``np.zeros(...)``) differently when it compiles a function alone, without the
    module's imports in sight (3.11: ``LOAD_METHOD`` for ``LOAD_ATTR``, with other inline
    caches, so other jump offsets; 3.12 and 3.13: a method load for ``LOAD_ATTR`` then
    ``PUSH_NULL``): instructions are compared by opname, name and jump target, not by their
    bytes, and ``PUSH_NULL`` and ``EXTENDED_ARG`` (a longer jump's) are left out.

    >>> def double(x):
    ...     return 2 * x
    >>> namespace = {}
    >>> exec(compile("def twice(y):\\n    'A copy, renamed.'\\n    return 2 * y", "<copy>", "exec"),
    ...      namespace)
    >>> fingerprint(double.__code__) == fingerprint(namespace["twice"].__code__)
    True
    >>> fingerprint(double.__code__) == fingerprint((lambda x: 3 * x).__code__)
    False
    """
    instructions, index = [], {}
    for instruction in _instructions(code):
        index[instruction.offset] = len(instructions)  # a dropped one's: the next kept one's
        if instruction.opname not in _DROPPED_OPS:
            instructions.append(instruction)
    steps = []
    for instruction in instructions:
        op = instruction.opcode
        if op in _CONST_OPS:
            argument = _constant(instruction.argval)
        elif op in _NAME_OPS:
            argument = instruction.argval
        elif op in _JUMP_OPS:
            argument = index.get(instruction.argval, instruction.argval)
        else:
            argument = instruction.arg
        steps.append((_SAME_OP.get(instruction.opname, instruction.opname), argument))
    return tuple(steps), code.co_names


def _constant(value):
    """A constant as :func:`fingerprint` compares it: by type and value, code by fingerprint."""
    kind = type(value)
    if kind is _CodeType:
        return fingerprint(value)
    if kind is tuple or kind is frozenset:
        return kind.__name__, kind(map(_constant, value))
    return kind.__name__, repr(value)


def _answer_codes(dotted):
    """``[(code, label, direct, top)]``: the code objects of a kit answer (its methods, if it is a
    class) and of the private helpers of its own module that it calls (``_joint_angles`` behind
    ``joint_angles``), recursively, with the functions nested in them; validators
    (``_check...``) are left out, since every function of the kit shares them.

    ``direct`` is True for the helpers: they count only when the student's own code calls them
    (an alias of ``_joint_angles``), not when another exercise's answer, an allowed stand-in,
    shares them on its way. ``top`` is True for a function's own code, False for the code
    nested in it (its comprehensions, lambdas and inner functions)."""
    value = _resolve(dotted)
    if isinstance(value, type):
        todo = [v for v in vars(value).values() if type(v) is _FunctionType]
    else:  # a bound method, or a C wrapper of a Python function (numpy's dispatchers)
        todo = [getattr(value, "__func__", None) or getattr(value, "_implementation", None)
                or getattr(value, "__wrapped__", None) or value]
    label = f"{dotted.replace(':', '.')}()"
    found, seen, first = [], set(), {id(getattr(f, "__code__", None)) for f in todo}
    while todo:
        function = todo.pop()
        if type(function) is not _FunctionType or id(function.__code__) in seen:
            continue
        codes = [function.__code__]
        while codes:
            code = codes.pop()
            if id(code) in seen:
                continue
            seen.add(id(code))
            found.append((code, label, id(code) not in first, code is function.__code__))
            codes += [c for c in code.co_consts if isinstance(c, _CodeType)]
            for name in code.co_names:
                helper = function.__globals__.get(name)
                if (name.startswith("_") and not name.startswith("_check")
                        and type(helper) is _FunctionType
                        and helper.__module__ == function.__module__):
                    todo.append(helper)
    return found


class StudentCalls:
    """The part of the guard that wraps, watches and checks the student's functions.

    Expects of the class it is mixed into: ``_ns`` (the user namespace), ``_protected``
    (instructor's names -> values), ``_cell_files``, ``_threads``, ``_trace`` (the trace and
    profile functions to restore), ``_note(text)`` and ``_after_call(names)``.
    """

    def _init_calls(self, student_names, truth_readers, kit_answers=None):
        self._student_names = frozenset(student_names)
        self._depth, self._violation, self._wrapped = 0, None, set()
        # kit_answers: {function name: (exercise, [dotted kit names])}. Per exercise, the
        # answers' code objects; per code object, the exercises it answers and its name.
        self._exercise_of = {name: exercise for name, (exercise, _) in (kit_answers or {}).items()}
        self._answer_codes, self._active, self._delegated = {}, {}, {}
        # The same answers compiled again: by (real path, qualified name) of the file they were
        # compiled from, and by fingerprint. Fingerprints are worked out only for a code with an
        # answer's number of arguments and names (and the answers' own, the first time such a
        # code runs), so that the codes of every other function cost a look-up or two.
        self._answer_files, self._copies, self._copy_shapes = {}, {}, {}
        self._answer_names, self._real_paths, self._recognised = set(), {}, []
        for exercise, names in {e: n for e, n in (kit_answers or {}).values()}.items():
            for dotted in names:
                for code, label, direct, top in _answer_codes(dotted):
                    self._answer_codes.setdefault(id(code), {})[exercise] = (label, direct)
                    if not top:
                        continue
                    path = self._real_path(code.co_filename)
                    self._answer_names.add(code.co_qualname)
                    self._answer_files.setdefault(path, {}).setdefault(
                        code.co_qualname, {})[exercise] = (
                        f"{label} loaded again from the kit's file {os.path.basename(path)}",
                        direct)
                    self._copy_shapes.setdefault((code.co_argcount, code.co_names), []).append(
                        (code, exercise, (f"a copy of {label} (its code compiled again)", direct)))
        self._watch_function = self._watch
        self._student_codes, self._truth_codes, self._truth_builtins = {}, {}, {}
        self._trusted_types = set()
        for reader in truth_readers:
            module, _, path = reader.partition(":")
            value = _modules.get(module)
            for part in path.split("."):
                value = getattr(value, part, None)
            if type(value) is _FunctionType:
                self._truth_codes[id(value.__code__)] = f"{path}()"
            elif callable(value):
                self._truth_builtins[id(value)] = f"{module}.{path}()"

    def _wrap_namespace(self):
        """Wrap the student's new functions and classes; drop untrustworthy answers."""
        ns = self._ns
        for name in list(ns):
            value = ns[name]
            if name in self._protected or name.startswith("_ivrkit"):
                continue
            if isinstance(value, type):
                if self._student_class(value):
                    for key, method in list(vars(value).items()):
                        if type(method) is _FunctionType and id(method) not in self._wrapped:
                            type.__setattr__(value, key, self._wrap(method))
            elif callable(value) and not isinstance(value, _ModuleType):
                if id(value) not in self._wrapped:
                    ns[name] = self._wrap(value, self._exercise_of.get(name))
            elif name in self._student_names:
                problem = self._untrusted(value)
                if problem:
                    del ns[name]
                    self._note(f"{name!r} was removed before the tests: it holds {problem}")

    def _check_threads(self):
        frames = _current_frames()
        for thread in _threads():
            if thread.ident in self._threads or not thread.is_alive():
                continue
            frame = frames.get(thread.ident)
            while frame is not None:
                if frame.f_code.co_filename in self._cell_files:
                    raise RuntimeError(
                        f"your code left a background thread running ({thread.name}); stop "
                        f"your threads before the tests run, they could interfere with grading")
                frame = frame.f_back

    def _untrusted(self, value, budget=None):
        """Describe what in ``value`` is of a class the student defined, or return None."""
        budget = [100_000] if budget is None else budget
        budget[0] -= 1
        kind = type(value)
        if budget[0] < 0 or kind in _PLAIN:
            return None
        for cls in kind.__mro__:
            if self._student_class(cls):
                return f"an object of class {kind.__name__} defined in your notebook"
        if isinstance(value, (list, tuple, set, frozenset)):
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

    def _student_class(self, cls):
        """True unless ``cls`` is a C type, the instructor's, or a library's (importable)."""
        if not cls.__flags__ & _HEAPTYPE or cls in self._trusted_types:
            return False
        module = cls.__module__  # a student may set __module__; being found there is the test
        found = _modules.get(module) if module != "__main__" else None
        for part in cls.__qualname__.split("."):
            found = getattr(found, part, None)
        return found is not cls

    def _learn_code(self, code):
        # The student's code objects: a function's own and those of the functions inside it.
        if id(code) not in self._student_codes:
            self._student_codes[id(code)] = code
            for constant in code.co_consts:
                if isinstance(constant, _CodeType):
                    self._learn_code(constant)

    def _real_path(self, filename):
        path = self._real_paths.get(filename)
        if path is None:
            path = self._real_paths[filename] = _realpath(filename)
        return path

    def _recognise(self, code):
        """The answers a code object not seen before is a recompiled copy of, or None; kept."""
        # Kept, so that its id is not reused by another code object while it is looked up.
        self._recognised.append(code)
        answers = None
        if code.co_filename not in self._cell_files:
            if code.co_qualname in self._answer_names:  # then its file's real path
                answers = self._answer_files.get(self._real_path(code.co_filename), {}).get(
                    code.co_qualname)
            pending = self._copy_shapes.get((code.co_argcount, code.co_names))
            if answers is None and pending is not None:
                while pending:  # the answers of this shape, fingerprinted once
                    answer, exercise, entry = pending.pop()
                    self._copies.setdefault(fingerprint(answer), {})[exercise] = entry
                answers = self._copies.get(fingerprint(code))
        self._answer_codes[id(code)] = answers
        return answers

    def _watch(self, frame, event, arg):
        """Profile function during a student's call: notes a direct read of the truth, and a
        call (from anywhere below) of the kit's answer to an exercise whose function is running."""
        if event == "call":
            if self._active:
                answers = self._answer_codes.get(id(frame.f_code), MISSING)
                if answers is MISSING:
                    answers = self._recognise(frame.f_code)
                if answers:
                    caller = frame.f_back
                    mine = caller is not None and id(caller.f_code) in self._student_codes
                    for exercise, (label, direct) in answers.items():
                        if (self._active.get(exercise) and exercise not in self._delegated
                                and (mine or not direct)):
                            self._delegated[exercise] = label
            caller = frame.f_back
            if id(frame.f_code) in self._truth_codes and caller is not None and (
                    id(caller.f_code) in self._student_codes):
                self._violation = self._truth_codes[id(frame.f_code)]
        elif event == "c_call" and id(arg) in self._truth_builtins and (
                id(frame.f_code) in self._student_codes):
            self._violation = self._truth_builtins[id(arg)]

    def _wrap(self, function, exercise=None):
        guard = self
        code = getattr(function, "__code__", None)
        if isinstance(code, _CodeType):
            self._learn_code(code)

        @_wraps(function)
        def call(*args, **kwargs):
            outermost = not guard._depth
            if outermost:
                ns = guard._ns
                names = {name: ns.get(name, MISSING) for name in guard._protected}
            guard._depth += 1
            if exercise is not None:
                guard._active[exercise] = guard._active.get(exercise, 0) + 1
            _setprofile(guard._watch_function)
            failed = None
            try:
                value = function(*args, **kwargs)
            except Exception as error:  # after reaching the answer, that is what the tests hear
                if exercise is None or exercise not in guard._delegated:
                    raise
                failed = error
            finally:
                watched = _getprofile() is guard._watch_function
                guard._depth -= 1
                if exercise is not None:
                    guard._active[exercise] -= 1
                if outermost:  # what inner calls change, their caller sees; tests do not
                    _setprofile(guard._trace[1])
                    guard._after_call(names)
            name = getattr(function, "__name__", "your function")
            if exercise is not None and exercise in guard._delegated:
                answer = guard._delegated[exercise]
                if not guard._active.get(exercise):
                    del guard._delegated[exercise]
                raise PermissionError(
                    f"{name}() called {answer}, the kit's own answer to this exercise; write "
                    f"the method yourself (the kit's answers to other exercises may stand in "
                    f"for earlier stages)") from failed
            if not watched:
                raise RuntimeError(f"{name}() changed Python's profile function, which the "
                                   f"grader uses to watch for reads of the simulator's truth")
            if guard._violation:
                reader = guard._violation
                if outermost:
                    guard._violation = None
                raise PermissionError(f"{name}() called {reader}, which reads the simulator's "
                                      f"ground truth; graded functions must work from their "
                                      f"inputs (images, angles, positions) alone")
            problem = guard._untrusted(value)
            if problem:
                raise TypeError(f"{name}() returned {problem}; return numbers, arrays, "
                                f"strings, lists, tuples or dicts of those instead")
            return value

        self._wrapped.add(id(call))
        return call
