"""`python -m ivrkit doctor`: real checks on this installation, and the failure path."""

import re
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
from packaging.requirements import Requirement

from ivrkit import doctor
from ivrkit.__main__ import main

ROOT = Path(__file__).resolve().parent.parent


def test_this_installation_is_ready(capsys):
    code = main(["doctor"])
    out = capsys.readouterr().out
    assert code == 0, f"expected exit 0 from the doctor here, got {code}:\n{out}"
    lines = out.strip().splitlines()
    assert lines[-1].startswith("verdict: ready"), f"expected a ready verdict, got {lines[-1]!r}"
    names = [line.split()[1] for line in lines[1:-1] if not line.split()[0] == "fix:"]
    assert names == ["python", "platform", "pybullet", "render", "vision", "notebooks"], names


def test_a_missing_distribution_fails_and_names_the_fix():
    check = doctor.check_pybullet(names=("ivrkit-no-such-distribution",))
    assert check.status == "fail"
    assert "ivrkit-no-such-distribution" in check.detail
    report = doctor.format_report([doctor.check_python(), check])
    assert "fix: pip install -r environment.txt" in report, report
    line, code = doctor.verdict([doctor.check_python(), check])
    assert code == 1, f"expected exit status 1 with pybullet missing, got {code}"
    assert "NOT READY" in line and "pybullet" in line, line


def test_two_distributions_of_one_module_are_an_error():
    # Any two installed distributions stand in for pybullet and pybullet-arm64 side by side.
    check = doctor.check_pybullet(names=("numpy", "pytest"))
    assert check.status == "fail"
    assert "overwrite each other" in check.detail
    expected = "pip uninstall -y numpy pytest, then pip install -r environment.txt"
    assert check.fix.startswith(expected), f"expected a fix from {expected!r}, got {check.fix!r}"


def test_exactly_one_pybullet_is_installed_and_it_is_the_one_chosen_here():
    check = doctor.check_pybullet()
    assert check.status == "ok", f"expected ok, got {check}"
    assert check.detail.split()[0] == doctor.expected_pybullet(), check.detail


def test_expected_pybullet_follows_the_markers_of_both_requirement_files():
    lines = (ROOT / "environment.txt").read_text().splitlines()
    pinned = [Requirement(line) for line in lines
              if line.strip() and not line.lstrip().startswith(("#", "-"))]
    declared = [Requirement(text) for text in
                tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["dependencies"]]
    for (system, machine), minors in doctor.SUPPORTED.items():
        sys_platform = {"Linux": "linux", "Darwin": "darwin", "Windows": "win32"}[system]
        for minor in minors:
            env = {"sys_platform": sys_platform, "platform_machine": machine,
                   "python_version": f"3.{minor}", "python_full_version": f"3.{minor}.0"}
            expected = doctor.expected_pybullet(system, machine, minor)
            for requirements in (pinned, declared):
                chosen = [r.name for r in requirements if r.name in doctor.PYBULLET_DISTRIBUTIONS
                          and r.marker.evaluate(env)]
                assert chosen == [expected], (
                    f"{system} {machine} 3.{minor}: expected {[expected]}, got {chosen}")


def test_render_and_vision_work_and_report_their_time():
    render = doctor.check_render(image_size=200)
    assert render.status == "ok", render
    assert re.search(r"two 200 px images in \d+ ms", render.detail), render.detail
    vision = doctor.check_vision(image_size=400)
    assert vision.status == "ok", vision
    assert re.search(r"in \d+ ms; every sphere within [01]\.\d\d px", vision.detail), vision.detail


def test_the_render_digest_is_the_same_every_time():
    digests = [re.search(r"sha256 ([0-9a-f]{12})", doctor.check_render(image_size=120).detail)
               for _ in range(2)]
    assert digests[0] and digests[0].group(1) == digests[1].group(1), digests


def test_vision_that_misses_the_truth_fails():
    # A tolerance no estimate can meet stands in for a broken build.
    check = doctor.check_vision(image_size=400, tolerance=-1.0)
    assert check.status == "fail"
    assert "--force-reinstall" in check.fix


@pytest.mark.parametrize("versions, problem", [
    ({"ipywidgets": "7.8.5", "jupyterlab_widgets": "1.1.11"}, "needs ipywidgets 8, got 7.8.5"),
    ({"jupyterlab_widgets": "1.1.11"}, "needs jupyterlab_widgets 3, got 1.1.11"),
    ({"jupyterlab": "2.3.2"}, "needs JupyterLab 3 or later, got 2.3.2"),
    ({"matplotlib": None}, "not installed: matplotlib"),
])
def test_widget_versions_that_do_not_work_together_fail(versions, problem):
    good = {"jupyterlab": "4.6.7", "ipywidgets": "8.1.9", "jupyterlab_widgets": "3.0.17",
            "ipykernel": "7.4.0", "matplotlib": "3.11.2"}
    check = doctor.check_widgets({**good, **versions})
    assert check.status == "fail" and problem in check.detail, check
    assert doctor.check_widgets(good).status == "ok"


def test_the_installed_notebook_packages_work_together():
    check = doctor.check_widgets()
    assert check.status == "ok", check


@pytest.mark.parametrize("version, status", [((3, 10, 13), "warn"), ((3, 11, 7), "ok"),
                                             ((3, 13, 0), "ok"), ((3, 14, 0), "warn")])
def test_python_outside_the_tested_range_warns(version, status):
    assert doctor.check_python(version).status == status


def test_platforms_outside_the_table_warn_but_do_not_fail():
    check = doctor.check_platform("Darwin", "x86_64", 13)
    assert check.status == "warn" and "not a tested pair" in check.detail, check
    assert doctor.verdict([check]) == (
        "verdict: ready, but outside what the kit is tested on (platform): "
        "see the Platforms table of docs/students.md", 0)


def test_a_check_names_a_bad_status():
    with pytest.raises(ValueError, match=r"status must be one of \('ok', 'warn', 'fail'\), "
                                         r"got 'fine'"):
        doctor.Check("python", "fine", "3.13.0")


def test_without_pybullet_the_doctor_still_reports_and_names_the_fix():
    # `import ivrkit` must not need pybullet, so that the doctor can say what is wrong.
    code = ("import runpy, sys\n"
            "sys.modules['pybullet'] = None\n"          # as if no pybullet were installed
            "import ivrkit\n"
            "assert 'ivrkit.sim' not in sys.modules, 'import ivrkit loaded the simulator'\n"
            "sys.argv = ['ivrkit', 'doctor']\n"
            "runpy.run_module('ivrkit', run_name='__main__')\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            timeout=300)
    assert result.returncode == 1, (result.returncode, result.stdout, result.stderr)
    assert "Traceback" not in result.stderr, result.stderr
    render = next(line for line in result.stdout.splitlines() if line.lstrip().startswith(
        ("FAIL", "render")) and "render" in line)
    assert "FAIL" in render and "pybullet" in render, result.stdout
    assert doctor.INSTALL in result.stdout, result.stdout
