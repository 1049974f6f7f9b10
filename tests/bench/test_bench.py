"""``python -m ivrkit bench --quick`` runs and its numbers are finite and sane.

A benchmark, not a timed test: nothing here asserts a speed or an accuracy target (the rows' ✓/✗
say that); these tests check that every row is there and that each number could be true.
"""

import importlib.util
import json
import math
import subprocess
import sys
from pathlib import Path

import pytest

from ivrkit import bench
from ivrkit.bench import accuracy as bench_accuracy
from ivrkit.bench import speed as bench_speed

ROOT = Path(__file__).resolve().parents[2]


def _available(name):
    try:
        return importlib.util.find_spec(name) is not None
    except ImportError:
        return False


@pytest.fixture(scope="module")
def quick(tmp_path_factory):
    """One run of the quick benchmark, as JSON, with a plot."""
    png = tmp_path_factory.mktemp("bench") / "bench.png"
    process = subprocess.run(
        [sys.executable, "-m", "ivrkit", "bench", "--quick", "--json", "--plot", str(png)],
        cwd=ROOT, capture_output=True, text=True, timeout=600)
    assert process.returncode == 0, f"bench failed, stderr:\n{process.stderr[-3000:]}"
    document = json.loads(process.stdout)
    return document, png


def _rows(document, key):
    section = next((s for s in document["sections"] if s["key"] == key), None)
    assert section is not None, f"expected section {key!r}, got {[s['key'] for s in document['sections']]}"
    return {row["name"]: row for row in section["rows"]}


def test_quick_has_every_section_and_the_machine(quick):
    document, _ = quick
    keys = [section["key"] for section in document["sections"]]
    assert keys == ["vision", "fk", "control", "render", "tick", "notebooks"], keys
    assert document["mode"] == "quick"
    for field in ("cpu", "cores", "python", "numpy", "pybullet", "sympy"):
        assert document["machine"].get(field), f"machine lacks {field!r}: {document['machine']}"


def test_every_row_is_present(quick):
    document, _ = quick
    expected = {
        "vision": [spec[0] for spec in bench_accuracy.VISION_ROWS],
        "control": [spec[0] for spec in bench_accuracy.CONTROL_ROWS],
        "notebooks": list(bench_speed.NOTEBOOKS),
    }
    for key, names in expected.items():
        got = list(_rows(document, key))
        assert got[:len(names)] == names, f"{key}: expected rows {names}, got {got}"
    fk = list(_rows(document, "fk"))
    assert len(fk) == len(bench_accuracy.REPORT_FK_TABLE) + 3, fk
    assert list(_rows(document, "render")) == [f"render, {s} px, per camera"
                                                for s in (200, 400, 800)]


def test_values_are_finite_or_explained(quick):
    document, _ = quick
    for section in document["sections"]:
        for row in section["rows"]:
            value = row["value"]
            if value is None:
                assert row["note"], f"{section['key']}/{row['name']}: missing value without a note"
                continue
            assert isinstance(value, (int, float)) and math.isfinite(value), (
                f"{section['key']}/{row['name']}: expected a finite number, got {value!r}")
            if row["unit"] in ("ms", "s", "x", "rad") or "error" in row["name"]:
                assert value >= 0, f"{section['key']}/{row['name']}: expected >= 0, got {value}"
            if row["unit"] == "%":
                assert 0 <= value <= 100, f"{row['name']}: expected a percentage, got {value}"
            if row["unit"] == "x":
                assert value > 0, f"{row['name']}: expected a ratio > 0, got {value}"


def test_speed_rows_need_only_the_simulator(quick):
    document, _ = quick
    rows = {**_rows(document, "render"), **_rows(document, "tick")}
    needed = [name for name in rows if "vision pipeline" not in name]
    for name in needed:
        assert rows[name]["value"] is not None, f"{name}: expected a number, got {rows[name]}"
    ratio = _rows(document, "tick")["vision tick / bare renders"]
    assert 0.1 < ratio["value"] < 100, f"tick / bare renders: got {ratio['value']}, expected ~1"


def test_fk_agrees_with_the_simulator(quick):
    document, _ = quick
    error = _rows(document, "fk")["FK vs simulator truth, max"]["value"]
    assert error is not None and error < 1e-3, f"FK vs truth: expected < 1e-3 m, got {error}"


@pytest.mark.skipif(not _available("ivrkit.vision"), reason="ivrkit.vision not written yet")
def test_vision_rows_are_measured_once_vision_exists(quick):
    document, _ = quick
    rows = _rows(document, "vision")
    for name in ("sphere 3-D error, median", "joint 2 RMSE", "joint 3 RMSE", "joint 4 RMSE"):
        assert rows[name]["value"] is not None, f"{name}: expected a number, got {rows[name]}"
    # Sane: sphere errors of at most a sphere's diameter, joint errors within a joint's range.
    assert rows["sphere 3-D error, median"]["value"] < 1.4
    assert all(rows[f"joint {j} RMSE"]["value"] < math.pi for j in (2, 3, 4))
    fk = _rows(document, "fk")
    assert fk["vision vs FK, max"]["value"] is not None


def test_notebooks_are_skipped_in_quick_mode(quick):
    document, _ = quick
    for name, row in _rows(document, "notebooks").items():
        assert row["value"] is None and "quick" in row["note"], f"{name}: {row}"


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


def test_importing_bench_does_not_import_matplotlib():
    code = "import sys, ivrkit.bench; print('matplotlib' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False", f"expected no matplotlib at import, got {out.stdout!r}"
