"""The benchmark's sections for options 4.1 and 4.3: every row there, numbers that could be true.

A benchmark, not a timed test: the accuracy targets are asserted in tests/vision/test_joint1.py
and test_black.py; here only that the sections measure what they name.
"""

import math

import pytest

from ivrkit import bench
from ivrkit.bench import cli, options


@pytest.mark.parametrize("measure, joints, key", [
    (options.measure_joint1, (1, 2, 3, 4), "joint1_moving"),
    (options.measure_black, (2, 3, 4), "black_joints"),
])
def test_a_short_run_has_every_row(measure, joints, key):
    motion = {"joint1_moving": "task 2.1 + joint 1", "black_joints": "task 2.1"}[key]
    section = measure(seconds=1.0, rate=5.0, motions=(motion,), lightings=("fixed", "varying"))
    assert section.key == key
    names = [row.name for row in section.rows]
    expected = [f"{motion}, {light} light: joint {j} {kind}" for light in ("fixed", "varying")
                for j in joints for kind in ("RMSE", "max error")]
    assert names[:-3] == expected, f"expected rows {expected}, got {names[:-3]}"
    assert all(name.startswith("ms per frame: ") for name in names[-3:]), names[-3:]
    for row in section.rows:
        assert row.value is not None and math.isfinite(row.value) and row.value >= 0, row
        if row.name.endswith("max error"):
            assert row.limit == options.MAX_ERROR_LIMIT, row
        if row.name.endswith("RMSE"):
            assert row.limit == options.RMSE_LIMIT, row
    total, parts = section.rows[-1].value, [row.value for row in section.rows[-3:-1]]
    assert total == pytest.approx(sum(parts)), f"expected {sum(parts)} ms in all, got {total}"


def test_a_failing_run_raises_rather_than_hiding():
    """The bench never turns a failure into a row: the error reaches the caller."""
    with pytest.raises(ValueError, match="lighting must be one of"):
        options.measure_black(seconds=1.0, rate=5.0, motions=("task 2.1",), lightings=("dim",))


def test_the_sections_are_registered():
    assert cli.OPTION_SECTIONS == ("joint1_moving", "black_joints")
    assert set(cli.OPTION_SECTIONS) <= set(bench.SECTIONS)


def test_unknown_motions_are_refused():
    with pytest.raises(ValueError, match=r"motions must be among \('task 2.1', 'random, seed 8'\)"):
        options.measure_black(seconds=0.2, motions=("figure of eight",))
