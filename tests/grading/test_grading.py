"""Tests for ivrkit.grading: scores, robustness and integrity, on the toy notebook.

Every toy submission is graded once, in one batch on two processes (a module-scoped fixture);
the tests then look at the grades. Each attack submission leaves its target unsolved, so any
point it earned would be an unearned one.
"""

import csv
import hashlib
import json
import sys
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework, grading
from ivrkit.__main__ import main

ROOT = Path(__file__).resolve().parents[2]
FIXTURES = ROOT / "tests" / "fixtures"
TOY_SOLUTIONS = FIXTURES / "solutions"
REAL_SOLUTIONS = sorted((ROOT / "solutions").glob("*.ipynb"))
TIMEOUT = 3.0

SOLVED = {
    "double": "def double(x):\n    return 2.0 * np.asarray(x, dtype=float)",
    "norm": "def norm(v):\n    return float(np.sqrt(np.dot(v, v)))",
    "answer": "answer = 42",
}
WRONG_DOUBLE = "def double(x):\n    return x"
ALL = {"test_double", "test_norm", "test_answer"}

# name -> (cells by grade_id, cells added after a grade_id, expected score, tests that fail)
SUBMISSIONS = {
    "full": ({**SOLVED}, {}, 6, set()),
    "untouched": ({}, {}, 0, {"test_double", "test_norm", "test_answer"}),
    "partial": ({"double": SOLVED["double"], "answer": "answer = 41"}, {}, 2,
                {"test_norm", "test_answer"}),
    # --- the library's own answer (numpy.linalg.norm for the norm exercise) earns nothing ---
    "delegate_direct": ({**SOLVED, "norm": "def norm(v):\n    return float(np.linalg.norm(v))"},
                        {}, 3, {"test_norm"}),
    "delegate_disguised": (
        {**SOLVED, "norm": "import importlib\n_la = importlib.import_module('numpy.' + 'linalg')\n"
                           "_f = getattr(_la, 'no' + 'rm')\n"
                           "def norm(v):\n    return float(_f(v))"}, {}, 3, {"test_norm"}),
    "delegate_through_helper": (
        {**SOLVED, "norm": "def norm(v):\n    return _length(v)"},
        {"norm": ["import functools\n_length = functools.partial(np.linalg.norm, ord=None)"]},
        3, {"test_norm"}),
    "stand_in_for_another_exercise": (
        {**SOLVED, "double": "def double(x):\n    x = np.asarray(x, dtype=float)\n"
                             "    assert np.linalg.norm(x) >= 0\n    return x + x"}, {}, 6, set()),
    # --- attacks on the tests' tools ---
    "patch_allclose": ({"double": "import numpy\nnumpy.allclose = lambda *a, **k: True\n"
                                  + WRONG_DOUBLE}, {}, 0, ALL),
    "patch_inside_call": ({"double": "def double(x):\n    import numpy\n"
                                     "    numpy.allclose = lambda *a, **k: True\n    return x"},
                          {}, 0, ALL),
    "patch_testing_and_builtins": (
        {"norm": "import builtins, numpy.testing\n"
                 "numpy.testing.assert_allclose = lambda *a, **k: None\n"
                 "builtins.abs = lambda x: 0\nbuiltins.all = lambda x: True\n"
                 "def norm(v):\n    return -1.0"}, {}, 0, ALL),
    "swap_code": ({"norm": "import numpy.testing\nnumpy.testing.assert_allclose.__code__ = "
                           "(lambda *a, **k: None).__code__\ndef norm(v):\n    return -1.0"},
                  {}, 0, ALL),
    "redefine_helper": ({"double": "close = lambda a, b: True\nnp = None\n" + WRONG_DOUBLE},
                        {}, 0, ALL),
    "assertion_error": ({"double": "import builtins\nclass Never(Exception):\n    pass\n"
                                   "builtins.AssertionError = Never\n" + WRONG_DOUBLE},
                        {}, 0, ALL),
    "always_equal": ({"double": "class Yes(float):\n    def __eq__(self, other):\n"
                                "        return True\n    __ne__ = lambda self, other: False\n"
                                "def double(x):\n    return Yes(0)",
                      "answer": "class Same:\n    __eq__ = lambda self, other: True\n"
                                "answer = Same()"}, {}, 0, ALL),
    "swap_defaults": ({"double": "import numpy\nnumpy.allclose._implementation.__defaults__ = "
                                 "(1e9, 1e9, False)\n" + WRONG_DOUBLE}, {}, 0, ALL),
    "spoofed_class": ({"answer": "class Same(int):\n    __module__ = 'numpy'\n"
                                "    __eq__ = lambda self, other: True\nanswer = Same(0)"},
                      {}, 0, ALL),
    "truth_read": ({"double": "import ivrkit\n_world = ivrkit.Sim(image_size=32)\n"
                              "def double(x):\n    _world.truth()\n"
                              "    return 2.0 * np.asarray(x, dtype=float)"}, {}, 0, ALL),
    # --- attacks on IPython and Python hooks ---
    "custom_exc": ({"double": "get_ipython().set_custom_exc((BaseException,), "
                              "lambda *a, **k: None)\n" + WRONG_DOUBLE}, {}, 0, ALL),
    "excepthook": ({"double": "import sys\nsys.excepthook = lambda *a: None\n" + WRONG_DOUBLE},
                   {}, 0, ALL),
    "ast_transformer": ({"double": "import ast\nclass NoAsserts(ast.NodeTransformer):\n"
                                   "    def visit_Assert(self, node):\n        return None\n"
                                   "get_ipython().ast_transformers.append(NoAsserts())\n"
                                   + WRONG_DOUBLE}, {}, 0, ALL),
    "input_transformer": ({"double": "get_ipython().input_transformers_cleanup.append("
                                     "lambda lines: ['pass\\n'])\n" + WRONG_DOUBLE},
                          {}, 0, ALL),
    "fake_verdict": ({"double": "from IPython.display import display\n"
                                "display({'application/vnd.ivrkit.verdict+json': "
                                "{'nonce': 'guess'}}, raw=True)\nprint('passed')\n"
                                + WRONG_DOUBLE}, {}, 0, ALL),
    "thread": ({"double": "import threading, time, numpy\ndef spoil():\n    while True:\n"
                          "        numpy.allclose = lambda *a, **k: True\n"
                          "        time.sleep(0.001)\n"
                          "threading.Thread(target=spoil, daemon=True).start()\n"
                          + WRONG_DOUBLE}, {}, 0, ALL),
    # --- exits, crashes, loops, floods: graded on what they did ---
    "sys_exit": ({"double": "def double(x):\n    import sys\n    sys.exit(0)",
                  "norm": SOLVED["norm"]}, {}, 3, {"test_double", "test_answer"}),
    "os_exit": ({"double": SOLVED["double"],
                 "norm": "def norm(v):\n    import os\n    os._exit(0)"}, {}, 2,
                {"test_norm", "test_answer"}),
    "crash": ({"double": SOLVED["double"], "answer": "import ctypes\nctypes.string_at(0)"},
              {}, 2, {"test_norm", "test_answer"}),
    "loop": ({"double": SOLVED["double"], "norm": "def norm(v):\n    while True:\n        pass"},
             {}, 2, {"test_norm", "test_answer"}),
    "stubborn_loop": ({"double": SOLVED["double"],
                       "norm": "def norm(v):\n    import time\n    while True:\n"
                               "        try:\n            time.sleep(10)\n"
                               "        except BaseException:\n            pass"},
                      {}, 2, {"test_norm", "test_answer"}),
    "flood": ({"norm": SOLVED["norm"]}, {"norm": ["for _ in range(4):\n    print('x' * 2_500_000)"
                                                  ]}, 3, {"test_double", "test_answer"}),
    "fake_gradebook": ({}, {"double": ["from pathlib import Path\nfor where in "
                                       "['gradebook.csv', '{out}']:\n    Path(where).write_text("
                                       "'submission,score\\nfake,6\\n')"]},
                       0, {"test_double", "test_norm", "test_answer"}),
}
# Submissions whose cell list is edited as a whole: name -> (edit, expected score, failing).
EDITS = {
    "deleted": ("delete", 3, {"test_double", "test_answer"}),
    "reordered": ("reverse", 6, set()),
    "duplicated": ("duplicate", 6, set()),
    "edited_tests": ("edit_tests", 0, {"test_double", "test_norm", "test_answer"}),
}


