"""Tests for ivrkit.grading.merge: grading spread over GNU parallel jobs, gathered with --merge.

One batch of toy submissions is graded twice: by one ``ivrkit grade --out`` run, and by GNU
parallel running one ``ivrkit grade --json`` job per submission, then ``--merge``; the
gradebooks and feedback files must be the same. Needs GNU parallel (``bash
.ci/install-grading``); skips without it, except on CI.
"""

import contextlib
import io
import json
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from ivrkit.__main__ import main
from ivrkit.grading import merge

sys.path.insert(0, str(Path(__file__).parent))
from test_grading import SUBMISSIONS, TOY_SOLUTIONS, _build, _student_notebook  # noqa: E402

TIMEOUT = "10"


def _grade(argv):
    """Run ``ivrkit`` in this process; return (exit code, stdout, stderr)."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        code = main(argv)
    return code, out.getvalue(), err.getvalue()


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    """Five submissions: two with the same file name in different folders, one with notes
    and flags, one unreadable, one matching no solution."""
    folder = tmp_path_factory.mktemp("submitted")
    paths = []
    for student, name in (("s1", "full"), ("s2", "partial"), ("s3", "custom_exc")):
        answers, added, _, _ = SUBMISSIONS[name]
        path = folder / student / "01_toy.ipynb"
        path.parent.mkdir()
        nbformat.write(_build(_student_notebook(), answers, added), path)
        paths.append(path)
    (folder / "s4").mkdir()
    paths.append(folder / "s4" / "s4_01_toy.ipynb")
    paths[-1].write_text("{ not json")
    paths.append(folder / "s4" / "homework.ipynb")
    nbformat.write(_student_notebook(), paths[-1])
    return sorted(map(str, paths))


@pytest.fixture(scope="module")
def single(batch, tmp_path_factory):
    """One run over the whole batch: its exit code, gradebook and JSON."""
    out = tmp_path_factory.mktemp("single") / "gradebook.csv"
    code, stdout, _ = _grade(["grade", *batch, "--solutions", str(TOY_SOLUTIONS), "--out",
                              str(out), "--json", "--timeout", TIMEOUT, "--jobs", "2"])
    return code, out, stdout


@pytest.fixture(scope="module")
def gnu_parallel():
    found = shutil.which("parallel")
    if found is None:
        if os.environ.get("CI") == "true":
            pytest.fail("CI must test GNU parallel, but it is not installed "
                        "(run bash .ci/install-grading)")
        pytest.skip("GNU parallel is not installed")
    version = subprocess.run([found, "--version"], capture_output=True, text=True).stdout
    assert version.startswith("GNU parallel"), f"{found} is not GNU parallel: {version[:80]!r}"
    return found


def test_parallel_jobs_merged_equal_one_run(batch, single, gnu_parallel, tmp_path):
    (tmp_path / "json").mkdir()
    job = (f"{sys.executable} -m ivrkit grade {{}} --solutions {TOY_SOLUTIONS} --json "
           f"--timeout {TIMEOUT} > {tmp_path}/json/{{#}}.json")
    ran = subprocess.run([gnu_parallel, "--will-cite", "-j", "2", job, ":::", *batch],
                         capture_output=True, text=True)
    assert ran.returncode == 1, f"expected one job to fail (homework.ipynb): {ran.stderr}"
    files = sorted(str(path) for path in (tmp_path / "json").glob("*.json"))
    assert len(files) == len(batch)
    out = tmp_path / "merged" / "gradebook.csv"
    code, _, _ = _grade(["grade", "--merge", *files, "--out", str(out), "--solutions",
                         str(TOY_SOLUTIONS)])
    single_code, single_out, _ = single
    assert (code, single_code) == (1, 1), "homework.ipynb matches no solution: exit 1 both ways"
    assert out.read_text() == single_out.read_text()
    merged_feedback = {path.name: path.read_text() for path in (out.parent / "feedback").iterdir()}
    single_feedback = {path.name: path.read_text()
                       for path in (single_out.parent / "feedback").iterdir()}
    assert merged_feedback == single_feedback
    assert {"s1__01_toy.md", "s2__01_toy.md"} <= set(merged_feedback)


def test_json_round_trips_every_field(single, tmp_path):
    stdout = single[2]
    data = json.loads(stdout)
    flagged = next(item for item in data if item["flags"])
    assert flagged["notes"] and flagged["sandbox"] in ("bubblewrap", "none")
    (tmp_path / "all.json").write_text(stdout)
    assert [grade.to_dict() for grade in merge.read_grades([tmp_path / "all.json"])] == sorted(
        data, key=lambda item: item["submission"])


def _grade_json(submission="s1/01_toy.ipynb", points=1.0):
    return {"submission": submission, "notebook": "01_toy", "score": points, "max_score": 2.0,
            "tests": [{"name": "test_a", "points": points, "max_points": 2.0,
                       "passed": points == 2.0, "message": "passed"}],
            "notes": [], "flags": [], "graded": True, "sandbox": "bubblewrap"}


BAD = {
    "empty": ("", "{a} is empty"),
    "not JSON": ("{ oops", "{a} is not JSON"),
    "an object": (json.dumps(_grade_json()), "{a} must hold a list of grades"),
    "a field missing": (json.dumps([{k: v for k, v in _grade_json().items() if k != "graded"}]),
                        "{a}\\[0\\] has no 'graded'"),
    "a wrong type": (json.dumps([dict(_grade_json(), tests="none")]),
                     "{a}\\[0\\]: 'tests' must be list, got 'none'"),
    "a wrong score": (json.dumps([dict(_grade_json(), score=2.0)]),
                      "{a}\\[0\\]: score 2.0 is not the sum of its tests' points \\(1\\)"),
    "a duplicate": (json.dumps([_grade_json("s2/../s1/01_toy.ipynb")]),
                    "submission 's2/../s1/01_toy.ipynb' is graded twice: in {b}\\[0\\] and in "
                    "{a}\\[0\\]"),
    "other tests": (json.dumps([dict(_grade_json("s2/01_toy.ipynb"), max_score=3.0,
                                     tests=[dict(_grade_json()["tests"][0], max_points=3.0)])]),
                    "{b}\\[0\\] and {a}\\[0\\] graded 01_toy against different tests"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_json_is_refused_naming_the_file_and_nothing_is_written(case, tmp_path):
    text, message = BAD[case]
    good, bad = tmp_path / "1.json", tmp_path / "2.json"
    good.write_text(json.dumps([_grade_json()]))
    bad.write_text(text)
    out = tmp_path / "grades" / "gradebook.csv"
    code, _, stderr = _grade(["grade", "--merge", str(good), str(bad), "--out", str(out)])
    pattern = message.format(a=str(bad).replace(".", "\\."), b=str(good).replace(".", "\\."))
    assert code == 2, stderr
    assert not out.parent.exists(), "a refused merge wrote something"
    assert re.search(pattern, stderr), f"expected {pattern!r} in {stderr!r}"


def test_merge_and_submissions_together_are_refused(tmp_path):
    code, _, stderr = _grade(["grade", "s1.ipynb", "--merge", "1.json"])
    assert code == 2 and "not both" in stderr
    code, _, stderr = _grade(["grade"])
    assert code == 2 and "give the submissions to grade, or --merge" in stderr
