"""Tests of ivrkit.progress: live bars in terminals, two lines a run in files and pipes."""

import io
import subprocess
import sys

import ivrkit
from ivrkit.control import follow_target
from ivrkit.progress import progress_bar
from ivrkit.recorder import record_motion


class Terminal(io.StringIO):
    def isatty(self):
        return True


def assert_two_lines(text, what):
    lines = text.splitlines()
    assert "\r" not in text and len(lines) <= 2, (
        f"{what}: expected at most a line at the start and one at the end, got {len(lines)} "
        f"lines, {text.count(chr(13))} carriage returns: {text[:300]!r}")
    return lines


def test_a_file_gets_a_line_at_the_start_and_one_at_the_end():
    log = io.StringIO()
    assert list(progress_bar(range(500), description="simulating", file=log)) == list(range(500))
    first, last = assert_two_lines(log.getvalue(), "500 items into a file")
    assert first == "simulating: 500 ticks", first
    assert last.startswith("simulating: 500 ticks in "), last


def test_a_run_cut_short_says_where_it_stopped():
    log = io.StringIO()
    for item in progress_bar(range(10), description="grading", unit="notebook", file=log):
        if item == 3:
            break
    _, last = assert_two_lines(log.getvalue(), "a run cut short")
    assert last.startswith("grading: stopped after 3 of 10 notebooks in "), last


def test_a_terminal_gets_a_live_bar():
    screen = Terminal()
    list(progress_bar(range(50), description="simulating", file=screen))
    assert "\r" in screen.getvalue() and "simulating" in screen.getvalue(), screen.getvalue()


def test_a_pipe_gets_two_lines_a_run():
    code = ("from ivrkit.progress import progress_bar\n"
            "for run in range(2):\n"
            "    for _ in progress_bar(range(2000), description=f'run {run}'):\n"
            "        pass\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          check=True)
    lines = done.stderr.splitlines()
    assert "\r" not in done.stderr and len(lines) == 4, done.stderr[:300]
    assert [line.split(":")[0] for line in lines] == ["run 0", "run 0", "run 1", "run 1"], lines


def test_the_loop_and_the_recorder_write_two_lines_into_a_log(capsys):
    with ivrkit.Sim(image_size=64) as sim:
        record_motion(sim, 2.0, progress=True)
        assert_two_lines(capsys.readouterr().err, "record_motion")
        follow_target(sim, 1.0, progress=True)
        assert_two_lines(capsys.readouterr().err, "follow_target")
