"""The Gradescope autograder, run as Gradescope runs it: ``setup.sh`` once, then
``run_autograder`` per submission, in an emulated container.

The container: bubblewrap with a root of its own, the host's system folders read-only, a
``/autograder`` laid out as Gradescope lays it out (``source/`` the zip unpacked,
``run_autograder`` copied beside it, ``submission/`` the upload, ``results/``), and empty,
writable ``/opt/ivrkit`` (what setup.sh installs, kept between setup and the submissions as
Gradescope's image keeps it), ``/root`` and ``/tmp``. There is no checkout of the kit in view:
everything comes from the zip. Offline, setup.sh takes this machine's CPython 3.11 (named by
``IVRKIT_GRADESCOPE_PYTHON``, instead of uv's download) and pip's configured indexes.

Three uploads of notebook 01 (the smallest): the solution (full marks), the released notebook
(0) and one whose functions forward to the kit's answers (0); each ``results.json`` is checked
against Gradescope's format, and its scores against ``python -m ivrkit grade``'s for the same
file on the host.
"""

import importlib.util
import json
import os
import shutil
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework
from ivrkit.__main__ import main
from ivrkit.grading import grade
from ivrkit.grading.gradescope import check_results

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "solutions" / "01_sinusoidal_motion.ipynb"
#: Folders of the host the container sees, read-only (what an Ubuntu image has: the system).
#: The container's processes: its own, with a /proc of its own (as Docker's, where bubblewrap
#: cannot mount one for the kernel: the grader falls back to no sandbox), or the host's, with
#: the host's /proc (where bubblewrap runs).
PROCS = {"no sandbox": ["--unshare-pid", "--proc", "/proc"], "sandbox": ["--bind", "/proc", "/proc"]}
SYSTEM = ("usr", "bin", "sbin", "lib", "lib32", "lib64", "libx32", "etc", "var")


def forwarding_submission():
    """Notebook 01 with each graded function forwarding to the kit's answer (test_delegation's)."""
    spec = importlib.util.spec_from_file_location(
        "delegation", Path(__file__).with_name("test_delegation.py"))
    delegation = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(delegation)
    submission, covered = delegation.delegating(NOTEBOOK)
    assert covered, "notebook 01 has graded functions with kit answers"
    return submission


def container(autograder, prefix, command, env=(), proc="no sandbox"):
    """Run ``command`` in the emulated Gradescope container; return the finished process."""
    argv = ["bwrap", "--die-with-parent", *PROCS[proc], "--dev", "/dev",
            "--tmpfs", "/tmp", "--tmpfs", "/root", "--tmpfs", "/opt", "--ro-bind", "/sys", "/sys"]
    for name in SYSTEM:
        path = Path("/") / name
        if path.is_symlink():
            argv += ["--symlink", os.readlink(path), str(path)]
        elif path.exists():
            argv += ["--ro-bind", str(path), str(path)]
    # pip's configured local indexes live under /opt here; they are not the kit's.
    argv += [arg for entry in sorted(Path("/opt").iterdir()) if entry.name != "ivrkit"
             for arg in ("--ro-bind", str(entry), str(entry))]
    python = Path(sys.base_prefix)  # this machine's CPython 3.11, outside any venv
    argv += ["--ro-bind", str(python), str(python), "--bind", str(prefix), "/opt/ivrkit",
             "--bind", str(autograder), "/autograder", "--chdir", "/autograder",
             "--clearenv", "--setenv", "HOME", "/root", "--setenv", "PATH",
             "/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin"]
    for name, value in env:
        argv += ["--setenv", name, value]
    for name in ("PIP_FIND_LINKS", "PIP_INDEX_URL", "PIP_EXTRA_INDEX_URL", "PIP_CERT"):
        if name in os.environ:
            argv += ["--setenv", name, os.environ[name]]
    return subprocess.run([*argv, *command], capture_output=True, text=True, timeout=900)


@pytest.fixture(scope="module")
def autograder(tmp_path_factory):
    """The zip built, unpacked into /autograder/source, and setup.sh run there once."""
    if shutil.which("bwrap") is None:
        pytest.skip("the emulated container needs bubblewrap")
    folder = tmp_path_factory.mktemp("gradescope")
    started = time.perf_counter()
    assert main(["gradescope", str(ROOT / "solutions"), "--out",
                 str(folder / "autograder.zip")]) == 0
    tree, prefix = folder / "autograder", folder / "opt-ivrkit"
    (tree / "source").mkdir(parents=True)
    prefix.mkdir()
    with zipfile.ZipFile(folder / "autograder.zip") as archive:
        names = archive.namelist()
        archive.extractall(tree / "source")
        for info in archive.infolist():  # zipfile drops the modes; Gradescope keeps them
            (tree / "source" / info.filename).chmod(info.external_attr >> 16 & 0o777)
    env = [("IVRKIT_GRADESCOPE_PYTHON", f"{sys.base_prefix}/bin/python3.11")]
    setup = container(tree, prefix, ["bash", "-c", "cd /autograder/source && ./setup.sh"], env)
    assert setup.returncode == 0, f"setup.sh failed:\n{setup.stdout[-3000:]}{setup.stderr[-3000:]}"
    shutil.copy2(tree / "source" / "run_autograder", tree / "run_autograder")
    seconds = time.perf_counter() - started
    print(f"\nbuilt the zip and ran setup.sh in {seconds:.0f} s")
    return tree, prefix, names


