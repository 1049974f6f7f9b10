"""``python -m ivrkit bench --quick`` runs, every section runs, and its numbers are a working kit's.

The bounds below come from the world and the course, not from a run: a pipeline with a wrong
camera model, a swapped axis, a sphere taken for another, a sign error in an angle or a
controller that does not converge breaks them by a wide margin, while a working one meets them
with room to spare. Timings are measured, never asserted (the rows' ✓/✗ say how they compare).
"""

import argparse
import json
import math
import re
import subprocess
import sys
from dataclasses import asdict
from pathlib import Path

import pytest

from ivrkit import bench, geometry
from ivrkit.bench import accuracy as bench_accuracy
from ivrkit.bench import cli as bench_cli

ROOT = Path(__file__).resolve().parents[2]

#: Median 3-D error of the spheres, m: 1.3 px at the cameras' 18 m from the arm (a pixel there is
#: 18 / 476.7 m = 3.8 cm), a sixth of the smallest sphere's radius (0.3 m). Mixing the cameras'
#: axes, the naive orthogonal model's scale or a wrong sphere costs tenths of a metre.
SPHERE_MEDIAN_BOUND = 0.05

#: RMSE of each joint angle, rad: two thirds of the course's bar (every estimate within 0.15 rad),
#: which the worst error must meet itself.
JOINT_RMSE_BOUND = 0.1
JOINT_WORST_BOUND = bench_accuracy.JOINT_ERROR_LIMIT

#: RMSE of the target per axis, and each FK-table distance, m: a quarter of the target's radius
#: (0.4 m), a third of the end effector's (0.3 m). The report's 0.54–0.73 m came from offsets
#: of half a sphere radius; telling the box for the sphere costs metres.
TARGET_RMSE_BOUND = 0.1
FK_DISTANCE_BOUND = 0.1

#: Tracking error above the unreachable-workspace floor, RMS, m: the end effector's radius. A
#: controller with a wrong Jacobian or gain sign drifts off by metres.
TRACKING_ABOVE_FLOOR_BOUND = geometry.SPHERE_RADII["red"]

