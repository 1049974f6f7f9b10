"""The kit's answers earn nothing: a solution cell that calls its exercise's kit answer, under a
disguise, scores 0 on that exercise, in every real notebook; the honest solution scores full marks.

For each solution notebook, one submission replaces every graded function whose exercise lists
kit answers (``metadata.ivrkit.kit_answers``) by a forwarder that reaches the first listed
answer through ``importlib`` and ``getattr`` on strings built at run time (so no pattern in the
source names it); where another listed answer takes the arguments too, a second submission
forwards to the last (the module underneath, such as ``ivrkit.law``, that the kit's public
answers call). Where the kit answer takes the student function's arguments, the forwarder
passes them on as they are; every such exercise's tests must then fail with the grader's
delegation message. The honest solutions are graded in tests/grading/test_grading.py.
"""

import ast
import inspect
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework, grading
from ivrkit.coursework.answers import resolve_name
from ivrkit.grading.plan import kit_answers

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
#: Which listed kit answer the forwarders reach.
ROUTES = ("first", "last")


def forwarder(function, dotted):
    """Source of ``function`` forwarding to the kit answer ``dotted``, by a disguised route."""
    module, _, name = dotted.replace(":", ".").rpartition(".")
    scrambled_module = " + ".join(repr(piece) for piece in (module[:3], module[3:]))
    scrambled_name = " + ".join(repr(piece) for piece in (name[:2], name[2:]))
    return (f"import importlib as _loader\n"
            f"_answer_{function.name} = getattr(_loader.import_module({scrambled_module}), "
            f"{scrambled_name})\n\n"
            f"def {function.name}(*args, **kwargs):\n"
            f"    return _answer_{function.name}(*args, **kwargs)\n")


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
    return (all(name in kinds for name in names) and all(name in names for name in required)
            and list(kinds)[:len(function.args.args)] == [a.arg for a in function.args.args])


def delegating(solution_path, route="first"):
    """The delegating submission, and the tests that must fail with their exercise; ``route``
    picks the first or the last listed kit answer that takes the function's arguments."""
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
            for dotted in (listed if route == "first" else listed[::-1]):
                answer = resolve_name(dotted)
                if callable(answer) and compatible(function, answer):
                    first = min([function.lineno, *(d.lineno for d in function.decorator_list)])
                    replaced[first - 1] = (function.end_lineno, forwarder(function, dotted), dotted)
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
            if covered and covered not in [found[solution, r][1] for r in ROUTES
                                           if (solution, r) in found]:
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
            assert "the kit's own answer" in result.message, (
                f"{solution.name} {test}: expected the delegation message, got "
                f"{result.message!r}")