def run_submission(autograder, name, nb, proc):
    """Upload ``nb`` as ``name``, run run_autograder in a container whose /proc is ``proc``;
    return results.json's data and run_autograder's output."""
    tree, prefix, _ = autograder
    for folder in ("submission", "results"):
        shutil.rmtree(tree / folder, ignore_errors=True)
        (tree / folder).mkdir()
    nbformat.write(nb, tree / "submission" / name)
    (tree / "submission_metadata.json").write_text(json.dumps({"users": [{"name": "A Student"}]}))
    done = container(tree, prefix, ["/autograder/run_autograder"], proc=proc)
    assert done.returncode == 0, f"run_autograder failed:\n{done.stdout[-3000:]}{done.stderr[-3000:]}"
    data = json.loads((tree / "results" / "results.json").read_text())
    check_results(data)
    return data, done.stdout


def test_the_zip_holds_the_scripts_at_its_root(autograder):
    _, _, names = autograder
    assert {"setup.sh", "run_autograder", "requirements.txt"} <= set(names)
    assert [n for n in names if n.startswith("wheels/ivrkit-")], names
    assert {f"solutions/{p.name}" for p in (ROOT / "solutions").glob("*.ipynb")} <= set(names)


@pytest.fixture(scope="module")
def uploads(autograder, tmp_path_factory):
    """results.json for three uploads of notebook 01, and the host grader's grades of the files."""
    solution = nbformat.read(NOTEBOOK, as_version=4)
    released = coursework.release_notebook(solution, NOTEBOOK.name)
    cases = {"solution": solution, "released": released, "forwarding": forwarding_submission()}
    started = time.perf_counter()
    found = {(case, "sandbox"): run_submission(autograder, NOTEBOOK.name, nb, "sandbox")
             for case, nb in cases.items()}
    found["solution", "no sandbox"] = run_submission(autograder, NOTEBOOK.name, solution,
                                                     "no sandbox")
    print(f"\nfour run_autograder runs in {time.perf_counter() - started:.0f} s")
    host = tmp_path_factory.mktemp("host")
    paths = []
    for case, nb in cases.items():
        (host / case).mkdir()
        nbformat.write(nb, host / case / NOTEBOOK.name)
        paths.append(host / case / NOTEBOOK.name)
    grades = dict(zip(cases, grade(paths, ROOT / "solutions")))
    return found, grades


@pytest.mark.parametrize("case, full, proc", [
    ("solution", True, "sandbox"), ("released", False, "sandbox"),
    ("forwarding", False, "sandbox"), ("solution", True, "no sandbox")])
def test_scores_are_the_graders(uploads, case, full, proc):
    found, grades = uploads
    data, stdout = found[case, proc]
    mine = grades[case]
    assert data["score"] == mine.score, (case, data["score"], mine.score, stdout)
    assert data["score"] == (mine.max_score if full else 0), (case, data["tests"])
    assert [(t["name"], t["score"], t["max_score"]) for t in data["tests"]] == [
        (f"01_sinusoidal_motion: {t.name}", t.points, t.max_points) for t in mine.tests], (
        data["output"])
    assert [t["output"] for t in data["tests"]] == [t.message for t in mine.tests]
    if proc == "sandbox":
        assert data["extra_data"]["sandbox"] == "bubblewrap" and "sandbox: bubblewrap" in stdout
    else:  # the fallback says why, to the instructor
        assert data["extra_data"]["sandbox"] == "none", data["extra_data"]
        assert "NO SANDBOX (bwrap cannot make namespaces here" in stdout, stdout


def test_hidden_tests_wait_for_publishing(uploads):
    data, _ = uploads[0]["released", "sandbox"]
    visibility = {t["name"].split(": ")[1]: t["visibility"] for t in data["tests"]}
    assert visibility == {"test_fit_signal": "after_published",
                          "test_project_point": "after_published"}, visibility
    assert data["stdout_visibility"] == "hidden"