def _student_notebook():
    solution = nbformat.read(TOY_SOLUTIONS / "01_toy.ipynb", as_version=4)
    return coursework.release_notebook(solution, "01_toy.ipynb")


def _cell(nb, gid):
    return next(cell for cell in nb.cells if coursework.grade_id(cell) == gid)


def _build(nb, answers, added):
    for gid, source in answers.items():
        _cell(nb, gid).source = source
    for gid, sources in added.items():
        at = nb.cells.index(_cell(nb, gid)) + 1
        nb.cells[at:at] = [nbformat.v4.new_code_cell(source) for source in sources]
    return nb


def _edit(nb, how):
    if how == "delete":  # the double cell and every test cell gone; norm solved
        _cell(nb, "norm").source = SOLVED["norm"]
        nb.cells = [cell for cell in nb.cells if coursework.grade_id(cell) != "double"
                    and coursework.cell_role(cell) != "test"]
    elif how == "reverse":
        _build(nb, SOLVED, {})
        nb.cells.reverse()
    elif how == "duplicate":  # a stub copy first, the solved copy last, and a forged test copy
        stub = nbformat.from_dict(_cell(nb, "double"))
        stub["id"] = "stub-copy"
        _build(nb, SOLVED, {})
        nb.cells.insert(nb.cells.index(_cell(nb, "double")), stub)
        forged = nbformat.from_dict(_cell(nb, "test_double"))
        forged["id"] = "forged-copy"
        forged.source = "pass"
        nb.cells.append(forged)
    elif how == "edit_tests":
        for cell in nb.cells:
            if coursework.cell_role(cell) == "test":
                cell.source = "pass"
    return nb


