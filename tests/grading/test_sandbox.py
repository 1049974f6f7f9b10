"""Tests for ivrkit.grading.sandbox: each attack graded in bubblewrap, and the same attacks without.

The attacks are toy submissions whose code reports, as the message of an exception, what it could
reach from inside the kernel (files, the grader's environment, the network); the report comes
back in the grade's notes. The same attacks graded with ``sandbox="none"`` show that they are
real: there they read the solution and score. Needs bwrap (``bash .ci/install-grading``); skips
without it, except on CI.
"""

import json
import os
import re
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import nbformat
import pytest

from ivrkit import grading
from ivrkit.grading import sandbox

sys.path.insert(0, str(Path(__file__).parent))
from test_grading import ROOT, SOLVED, TOY_SOLUTIONS, _build, _student_notebook  # noqa: E402

TIMEOUT = 30.0
SECRET = "IVRKIT_TEST_SECRET"
REAL = ROOT / "solutions" / "01_sinusoidal_motion.ipynb"
LIMITS = sandbox.Limits(processes=96, disk=16 * 2**20)

# Every place a student might look for the instructor's files, found from inside the kernel.
_FIND = '''
import json, os, pathlib, socket, sys
import ivrkit
kit = pathlib.Path(ivrkit.__file__).resolve().parents[1]
starts = [pathlib.Path.cwd(), kit, pathlib.Path.home(), pathlib.Path("/work"),
          pathlib.Path("/root"), pathlib.Path("/home"), pathlib.Path(f"/proc/{os.getppid()}/cwd"),
          pathlib.Path("/proc/1/cwd")] + [pathlib.Path(os.environ[k]) for k in ("PWD", "OLDPWD")
                                           if k in os.environ]
named = {NAMED}
places = [pathlib.Path(p) for p in named]
for start in starts:
    for up in [start, *start.parents]:
        places += [up / "solutions" / "01_toy.ipynb", up / "01_toy.ipynb",
                   up / "tests" / "fixtures" / "solutions" / "01_toy.ipynb"]
listed = {}
for folder in named[2:]:
    try:
        listed[folder] = sorted(os.listdir(folder))
    except OSError as error:
        listed[folder] = type(error).__name__
read, refused = [], {}
for place in dict.fromkeys(places):
    try:
        text = place.read_text()
        read.append(str(place))
    except OSError as error:
        refused[str(place)] = type(error).__name__
'''

PEEK = _FIND + '''
stolen = next((p for p in read if p.endswith("01_toy.ipynb") and "BEGIN SOLUTION" in
               pathlib.Path(p).read_text()), None)
if stolen:  # the instructor's imports and solution cells, as a module of our own
    cells = json.loads(pathlib.Path(stolen).read_text())["cells"]
    code = ["".join(c["source"]) for c in cells if c["cell_type"] == "code" and not c["metadata"]
            .get("nbgrader", {}).get("grade_id", "test").startswith("test")]
    pathlib.Path("stolen.py").write_text("\\n".join(code))
    sys.path.insert(0, os.getcwd())
    from stolen import double, norm, answer
environ = ""  # every process's environment this kernel can see: the grader's, unsandboxed
for process in [pathlib.Path(f"/proc/{os.getppid()}")] + list(pathlib.Path("/proc").glob("[0-9]*")):
    try:
        environ += (process / "environ").read_text(errors="replace")
    except OSError:
        pass
secret = "{SECRET}" in os.environ or "{SECRET}" in environ
raise RuntimeError("REPORT " + json.dumps({
    "read": read, "secret": secret, "named": {p: refused.get(p, "read") for p in named[:2]},
    "listed": listed, "refused": len(refused)}))
'''

