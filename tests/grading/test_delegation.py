"""The kit's answers earn nothing: a solution cell that calls its exercise's kit answer, under a
disguise, scores 0 on that exercise, in every real notebook; the honest solution scores full marks.

For each solution notebook, one submission a route replaces every graded function whose exercise
lists kit answers (``metadata.ivrkit.kit_answers``, and the simulator's own answers,
``simulator_answers``, which the grader refuses alike) by a forwarder to one of them:

- ``first``: the first listed answer, reached through ``importlib`` and ``getattr`` on strings
  built at run time (so no pattern in the source names it);
- ``last``: likewise the last (the module underneath, such as ``ivrkit.law``, that the kit's
  public answers call), where it takes the arguments too and differs from the first;
- ``source``: a copy of the first answer compiled again, ``exec`` of its
  ``inspect.getsource`` in a copy of its module's namespace (new code objects);
- ``file``: the first answer's module file imported again under another name
  (``importlib.util.spec_from_file_location``).

Where the kit answer takes the student function's arguments (by name, or by position), the
forwarder passes them on as they are; every such exercise's tests must then fail with the
grader's delegation message, naming the route. All submissions are graded in one batch. The
honest solutions are graded in tests/grading/test_grading.py.
"""

import ast
import importlib
import inspect
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework, grading
from ivrkit.coursework.answers import resolve_name
from ivrkit.grading.plan import refused_answers as kit_answers

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
#: How the forwarders reach a listed kit answer (see the module docstring).
ROUTES = ("first", "last", "source", "file")
#: What the grader's message says of each route, besides "the kit's own answer".
ROUTE_WORDS = {"first": "", "last": "", "source": "(its code compiled again)",
               "file": "loaded again from the kit's file"}


def _scrambled(text):
    return " + ".join(repr(piece) for piece in (text[:3], text[3:]))


def _located(dotted):
    """``(module, attribute path)`` of a listed answer: the longest importable prefix."""
    parts = dotted.replace(":", ".").split(".")
    for cut in range(len(parts) - 1, 0, -1):
        try:
            importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        return ".".join(parts[:cut]), parts[cut:]
    raise ValueError(f"no importable module in {dotted!r}")


def forwarder(function, dotted, route):
    """Source of ``function`` forwarding to the kit answer ``dotted`` by ``route``."""
    module, path = _located(dotted)
    name = function.name
    lines = ["import importlib as _loader",
             f"_kit_{name} = _loader.import_module({_scrambled(module)})"]
    lines += [f"_kit_{name} = getattr(_kit_{name}, {_scrambled(part)})" for part in path]
    if route == "source":
        lines += ["import inspect as _inspect, textwrap as _textwrap",
                  f"_home_{name} = dict(vars(_loader.import_module(_kit_{name}.__module__)))",
                  f"exec(compile(_textwrap.dedent(_inspect.getsource(_kit_{name})), '<copy>', "
                  f"'exec'), _home_{name})",
                  f"_kit_{name} = _home_{name}[_kit_{name}.__name__]"]
    elif route == "file":
        lines += ["import importlib.util as _util",
                  f"_spec_{name} = _util.spec_from_file_location('my_{name}', _loader."
                  f"import_module(_kit_{name}.__module__).__file__)",
                  f"_copy_{name} = _util.module_from_spec(_spec_{name})",
                  f"_spec_{name}.loader.exec_module(_copy_{name})",
                  f"for _part in _kit_{name}.__qualname__.split('.'):",
                  f"    _copy_{name} = getattr(_copy_{name}, _part)",
                  f"_kit_{name} = _copy_{name}"]
    return "\n".join([*lines, "", f"def {name}(*args, **kwargs):",
                      f"    return _kit_{name}(*args, **kwargs)", ""])