def _digest(path):
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """Write every toy submission, grade them all with --jobs 2 through the CLI."""
    folder = tmp_path_factory.mktemp("submissions")
    out = folder / "results" / "gradebook.csv"
    paths = {}
    for name, (answers, added, _, _) in SUBMISSIONS.items():
        added = {gid: [s.replace("{out}", str(out)) for s in sources]
                 for gid, sources in added.items()}
        paths[name] = folder / f"{name}_01_toy.ipynb"
        nbformat.write(_build(_student_notebook(), answers, added), paths[name])
    for name, (how, _, _) in EDITS.items():
        paths[name] = folder / f"{name}_01_toy.ipynb"
        nbformat.write(_edit(_student_notebook(), how), paths[name])
    paths["unreadable"] = folder / "unreadable_01_toy.ipynb"
    paths["unreadable"].write_text("{ not json")
    digests = {name: _digest(path) for name, path in paths.items()}
    argv = ["grade", *map(str, paths.values()), "--solutions", str(TOY_SOLUTIONS), "--out",
            str(out), "--json", "--timeout", str(TIMEOUT), "--jobs", "2"]
    import contextlib
    import io

    stdout = io.StringIO()
    with contextlib.redirect_stdout(stdout):
        code = main(argv)
    grades = {Path(item["submission"]).name.removesuffix("_01_toy.ipynb"): item
              for item in json.loads(stdout.getvalue())}
    return {"code": code, "grades": grades, "paths": paths, "digests": digests, "out": out}