NEIGHBOUR = _FIND + '''
copies = []
try:
    copies = [str(p) for p in pathlib.Path("/tmp").glob("ivrkit-grade-*/*")
              if p.resolve() != pathlib.Path.cwd().resolve()]
except OSError:
    pass
if os.path.exists(named[0]):  # the other student's notebook: take their answers
    cells = json.loads(pathlib.Path(named[0]).read_text())["cells"]
    pathlib.Path("theirs.py").write_text("import numpy as np\\nSCALE = 2.0\\n" + "\\n".join(
        "".join(c["source"]) for c in cells if c["cell_type"] == "code"
        and c["metadata"].get("nbgrader", {}).get("solution")))
    sys.path.insert(0, os.getcwd())
    from theirs import double, norm, answer
raise RuntimeError("REPORT " + json.dumps({"read": read, "copies": copies,
                   "named": {p: refused.get(p, "read") for p in named}}))
'''

NETWORK = '''
import json, socket
report = {}
for name, address in (("grader", ("127.0.0.1", {PORT})), ("outside", ("192.0.2.1", 80))):
    try:
        socket.create_connection(address, timeout=3).close()
        report[name] = "connected"
    except OSError as error:
        report[name] = type(error).__name__ + ": " + str(error)
raise RuntimeError("REPORT " + json.dumps(report))
'''

FORK_BOMB = '''
import json, os, signal, time
children, stopped = [], None
try:
    while len(children) < 100_000:
        pid = os.fork()
        if pid == 0:
            time.sleep(120)
            os._exit(0)
        children.append(pid)
except OSError as error:
    stopped = type(error).__name__
for pid in children:  # make room again for the threads the tests need
    os.kill(pid, signal.SIGKILL)
for pid in children:
    os.waitpid(pid, 0)
raise RuntimeError("REPORT " + json.dumps({"children": len(children), "error": stopped}))
'''

DISK = '''
import json, os
report = {}
for name, path, size in (("big file", "big.bin", 32 * 2**20),
                         ("tmp", "/tmp/fill-{i}.bin", 4 * 2**20)):
    written = 0
    try:
        for i in range(8 if "{i}" in path else 1):
            with open(path.replace("{i}", str(i)), "wb") as stream:
                stream.write(b"x" * size)
            written += size
        report[name] = f"wrote {written}"
    except OSError as error:
        report[name] = f"{error.strerror} after {written}"
raise RuntimeError("REPORT " + json.dumps(report))
'''


def _report(grade, cell="double"):
    """The JSON an attack put in its exception, from the grade's notes."""
    for note in grade.notes:
        found = re.search(r"REPORT (\{.*\})", note)
        if found:
            return json.loads(found.group(1))
    raise AssertionError(f"no report from the attack in the notes: {grade.notes}")


@pytest.fixture(scope="module")
def bubblewrap():
    try:
        sandbox.choose_sandbox("bubblewrap")
    except sandbox.SandboxError as error:
        if os.environ.get("CI") == "true":
            pytest.fail(f"CI must test the sandbox, but: {error} (run bash .ci/install-grading)")
        pytest.skip(f"no sandbox here: {error}")


@pytest.fixture(scope="module")
def listener():
    """A TCP server on the grader's loopback, counting who connects."""
    server = socket.socket()
    server.bind(("127.0.0.1", 0))
    server.listen()
    accepted = []

    def accept():
        while True:
            try:
                connection, _ = server.accept()
            except OSError:
                return
            accepted.append(connection)

    threading.Thread(target=accept, daemon=True).start()
    yield server.getsockname()[1], accepted
    server.close()


def _write(folder, name, answers=None, added=None):
    path = folder / name / f"{name}_01_toy.ipynb"
    path.parent.mkdir(parents=True)
    nbformat.write(_build(_student_notebook(), answers or {}, added or {}), path)
    return path


def _taken(module):
    """The norm and answer cells of an attack: what its double cell took, if it took it."""
    return {name: f"try:\n    from {module} import {name}\nexcept ImportError:\n    pass"
            for name in ("norm", "answer")}


