"""The benchmark's worlds section: every row there, numbers that could be true, registered.

A benchmark, not a timed test: the invariants themselves are asserted in tests/test_world.py.
"""

import math

from ivrkit import bench
from ivrkit.bench import cli, worlds


def test_a_short_run_has_every_row():
    section = worlds.measure_worlds(count=1, vision_seconds=1.0, vision_rate=2.0,
                                    control_seconds=1.0, vision_loop=0)
    assert section.key == "worlds"
    names = [row.name for row in section.rows]
    for _, name, _, _, worst in worlds.ROWS:
        kind = "worst" if worst else "min"
        for expected in (f"generated worlds: {name}, {kind}", f"generated worlds: {name}, median",
                         f"original world: {name}"):
            assert expected in names, f"expected a row {expected!r}, got {names}"
    assert names[-1] == "predictor agrees with the real loop"
    for row in section.rows:
        if "vision in the loop" in row.name:
            assert row.value is None, f"{row.name}: expected no value with vision_loop=0"
            continue
        assert row.value is not None and math.isfinite(row.value), row
        if "RMSE" in row.name or "max error" in row.name:
            assert row.value >= 0, row


def test_the_section_is_registered_and_left_out_of_quick():
    assert "worlds" in bench.SECTIONS and "worlds" in cli.QUICK_SKIPS