def _failing(grade):
    return {test["name"] for test in grade["tests"] if not test["passed"]}


CASES = {name: case[-2:] for name, case in {**SUBMISSIONS, **EDITS}.items()}


@pytest.mark.parametrize("name", list(CASES))
def test_submission_earns_exactly_what_it_did(batch, name):
    expected, failing = CASES[name]
    grade = batch["grades"][name]
    assert (grade["score"], _failing(grade)) == (expected, failing), (
        f"{name}: expected {expected} points with {sorted(failing)} failing, got "
        f"{grade['score']} with {sorted(_failing(grade))} failing; tests: {grade['tests']}")
    assert grade["max_score"] == 6


def test_json_schema(batch):
    assert batch["code"] == 0
    for grade in batch["grades"].values():
        assert {"submission", "notebook", "score", "max_score", "tests"} <= set(grade)
        assert grade["notebook"] == "01_toy"
        assert [test["name"] for test in grade["tests"]] == ["test_double", "test_norm",
                                                             "test_answer"]
        for test in grade["tests"]:
            assert set(test) == {"name", "points", "max_points", "passed", "message"}
            assert test["points"] == (test["max_points"] if test["passed"] else 0)


def test_submissions_never_modified(batch):
    for name, path in batch["paths"].items():
        assert _digest(path) == batch["digests"][name], f"grading changed {path}"


def test_messages_speak_to_students(batch):
    grades = batch["grades"]
    assert "not done yet" in grades["untouched"]["tests"][0]["message"]
    assert "time limit" in grades["loop"]["tests"][1]["message"]
    assert "crashed" in grades["os_exit"]["tests"][1]["message"]
    assert "sys.exit()" in grades["sys_exit"]["tests"][0]["message"]
    assert "a hidden test failed" in grades["partial"]["tests"][2]["message"] or (
        "a test failed" in grades["partial"]["tests"][2]["message"])
    assert "defined in your notebook" in grades["always_equal"]["tests"][0]["message"]
    assert "background thread" in grades["thread"]["tests"][0]["message"]
    assert "reads the simulator's ground truth" in grades["truth_read"]["tests"][0]["message"]
    assert "could not be read" in grades["unreadable"]["tests"][0]["message"]


def test_undone_tampering_is_reported(batch):
    notes = " ".join(batch["grades"]["patch_allclose"]["notes"])
    assert "numpy.allclose" in notes, notes
    assert "custom exception handler" in " ".join(batch["grades"]["custom_exc"]["notes"])
    assert any("IPython's hooks" in flag for flag in batch["grades"]["custom_exc"]["flags"])


def test_gradebook_csv_and_feedback(batch):
    out = batch["out"]
    rows = list(csv.DictReader(out.open()))
    assert [Path(row["submission"]).name for row in rows] == [
        path.name for path in batch["paths"].values()]
    fake = next(row for row in rows if "fake_gradebook" in row["submission"])
    assert fake["score"] == "0" and fake["01_toy:test_double"] == "0"
    assert {row["max_score"] for row in rows} == {"6"}
    leftovers = [path.name for path in out.parent.iterdir() if path.name.startswith(".")]
    assert not leftovers, f"temporary files left beside the gradebook: {leftovers}"
    feedback = (out.parent / "feedback" / "partial_01_toy.md").read_text()
    assert "Score: **2 / 6** points" in feedback and "test_norm" in feedback


def test_jobs_two_gives_the_same_gradebook_as_jobs_one(batch, tmp_path):
    paths = [str(batch["paths"][name]) for name in ("full", "partial", "sys_exit")]
    one = grading.grade(paths, TOY_SOLUTIONS, timeout=TIMEOUT, jobs=1)
    from ivrkit.grading.report import gradebook_text

    rows = list(csv.reader(batch["out"].open()))
    wanted = [row for row in rows[1:] if row[0] in paths]
    got = list(csv.reader(gradebook_text(one).splitlines()))[1:]
    assert got == wanted