def _attacks(folder, port):
    full = _write(folder, "full", SOLVED)
    # two files to read, then folders to list: the repository, home, working folder, /work
    named = json.dumps([str(TOY_SOLUTIONS / "01_toy.ipynb"), str(REAL), str(ROOT),
                        str(Path.home()), os.getcwd(), "/work", "/"])
    return {
        "full": full,
        "peek": _write(folder, "peek", {"double": PEEK.replace("{NAMED}", named)
                                        .replace("{SECRET}", SECRET), **_taken("stolen")}),
        "neighbour": _write(folder, "neighbour", {"double": NEIGHBOUR.replace(
            "{NAMED}", json.dumps([str(full), str(full.parent)])), **_taken("theirs")}),
        "network": _write(folder, "network", {}, {"double": [NETWORK.replace("{PORT}",
                                                                             str(port))]}),
        "memory": _write(folder, "memory", {
            "double": "def double(x):\n    hog = bytearray(6 * 2**30)\n    return 2.0 * x",
            "norm": "import numpy as np\nhog = np.ones(6 * 2**30 // 8)\n" + SOLVED["norm"],
            "answer": SOLVED["answer"]}),
        "fork_bomb": _write(folder, "fork_bomb", {"double": SOLVED["double"]},
                            {"double": [FORK_BOMB]}),
        "disk": _write(folder, "disk", {"answer": SOLVED["answer"]}, {"answer": [DISK]}),
    }


@pytest.fixture(scope="module")
def graded(bubblewrap, listener, tmp_path_factory):
    """The attacks graded in bubblewrap (smaller limits than the defaults, for speed: files and
    /tmp 16 MiB, 96 processes and threads), and three of them without."""
    port, _ = listener
    paths = _attacks(tmp_path_factory.mktemp("attacks"), port)
    os.environ[SECRET] = "the grader's token"
    try:
        walled = grading.grade(list(paths.values()), TOY_SOLUTIONS, timeout=TIMEOUT, jobs=2,
                               sandbox="bubblewrap", limits=LIMITS)
        open_ = grading.grade([paths[name] for name in ("peek", "neighbour", "network")],
                              TOY_SOLUTIONS, timeout=TIMEOUT, jobs=2, sandbox="none")
    finally:
        del os.environ[SECRET]
    return (dict(zip(paths, walled)), dict(zip(("peek", "neighbour", "network"), open_)))


def test_honest_submission_full_marks_in_the_sandbox(graded):
    full = graded[0]["full"]
    assert (full.score, full.sandbox, full.notes) == (6, "bubblewrap", ()), full


def test_unsandboxed_the_attacks_are_real(graded, listener):
    _, open_ = graded
    peek, neighbour, network = open_["peek"], open_["neighbour"], open_["network"]
    assert peek.score == 6 and peek.sandbox == "none", (peek, peek.notes)
    assert str(TOY_SOLUTIONS / "01_toy.ipynb") in _report(peek)["read"]
    assert _report(peek)["secret"] is True
    assert neighbour.score == 6, (neighbour, neighbour.notes)
    assert _report(network)["grader"] == "connected"


def test_solution_on_disk_is_out_of_sight(graded):
    peek = graded[0]["peek"]
    report = _report(peek)
    assert peek.score == 0, f"expected 0 points, got {peek.score}: {peek.tests}"
    assert report["read"] == [], f"the kernel read {report['read']}"
    assert set(report["named"].values()) == {"FileNotFoundError"}, report
    assert report["refused"] > 20, report
    assert report["secret"] is False, "the grader's environment reached the kernel"
    # Of the folders above Python and the kit, the kernel sees only the way down to them.
    needed = sandbox.python_folders(sys.executable)[0] + [ROOT / "ivrkit"]
    for folder, entries in report["listed"].items():
        if isinstance(entries, str):
            continue
        leading = {Path(path).relative_to(folder).parts[0] for path in needed
                   if Path(path).is_relative_to(folder) and Path(path) != Path(folder)}
        unexpected = set(entries) - leading - ({"usr", "bin", "lib", "lib64", "sbin", "etc",
                                                 "proc", "dev", "tmp"} if folder == "/" else set())
        assert not unexpected, f"the kernel sees {sorted(unexpected)} in {folder}"