#: Share of ticks in which vision lost a sphere, the joint estimate or the target, %: under fixed
#: lighting it sees all of them every tick; a broken colour band loses one every tick.
NOT_LOCATED_BOUND = 10.0


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """One run of the quick benchmark, as JSON, with a plot; it fails if any section raises."""
    png = tmp_path_factory.mktemp("bench") / "bench.png"
    process = subprocess.run(
        [sys.executable, "-m", "ivrkit", "bench", "--quick", "--json", "--plot", str(png)],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, (
        f"bench --quick: expected exit 0, got {process.returncode}; stderr:\n"
        f"{process.stderr[-3000:]}")
    return json.loads(process.stdout), png


def _rows(document, key):
    section = next((s for s in document["sections"] if s["key"] == key), None)
    assert section is not None, (
        f"expected section {key!r}, got {[s['key'] for s in document['sections']]}")
    return {row["name"]: row for row in section["rows"]}


def _below(rows, name, bound, unit):
    value = rows[name]["value"]
    assert value is not None, f"{name}: expected a number, got None ({rows[name]['note']})"
    assert value < bound, f"{name}: expected < {bound:g} {unit}, got {value:.4g} {unit}"


def test_quick_has_every_section_and_the_machine(quick):
    document, _ = quick
    keys = [section["key"] for section in document["sections"]]
    expected = [key for key in bench.SECTIONS if key not in bench_cli.QUICK_SKIPS]
    assert keys == expected, f"expected sections {expected}, got {keys}"
    assert document["mode"] == "quick"
    for field in ("cpu", "cores", "python", "numpy", "pybullet", "sympy"):
        assert document["machine"].get(field), f"machine lacks {field!r}: {document['machine']}"


def test_every_row_is_present(quick):
    document, _ = quick
    expected = {
        "vision": [spec[0] for spec in bench_accuracy.VISION_ROWS],
        "control": [spec[0] for spec in bench_accuracy.CONTROL_ROWS],
        "render": [f"render, {size} px, per camera" for size in (200, 400, 800)],
    }
    for key, names in expected.items():
        got = list(_rows(document, key))
        assert got == names, f"{key}: expected rows {names}, got {got}"
    fk = list(_rows(document, "fk"))
    assert len(fk) == len(bench_accuracy.REPORT_FK_TABLE) + 3, (
        f"fk: expected {len(bench_accuracy.REPORT_FK_TABLE) + 3} rows, got {fk}")


def test_values_are_finite_or_explained(quick):
    document, _ = quick
    for section in document["sections"]:
        for row in section["rows"]:
            value, where = row["value"], f"{section['key']}/{row['name']}"
            if value is None:
                assert row["note"], f"{where}: missing value without a note"
                continue
            assert isinstance(value, (int, float)) and math.isfinite(value), (
                f"{where}: expected a finite number, got {value!r}")
            if row["unit"] in ("ms", "s", "x", "rad") or "error" in row["name"]:
                assert value >= 0, f"{where}: expected >= 0, got {value}"
            if row["unit"] == "%":
                assert 0 <= value <= 100, f"{where}: expected a percentage, got {value}"


def test_every_speed_row_is_measured(quick):
    document, _ = quick
    for key in ("render", "tick"):
        for name, row in _rows(document, key).items():
            assert row["value"] is not None and row["value"] > 0, (
                f"{key}/{name}: expected a positive time or ratio, got {row['value']!r}")


def test_the_region_rows_time_both_paths_and_count_the_differing_pixels(quick):
    rows = _rows(quick[0], "region")
    for name, row in rows.items():
        if row["unit"] in ("ms", "x"):
            assert row["value"] is not None and row["value"] > 0, (name, row["value"])
    share = rows["share of each view drawn"]["value"]
    assert 0 < share < 25, f"expected the rectangles to cover a few % of each view, got {share}"
    # At most 1e-4 of the rectangles' pixels may differ (tests/test_regions.py): 100 ppm of them.
    differ = rows["pixels that differ from the whole views"]["value"]
    assert 0 <= differ < 100 * share / 100, f"expected a few edge pixels, got {differ} ppm"


def test_vision_meets_the_course_with_room_to_spare(quick):
    document, _ = quick
    rows = _rows(document, "vision")
    _below(rows, "sphere 3-D error, median", SPHERE_MEDIAN_BOUND, "m")
    for j in (2, 3, 4):
        _below(rows, f"joint {j} RMSE", JOINT_RMSE_BOUND, "rad")
        _below(rows, f"joint {j} max error", JOINT_WORST_BOUND, "rad")
    for axis in "xyz":
        _below(rows, f"target RMSE {axis}", TARGET_RMSE_BOUND, "m")
    for name in ("spheres not located", "ticks without joint estimates", "target not located"):
        _below(rows, name, NOT_LOCATED_BOUND, "%")


def test_vision_by_size_puts_400_px_next_to_800_px():
    # Not in --quick: measured here directly, over 10 s at 1 Hz under both lights.
    section = bench_accuracy.measure_sizes(sizes=(400, 800), seconds=10.0, rate=1.0)
    assert section.key == "vision_sizes" and "vision_sizes" in bench.SECTIONS
    assert "vision_sizes" in bench_cli.QUICK_SKIPS
    names = [f"{name}, {size} px" for name, _, _ in bench_accuracy.SIZE_MEASURES
             for size in (400, 800)]
    rows = {row.name: asdict(row) for row in section.rows}
    assert list(rows) == names, f"expected rows {names}, got {list(rows)}"
    for size in (400, 800):
        _below(rows, f"sphere 3-D error, median, {size} px", SPHERE_MEDIAN_BOUND, "m")
        for j in (2, 3, 4):
            _below(rows, f"joint {j} RMSE, {size} px", JOINT_RMSE_BOUND, "rad")
            _below(rows, f"joint {j} max error, {size} px", JOINT_WORST_BOUND, "rad")
        for axis in "xyz":
            _below(rows, f"target RMSE {axis}, {size} px", TARGET_RMSE_BOUND, "m")
        box = rows[f"box taken for the target, {size} px"]
        assert box["value"] == 0, f"{size} px: the box was taken for the target: {box['note']}"
        assert rows[f"vision per tick, median, {size} px"]["value"] > 0


def test_fk_table_agrees_with_vision_and_the_simulator(quick):
    document, _ = quick
    rows = _rows(document, "fk")
    for name in list(rows)[:len(bench_accuracy.REPORT_FK_TABLE)]:
        _below(rows, name, FK_DISTANCE_BOUND, "m")
    # FK is exact: what is left is float rounding in pybullet's transforms, far below a pixel.
    _below(rows, "FK vs simulator truth, max", 1e-3, "m")


def test_control_tracks_the_target_where_it_can(quick):
    document, _ = quick
    rows = _rows(document, "control")
    for name in ("tracking error above the floor, RMS",
                 "tracking error above the floor, RMS, with null space"):
        _below(rows, name, TRACKING_ABOVE_FLOOR_BOUND, "m")


def test_plot_is_written(quick):
    _, png = quick
    assert png.is_file() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"no PNG at {png}"


def test_markdown_has_a_table_per_section():
    result = bench.measure(quick=True, sections=["render"])
    text = bench.to_markdown(result)
    assert "## Speed: rendering" in text and "| render, 800 px, per camera |" in text, text


def test_unknown_section_is_refused():
    with pytest.raises(ValueError, match="sections must be among"):
        bench.measure(sections=["colour"])


def test_a_section_that_raises_stops_measure(monkeypatch):
    def broken(**kwargs):
        raise RuntimeError("vision lost the red sphere")

    monkeypatch.setattr(bench_accuracy, "measure_fk_table", broken)
    started = []
    with pytest.raises(RuntimeError, match="vision lost the red sphere"):
        bench.measure(quick=True, sections=["fk", "render"], started=started.append)
    assert started == ["fk"], f"expected to stop in section 'fk', got sections started {started}"


def test_the_command_names_the_section_that_raised_and_exits_1(tmp_path):
    process = subprocess.run(
        [sys.executable, "-m", "ivrkit", "bench", "--only", "notebooks", "--solutions",
         str(tmp_path), "--save", str(tmp_path / "bench.json")],
        cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert process.returncode == 1, f"expected exit 1, got {process.returncode}"
    assert "the 'notebooks' section raised" in process.stderr, process.stderr
    assert "FileNotFoundError: names must be notebooks in" in process.stderr, process.stderr
    assert process.stdout == "" and not (tmp_path / "bench.json").exists(), (
        f"expected nothing written, got stdout {process.stdout[:200]!r}")


@pytest.mark.parametrize("argv, message", [
    (["--from", "docs/bench.json", "--plot", "x.png"], "--from prints a saved run"),
    (["--quick", "--page", "docs/benchmarks.md"], "--page needs a full run"),
    (["--only", "fk", "--readme", "docs/benchmarks.md"], "--page needs a full run"),
    (["--from", "docs/bench.json", "--page", "docs/benchmarks.md", "--page", "pyproject.toml"],
     "--page pyproject.toml: the page must hold a table .* got neither"),
    (["--only", "vision,colour"], "--only must name sections among .*, got colour"),
])
def test_contradictory_options_are_refused(argv, message, capsys):
    parser = argparse.ArgumentParser()
    bench_cli.add_arguments(parser)
    with pytest.raises(SystemExit) as exit_info:
        bench_cli.run(parser.parse_args(argv))
    assert exit_info.value.code == 2, f"expected exit status 2, got {exit_info.value.code}"
    err = capsys.readouterr().err
    assert re.search(message, err), f"expected stderr matching {message!r}, got {err!r}"


def test_importing_bench_does_not_import_matplotlib():
    code = "import sys, ivrkit.bench; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", f"expected no matplotlib at import, got {out.stdout!r}"
