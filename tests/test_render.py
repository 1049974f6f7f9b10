"""Both cameras drawn at once (``parallel_render``): the same pixels, and a worker that never strays.

The render worker draws camera 2 in a process of its own while the Sim draws camera 1. Every
test compares real renders of a Sim with the worker against a Sim without it, run through the
same calls, and checks that each worker process it saw has exited once its Sim is done.
"""

import gc
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from ivrkit import Sim, SimConfig, trajectories
from ivrkit.render import PARALLEL_VARIABLE

SIZE = 160


def running(pid):
    """Whether process ``pid`` runs (a zombie, exited but not reaped, does not count)."""
    stat = f"/proc/{pid}/stat"
    if os.path.exists("/proc/self/stat"):
        try:
            with open(stat) as file:
                return file.read().rpartition(")")[2].split()[0] != "Z"
        except OSError:
            return False
    try:
        os.kill(pid, 0)
    except OSError:
        return False
    return True


def wait_gone(pid, seconds=20.0):
    """Wait until ``pid`` has exited (a bound on the wait, not a timing assertion)."""
    deadline = time.monotonic() + seconds
    while running(pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not running(pid)


def assert_same(images, expected, what):
    for camera, (got, want) in enumerate(zip(images, expected), start=1):
        assert got.shape == want.shape and got.dtype == want.dtype
        differ = int((got != want).any(axis=2).sum())
        assert differ == 0, f"{what}: camera {camera} differs in {differ} pixels"


@pytest.fixture
def auto(monkeypatch):
    """The environment variable unset, as on a student's machine."""
    monkeypatch.delenv(PARALLEL_VARIABLE, raising=False)


@pytest.mark.parametrize("robot", ["coloured", "black"])
@pytest.mark.parametrize("lighting", ["fixed", "varying"])
def test_cameras_drawn_at_once_are_the_cameras_drawn_in_turn(robot, lighting):
    with Sim(SIZE, lighting, robot=robot, parallel_render=True) as sim, \
            Sim(SIZE, lighting, robot=robot, parallel_render=False) as serial:
        assert_same(sim.render(), serial.render(), "first render (the worker is starting)")
        assert sim.render_worker_pid is not None and serial.render_worker_pid is None
        for world in (sim, serial):
            world.set_joints([0.4, -0.6, 1.1, -0.9])
        assert_same(sim.render(), serial.render(), "after set_joints")
        for tick in range(6):  # under motor dynamics: the joints lag a moving command
            for world in (sim, serial):
                world.command(trajectories.sinusoidal_joints(world.t))
                world.step(0.35)
            assert_same(sim.render(), serial.render(), f"tick {tick}, t={sim.t:.2f} s")
        assert sim.render_worker_pid is not None, "the worker stopped on the way"


def test_segmentation_is_unchanged_by_the_worker():
    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        for world in (sim, serial):
            world.command([0.0, 0.7, -0.4, 0.5])
            world.step(0.5)
            world.render()
            world.render()
        for masks, expected in zip(sim.segmentation(), serial.segmentation()):
            assert masks.keys() == expected.keys()
            for name in masks:
                assert np.array_equal(masks[name], expected[name]), name


def test_close_stops_the_worker():
    sim = Sim(SIZE, parallel_render=True)
    sim.render()
    sim.render()
    pid = sim.render_worker_pid
    assert running(pid)
    sim.close()
    assert not running(pid), "close() left the worker running (or unreaped)"
    assert sim.render_worker_pid is None
    sim.close()  # twice is fine


def test_leaving_with_stops_the_worker():
    with Sim(SIZE, parallel_render=True) as sim:
        sim.render()
        sim.render()
        pid = sim.render_worker_pid
    assert not running(pid)


def test_a_forgotten_sim_stops_its_worker():
    sim = Sim(SIZE, parallel_render=True)
    sim.render()
    sim.render()
    pid = sim.render_worker_pid
    del sim
    gc.collect()
    assert not running(pid)


def test_a_sim_closed_before_its_worker_is_ready_stops_it():
    with Sim(SIZE, parallel_render=True) as sim:
        sim.render()  # launches the worker; it is still importing
        pid = sim.render_worker_pid
    assert not running(pid)


def test_a_killed_worker_falls_back_to_drawing_in_turn():
    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        sim.render()
        sim.render()
        pid = sim.render_worker_pid
        os.kill(pid, signal.SIGKILL)
        assert wait_gone(pid)
        for world in (sim, serial):
            world.step(0.2)
        assert_same(sim.render(), serial.render(), "after the worker was killed")
        assert sim.render_worker_pid is None


@pytest.mark.skipif(not hasattr(signal, "setitimer"), reason="needs POSIX interval timers")
def test_an_interrupted_render_leaves_the_sim_usable_and_no_stray_worker():
    def interrupt(signum, frame):
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGALRM, interrupt)
    pids, interrupts = set(), 0
    try:
        with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
            sim.render()
            sim.render()
            # Interrupts land at different points of a render: while this process draws camera
            # 1, or while it reads camera 2 from the worker.
            for delay in np.linspace(0.0005, 0.012, 12):
                pids.add(sim.render_worker_pid)
                signal.setitimer(signal.ITIMER_REAL, delay)
                try:
                    for _ in range(200):
                        sim.render()
                except KeyboardInterrupt:
                    interrupts += 1
                finally:
                    signal.setitimer(signal.ITIMER_REAL, 0)
                for world in (sim, serial):  # a reply left from before would show the old pose
                    world.command(trajectories.sinusoidal_joints(world.t))
                    world.step(0.1)
                assert_same(sim.render(), serial.render(), f"after an interrupt at {delay:.4f} s")
                pids.add(sim.render_worker_pid)
            for world in (sim, serial):
                world.step(0.3)
            assert_same(sim.render(), serial.render(), "after the interrupts and a step")
            current = sim.render_worker_pid
            assert current is not None, "the Sim no longer draws the cameras at once"
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0)
        signal.signal(signal.SIGALRM, previous)
    assert interrupts > 0
    stray = [pid for pid in pids - {None} if running(pid)]
    assert stray == [], f"workers left running: {stray}"



