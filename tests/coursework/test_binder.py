"""Binder and hub images: a clean environment installed from exactly what repo2docker reads in
the student kit (``binder/requirements.txt`` and ``binder/runtime.txt``, pip run in the kit's
folder, as repo2docker runs it) runs notebook 01: the solution to its end without an error,
and the student's released notebook with no error but its ``YOUR CODE HERE`` stubs' (and the
``NameError`` of cells using what a stub did not return).

repo2docker itself (Docker) is not run here: what it would add is its own notebook server.
"""

import json
import subprocess
import sys
import time
import venv
from pathlib import Path

import pytest

from ivrkit.__main__ import main

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = "01_sinusoidal_motion.ipynb"

RUN = """
import json, sys
import nbformat
from nbclient import NotebookClient
nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
               resources={"metadata": {"path": sys.argv[2]}}).execute()
print(json.dumps([o["ename"] for c in nb.cells if c.cell_type == "code"
                  for o in c.get("outputs", []) if o["output_type"] == "error"]))
"""


@pytest.fixture(scope="module")
def binder_env(tmp_path_factory):
    """The kit, and a venv made with the Python binder/runtime.txt names and installed from
    binder/requirements.txt alone."""
    folder = tmp_path_factory.mktemp("binder")
    kit = folder / "kit"
    assert main(["release", str(ROOT / "solutions"), str(folder / "notebooks"),
                 "--student-kit", str(kit)]) == 0
    runtime = (kit / "binder" / "runtime.txt").read_text().strip()
    assert runtime == f"python-{sys.version_info.major}.{sys.version_info.minor}", (
        f"binder/runtime.txt asks for {runtime}; this test runs on {sys.version.split()[0]}")
    started = time.perf_counter()
    env = folder / "venv"
    venv.EnvBuilder(with_pip=True).create(env)
    python = env / "bin" / "python"
    done = subprocess.run([str(python), "-m", "pip", "install", "--quiet", "-r",
                           "binder/requirements.txt"], cwd=kit, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr[-3000:]
    print(f"\ninstalled from binder/requirements.txt in {time.perf_counter() - started:.0f} s")
    return kit, python


def run_notebook(python, path, cwd):
    done = subprocess.run([str(python), "-c", RUN, str(path), str(cwd)], cwd=cwd,
                          capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_the_binder_environment_is_the_kit(binder_env):
    kit, python = binder_env
    assert (kit / "binder" / "requirements.txt").read_text() == (
        kit / "environment.txt").read_text()
    done = subprocess.run([str(python), "-c", "import ivrkit, pybullet; print(ivrkit.__file__)"],
                          cwd=kit, capture_output=True, text=True)
    assert done.returncode == 0 and str(kit.parent / "venv") in done.stdout, done


def test_notebook_01_runs_in_the_binder_environment(binder_env):
    kit, python = binder_env
    solved = kit / "notebooks" / f"solved_{NOTEBOOK}"
    solved.write_bytes((ROOT / "solutions" / NOTEBOOK).read_bytes())
    try:
        assert run_notebook(python, solved, kit / "notebooks") == []
    finally:
        solved.unlink()
    # The student's notebook: the stubs raise, and the cells that use what they return miss it.
    errors = run_notebook(python, kit / "notebooks" / NOTEBOOK, kit / "notebooks")
    assert errors[:1] == ["NotImplementedError"], errors
    assert set(errors) <= {"NotImplementedError", "NameError"}, errors