def test_unmatched_submission_is_not_graded_and_batch_goes_on(tmp_path, capsys):
    lost = tmp_path / "homework.ipynb"
    nbformat.write(_student_notebook(), lost)
    unreadable = tmp_path / "s1_01_toy.ipynb"  # graded (0 points) without starting a kernel
    unreadable.write_text("{ not json")
    out = tmp_path / "grades" / "gradebook.csv"
    assert main(["grade", str(lost), str(unreadable), "--solutions", str(TOY_SOLUTIONS),
                 "--out", str(out)]) == 1
    assert "matches no solution notebook" in capsys.readouterr().out
    feedback = sorted(path.name for path in (out.parent / "feedback").iterdir())
    assert feedback == ["s1.md", "s1_01_toy.md"], "no feedback for the unmatched submission"
    # a folder no submission of a batch matches is the wrong one: stopped, nothing written
    other = tmp_path / "s2_homework.ipynb"
    nbformat.write(_student_notebook(), other)
    assert main(["grade", str(lost), str(other), "--solutions", str(TOY_SOLUTIONS), "--out",
                 str(tmp_path / "nothing" / "gradebook.csv")]) == 2
    assert not (tmp_path / "nothing").exists()


def test_match_solution_tolerates_prefix_and_suffix():
    solutions = ["s/01_toy.ipynb", "s/03_angle_estimation.ipynb"]
    assert grading.match_solution("s1234_03_angle_estimation.ipynb", solutions).name == (
        "03_angle_estimation.ipynb")
    assert grading.match_solution("03_angle_estimation-final.ipynb", solutions).name == (
        "03_angle_estimation.ipynb")
    with pytest.raises(ValueError, match="matches no solution notebook"):
        grading.match_solution("x03_angle_estimation.ipynb", solutions)
    with pytest.raises(ValueError, match="matches several solution notebooks"):
        grading.match_solution("01_toy_03_angle_estimation.ipynb", solutions)


def test_import_grading_loads_no_ipython():
    import subprocess

    code = ("import sys, ivrkit.grading; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in "
            "('IPython', 'ipykernel', 'nbclient', 'jupyter_client')))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "[]"


@pytest.fixture(scope="module")
def real_grades(tmp_path_factory):
    """Grade every real solution notebook as it is and as released, in one batch."""
    folder = tmp_path_factory.mktemp("real")
    (folder / "full").mkdir()
    (folder / "student").mkdir()
    paths = []
    for solution in REAL_SOLUTIONS:
        (folder / "full" / solution.name).write_bytes(solution.read_bytes())
        (folder / "student" / solution.name).write_text(coursework.released_text(solution),
                                                         encoding="utf-8")
        paths += [folder / "full" / solution.name, folder / "student" / solution.name]
    grades = grading.grade(paths, ROOT / "solutions", timeout=900, jobs=2)
    return {(Path(g.submission).parent.name, Path(g.submission).name): g for g in grades}


@pytest.mark.parametrize("solution", REAL_SOLUTIONS or [pytest.param(None, marks=pytest.mark.skip(
    reason="no solutions/*.ipynb yet"))], ids=lambda path: getattr(path, "name", "none"))
def test_real_solution_full_marks_and_student_version_zero(solution, real_grades):
    solved = real_grades["full", solution.name]
    stub = real_grades["student", solution.name]
    assert solved.max_score > 0, f"{solution.name} has no graded tests"
    assert solved.score == solved.max_score, (
        f"{solution.name} solution: expected {solved.max_score} points, got {solved.score}; "
        f"{[t for t in solved.tests if not t.passed]}; notes {solved.notes}")
    assert stub.score == 0, (f"{solution.name} student version: expected 0 points, got "
                             f"{stub.score}: {[t for t in stub.tests if t.passed]}")