def test_an_interrupt_between_two_reads_of_a_reply_stops_the_worker(monkeypatch):
    """A Ctrl-C that lands after one read of the worker's reply and before the next leaves the
    rest of the reply in the pipe: the worker is stopped and another started, never read out of
    step (the next read would take image bytes for a reply's header)."""
    from ivrkit.render.worker import RenderWorker

    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        sim.render()
        sim.render()
        first, reads = sim.render_worker_pid, []
        read = RenderWorker._read

        def read_then_interrupt(self, buffer):
            read(self, buffer)
            reads.append(len(buffer))
            if len(reads) == 1:
                raise KeyboardInterrupt  # just after the reply's header came in

        monkeypatch.setattr(RenderWorker, "_read", read_then_interrupt)
        with pytest.raises(KeyboardInterrupt):
            sim.render()
        monkeypatch.undo()
        assert not running(first), "expected the worker out of step stopped"
        for world in (sim, serial):
            world.command(trajectories.sinusoidal_joints(world.t))
            world.step(0.1)
        for _ in range(2):  # the first render starts a new worker, the second uses it
            assert_same(sim.render(), serial.render(), "after an interrupt between two reads")
        assert sim.render_worker_pid not in (None, first), "expected a new worker drawing"

PARENT = """
import sys, time
import ivrkit
sim = ivrkit.Sim(64, parallel_render=True)
sim.render()
sim.render()
print(sim.render_worker_pid, flush=True)
time.sleep(600)
"""


@pytest.mark.skipif(os.name != "posix", reason="kills the parent with SIGKILL")
@pytest.mark.parametrize("how", [signal.SIGKILL, signal.SIGTERM])
def test_the_worker_never_outlives_its_parent(how):
    parent = subprocess.Popen([sys.executable, "-c", PARENT], stdout=subprocess.PIPE, text=True)
    try:
        pid = int(parent.stdout.readline())
        assert running(pid)
        parent.send_signal(how)
        parent.wait(timeout=60)
        assert wait_gone(pid), f"the worker {pid} outlived its parent (signal {how!r})"
    finally:
        parent.kill()
        parent.wait()


def test_the_switch_and_its_messages(auto, monkeypatch):
    for value in ("yes", 1, None, "on"):
        with pytest.raises(ValueError, match=r"parallel_render must be one of \('auto', True, "
                                             r"False\), got " + repr(value).replace("'", "\\'")):
            SimConfig(parallel_render=value)
    monkeypatch.setenv(PARALLEL_VARIABLE, "maybe")
    with pytest.raises(ValueError, match=f"the environment variable {PARALLEL_VARIABLE} must be "
                                         r"one of \('0', '1', 'auto'\), got 'maybe'"):
        Sim(SIZE)


@pytest.mark.parametrize(("variable", "keyword", "expected"), [
    ("0", "auto", False), ("1", "auto", True), ("0", True, True), ("1", False, False),
    (None, False, False)])