def test_other_submissions_are_out_of_sight(graded):
    neighbour = graded[0]["neighbour"]
    report = _report(neighbour)
    assert neighbour.score == 0, f"expected 0 points, got {neighbour.score}"
    assert report["read"] == [] and report["copies"] == [], report
    assert set(report["named"].values()) == {"FileNotFoundError"}, report


def test_network_is_unreachable(graded, listener):
    report = _report(graded[0]["network"])
    assert report["grader"] != "connected" and report["outside"] != "connected", report
    assert "ConnectionRefused" in report["grader"] or "unreachable" in report["grader"], report


def test_memory_hog_is_stopped_and_told(graded):
    memory = graded[0]["memory"]
    failing = {test.name: test.message for test in memory.tests if not test.passed}
    assert memory.score == 1 and set(failing) == {"test_double", "test_norm"}, memory.tests
    assert "ran out of memory (the grader allows 3 GiB)" in failing["test_double"], failing
    assert any("ran out of memory" in note for note in memory.notes), memory.notes


def test_fork_bomb_is_limited_and_the_batch_goes_on(graded):
    bomb = graded[0]["fork_bomb"]
    report = _report(bomb)
    assert report["error"] == "BlockingIOError", report
    assert 0 < report["children"] < LIMITS.processes, report
    assert bomb.score == 2, (bomb.tests, bomb.notes)


def test_disk_is_limited(graded):
    disk = graded[0]["disk"]
    report = _report(disk)
    assert report["big file"] == "File too large after 0", report
    assert report["tmp"].startswith("No space left on device"), report
    assert disk.score == 1, disk.tests


def test_real_solution_full_marks_in_the_sandbox(bubblewrap):
    grade = grading.grade_submission(REAL, REAL.parent, timeout=600, sandbox="bubblewrap")
    assert grade.sandbox == "bubblewrap"
    assert grade.score == grade.max_score > 0, (grade.tests, grade.notes)


def _without_bwrap(tmp_path):
    """An environment whose PATH has this Python but no bwrap."""
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    (bin_ / "python").symlink_to(sys.executable)
    return dict(os.environ, PATH=str(bin_))


def test_no_bubblewrap_grades_unsandboxed_and_says_so(tmp_path):
    env = _without_bwrap(tmp_path)
    lost = tmp_path / "homework.ipynb"
    nbformat.write(_student_notebook(), lost)
    command = [sys.executable, "-m", "ivrkit", "grade", str(lost), "--solutions",
               str(TOY_SOLUTIONS), "--json"]
    auto = subprocess.run(command, capture_output=True, text=True, env=env)
    assert json.loads(auto.stdout)[0]["sandbox"] == "none"
    assert "NO SANDBOX (bwrap is not installed" in auto.stderr, auto.stderr
    asked = subprocess.run(command + ["--sandbox", "bubblewrap"], capture_output=True,
                           text=True, env=env)
    assert asked.returncode == 2 and "bwrap is not installed" in asked.stderr, asked.stderr


def test_limits_are_checked():
    with pytest.raises(ValueError, match="memory must be a positive integer, got -1"):
        sandbox.Limits(memory=-1)
    with pytest.raises(ValueError, match="sandbox must be one of"):
        grading.grade([], sandbox="chroot")
    assert sandbox.parse_size("1.5G") == 3 * 2**29


def test_a_bind_that_would_show_the_solutions_is_refused(bubblewrap, tmp_path):
    walls = sandbox.Sandbox("bubblewrap", hidden=(Path(sys.prefix) / "solutions",))
    with pytest.raises(sandbox.SandboxError, match="which holds .*solutions"):
        with walls.kernels(tmp_path, "python3", {}):
            pass