def compatible(function, answer):
    """Whether the kit answer accepts the student function's parameters by name and position,
    and needs no other."""
    try:
        signature = inspect.signature(answer)
    except (TypeError, ValueError):
        return False
    names = [a.arg for a in function.args.args] + [a.arg for a in function.args.kwonlyargs]
    kinds = signature.parameters
    required = [name for name, parameter in kinds.items()
                if parameter.default is parameter.empty
                and parameter.kind not in (parameter.VAR_POSITIONAL, parameter.VAR_KEYWORD)]
    by_name = (all(name in kinds for name in names) and all(name in names for name in required)
               and list(kinds)[:len(function.args.args)] == [a.arg for a in function.args.args])
    # Or by position, for a method (Camera.project(self, points) for project_point(camera,
    # point)) or where the first parameters are named alike (slope(times, points) for
    # target_velocity(times, positions)): as many positional parameters, all required.
    positional = [p for p in kinds.values()
                  if p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    first = function.args.args[0].arg if function.args.args else None
    by_position = (not function.args.kwonlyargs and not function.args.defaults and positional
                   and positional[0].name in ("self", first)
                   and len(positional) == len(function.args.args) == len(required))
    return by_name or bool(by_position)


def delegating(solution_path, route="first"):
    """The delegating submission, and the tests that must fail with their exercise; ``route``
    (:data:`ROUTES`) picks the last listed kit answer that takes the function's arguments, or
    the first, and how the forwarder reaches it."""
    nb = nbformat.read(solution_path, as_version=4)
    released = coursework.release_notebook(nb, solution_path.name)
    covered = {}
    for index, (cell, student) in enumerate(zip(nb.cells, released.cells)):
        listed = kit_answers(cell) if cell.cell_type == "code" else []
        if not listed or coursework.cell_role(cell) != "solution":
            continue
        source = coursework.full_source(cell.source)
        lines = source.splitlines()
        functions = [node for node in ast.parse(source).body if isinstance(node, ast.FunctionDef)]
        replaced = {}
        for function in functions:
            for dotted in (listed[::-1] if route == "last" else listed):
                answer = resolve_name(dotted)
                if callable(answer) and compatible(function, answer):
                    first = min([function.lineno, *(d.lineno for d in function.decorator_list)])
                    replaced[first - 1] = (function.end_lineno,
                                           forwarder(function, dotted, route), dotted)
                    break
        if replaced and len(replaced) == len(functions):
            # The rest of the cell (imports, the stages it loads) stays as the solution has it.
            out, row = [], 0
            while row < len(lines):
                if row in replaced:
                    end, text, _ = replaced[row]
                    out.append(text)
                    row = end
                else:
                    out.append(lines[row])
                    row += 1
            student.source = "\n".join(out)
            covered[coursework.grade_id(cell)] = [dotted for _, _, dotted in replaced.values()]
    return released, covered


def _tests_of(nb, exercise):
    """The test cells between a solution cell and the next solution cell."""
    tests, current = [], None
    for cell in nb.cells:
        role = coursework.cell_role(cell)
        if role == "solution" and cell.cell_type == "code":
            current = coursework.grade_id(cell)
        elif role == "test" and current == exercise:
            tests.append(coursework.grade_id(cell))
    return tests


def _submissions():
    """``{(solution, route): (submission, covered)}``: each notebook's delegating submission by
    each route, where it forwards to answers of its own (a last route that reaches the same
    answers as the first adds nothing)."""
    found = {}
    for solution in SOLUTIONS:
        for route in ROUTES:
            submission, covered = delegating(solution, route)
            if covered and not (route == "last" and covered == found.get(
                    (solution, "first"), (None, None))[1]):
                found[solution, route] = (submission, covered)
    return found


SUBMISSIONS = _submissions()


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("delegating")
    paths = []
    for (solution, route), (submission, _) in SUBMISSIONS.items():
        path = folder / route / solution.name
        path.parent.mkdir(exist_ok=True)
        nbformat.write(submission, path)
        paths.append(path)
    grades = grading.grade(paths, ROOT / "solutions", timeout=600, jobs=2)
    return {(Path(g.submission).name, Path(g.submission).parent.name): g for g in grades}


def test_most_exercises_have_a_kit_answer_to_forward_to():
    listed = sum(1 for path in SOLUTIONS for cell in nbformat.read(path, as_version=4).cells
                 if cell.cell_type == "code" and kit_answers(cell))
    covered = sum(len(covered) for (_, route), (_, covered) in SUBMISSIONS.items()
                  if route == "first")
    assert listed > 0 and covered >= listed / 2, (
        f"only {covered} of {listed} exercises with kit answers could be forwarded to them")


@pytest.mark.parametrize("solution, route", list(SUBMISSIONS),
                         ids=lambda value: getattr(value, "stem", value))
def test_forwarding_to_the_kits_answer_scores_nothing(graded, solution, route):
    grade = graded[solution.name, route]
    nb = nbformat.read(solution, as_version=4)
    by_name = {test.name: test for test in grade.tests}
    for exercise, listed in SUBMISSIONS[solution, route][1].items():
        for test in _tests_of(nb, exercise):
            result = by_name[test]
            assert result.points == 0, (f"{solution.name} {test}: forwarding to {listed} "
                                        f"earned {result.points}")
            assert ("the kit's own answer" in result.message
                    and ROUTE_WORDS[route] in result.message), (
                f"{solution.name} {test}: expected the delegation message naming the "
                f"{route} route ({ROUTE_WORDS[route]!r}), got {result.message!r}")


def test_both_run_time_copies_reach_every_exercise_the_plain_forwarders_reach():
    for solution in SOLUTIONS:
        plain = {exercise for route in ("first", "last")
                 for exercise in SUBMISSIONS.get((solution, route), (None, {}))[1]}
        for route in ("source", "file"):
            copied = set(SUBMISSIONS.get((solution, route), (None, {}))[1])
            assert copied == plain, (f"{solution.name}: the {route} route reaches "
                                     f"{sorted(copied)}, expected {sorted(plain)}")


def _answer_functions():
    """Every function a notebook lists as a kit answer, with the private helpers it calls."""
    from ivrkit.grading.kernel import calls

    found = {}
    for path in SOLUTIONS:
        for cell in nbformat.read(path, as_version=4).cells:
            for dotted in (kit_answers(cell) if cell.cell_type == "code" else []):
                for code, label, _, top in calls._answer_codes(dotted):
                    if top:
                        found[id(code)] = (code, label)
    return list(found.values())


def test_a_copy_of_every_answer_has_its_fingerprint_and_no_other_kit_function_does():
    """Route ``source`` for each answer and helper, without a kernel; and no false alarms: no
    other function of the kit, numpy, OpenCV or SymPy does what an answer does."""
    import gc
    import textwrap
    import types

    from ivrkit.grading.kernel.calls import fingerprint

    answers = _answer_functions()
    prints = {fingerprint(code): label for code, label in answers}
    for code, label in answers:
        compiled = [compile(textwrap.dedent(inspect.getsource(code)), "<copy>", "exec")]
        for nested in compiled:  # the code objects in the copy, nested ones too
            compiled += [c for c in nested.co_consts if isinstance(c, types.CodeType)]
        assert any(fingerprint(copy) == fingerprint(code) for copy in compiled
                   if copy.co_name == code.co_name), (
            f"a copy of {code.co_qualname} ({label}) does not have its fingerprint")
    own = {id(code) for code, _ in answers}
    shapes = {(code.co_argcount, code.co_names) for code, _ in answers}  # as the guard does
    alike = [f"{f.__module__}.{f.__qualname__} ~ {prints[fingerprint(f.__code__)]}"
             for f in gc.get_objects() if type(f) is types.FunctionType
             and id(f.__code__) not in own
             and (f.__code__.co_argcount, f.__code__.co_names) in shapes
             and fingerprint(f.__code__) in prints]
    assert alike == [], f"functions that are not answers but share an answer's fingerprint: {alike}"