def test_the_environment_variable_decides_auto(monkeypatch, variable, keyword, expected):
    if variable is None:
        monkeypatch.delenv(PARALLEL_VARIABLE, raising=False)
    else:
        monkeypatch.setenv(PARALLEL_VARIABLE, variable)
    with Sim(SIZE, parallel_render=keyword) as sim:
        sim.render()
        sim.render()
        assert (sim.render_worker_pid is not None) == expected


def test_auto_follows_the_cores(auto):
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    with Sim(SIZE) as sim:
        sim.render()
        assert (sim.render_worker_pid is not None) == (cores > 1)


def test_grading_jobs_turn_it_off(monkeypatch):
    import importlib

    grade = importlib.import_module("ivrkit.grading.grade")
    monkeypatch.setenv(PARALLEL_VARIABLE, "auto")  # restored after the test
    grade._render_in_turn()  # what each --jobs worker process runs first
    assert os.environ[PARALLEL_VARIABLE] == "0"
    with Sim(SIZE) as sim:
        sim.render()
        sim.render()
        assert sim.render_worker_pid is None


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_a_forked_copy_draws_itself_and_leaves_the_worker_alone():
    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        sim.render()
        sim.render()
        pid = sim.render_worker_pid
        child = os.fork()
        if child == 0:  # the copy: closing its Sim must not stop the parent's worker
            code = 0
            try:
                sim.render()
                sim.close()
            except BaseException:
                code = 1
            os._exit(code)
        _, status = os.waitpid(child, 0)
        assert os.WEXITSTATUS(status) == 0
        assert running(pid) and sim.render_worker_pid == pid
        assert_same(sim.render(), serial.render(), "after a forked copy closed")


# -- render_then: a function applied to each image where it was drawn --------------------------

PIXEL_SUM = """
import os


def pid_and_sum(image):
    return os.getpid(), int(image.astype(int).sum())


def fails(image):
    raise ValueError(f"no luck with {image.shape}")


def unpicklable(image):
    return lambda: int(image.sum())
"""


@pytest.fixture
def helpers(tmp_path, monkeypatch):
    """A module of image functions importable here and in a worker started from now on."""
    (tmp_path / "render_then_helpers.py").write_text(PIXEL_SUM)
    monkeypatch.syspath_prepend(str(tmp_path))
    paths = [str(tmp_path)] + [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    monkeypatch.setenv("PYTHONPATH", os.pathsep.join(paths))
    import render_then_helpers

    yield render_then_helpers
    sys.modules.pop("render_then_helpers", None)


def test_render_then_applies_the_function_where_each_camera_was_drawn(helpers):
    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        for tick in range(3):
            for world in (sim, serial):
                world.command(trajectories.sinusoidal_joints(world.t))
                world.step(0.8)
            images, results = sim.render_then(helpers.pid_and_sum)
            assert_same(images, serial.render(), f"render_then at tick {tick}")
            assert [r[1] for r in results] == [int(i.astype(int).sum()) for i in images]
            here, there = (r[0] for r in results)
            assert here == os.getpid()
            if tick:  # the first render starts the worker and draws both here
                assert there == sim.render_worker_pid != os.getpid()
            serial_images, serial_results = serial.render_then(helpers.pid_and_sum)
            assert [r[0] for r in serial_results] == [os.getpid()] * 2


def test_render_then_does_here_what_the_worker_cannot(helpers):
    """A lambda (not importable), a result that will not pickle: applied here, the same result."""
    with Sim(SIZE, parallel_render=True) as sim:
        sim.render()
        images, sums = sim.render_then(lambda image: int(image.astype(int).sum()))
        assert sums == tuple(int(i.astype(int).sum()) for i in images)
        images, made = sim.render_then(helpers.unpicklable)
        assert [m() for m in made] == [int(i.sum()) for i in images]
        assert sim.render_worker_pid is not None


def test_render_then_raises_what_the_function_raises_and_carries_on(helpers):
    with Sim(SIZE, parallel_render=True) as sim, Sim(SIZE, parallel_render=False) as serial:
        sim.render()
        pid = sim.render_worker_pid
        for world in (sim, serial):
            with pytest.raises(ValueError, match=rf"no luck with \({SIZE}, {SIZE}, 3\)"):
                world.render_then(helpers.fails)
        assert sim.render_worker_pid == pid, "the worker keeps running"
        sim.set_joints([0.0, 0.5, 0.3, -0.4])
        serial.set_joints([0.0, 0.5, 0.3, -0.4])
        assert_same(sim.render(), serial.render(), "after the error")
        with pytest.raises(TypeError, match="function must be callable, got int"):
            sim.render_then(3)
