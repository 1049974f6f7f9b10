"""The notebooks as students see them: a real JupyterLab, in headless Chromium.

JupyterLab is started from this Python (``sys.executable -m jupyter lab``) on a temporary copy
of ``solutions/``; Debian's Chromium, driven by Playwright, opens a notebook, clicks
Edit ▸ Clear Outputs of All Cells and Run ▸ Run All Cells, and waits until the kernel is idle
and every code cell shows an execution count. Then it checks what is on the page:

- no error output: no traceback, no exception name in any rendered text, no widget that failed
  to render (stderr without a traceback, such as a progress bar, is fine);
- every figure is an image that loaded, with a nonzero natural size;
- the page threw no uncaught JavaScript error and asked for nothing beyond the local server
  (a classroom may be offline; this machine is);
- in notebook 01, the joint-slider viewer is live: moving the ``q2`` slider with the keyboard
  changes the bytes of the camera images the kernel sends back.

The saved notebook is read back as well: every code cell has an execution count and no output
is an error. Full-page screenshots go to ``artifacts/browser/`` (one per notebook, one after
the slider move), with the server's log and the timings.

Needs ``/usr/bin/chromium`` and ``playwright`` (``bash .ci/install-browser``); without them the
tests skip, except on CI (``CI`` set), where they fail.
"""

import json
import os
import time
from dataclasses import dataclass, field
from pathlib import Path

import nbformat
import pytest

import browser_support as bs

REPO = Path(__file__).resolve().parents[1]
SOLUTIONS = REPO / "solutions"
ARTIFACTS = REPO / "artifacts" / "browser"
MOTION = "01_sinusoidal_motion.ipynb"
VISION = ["02_reconstruction.ipynb", "03_angle_estimation.ipynb", "04_target_detection.ipynb"]
RUN_TIMEOUT = 240.0  # seconds for Run All Cells of one notebook: a real simulation runs
VIEWPORT = {"width": 1280, "height": 900}

TIMINGS = {}


@pytest.fixture(scope="module")
def browser_ready():
    """Skip (or, on CI, fail) where no browser can be driven."""
    problem = bs.browser_problem()
    if problem and os.environ.get("CI", "").lower() not in ("", "0", "false", "no"):
        pytest.fail(f"the browser test must run on CI, but {problem}")
    if problem:
        pytest.skip(problem)


@pytest.fixture(scope="module")
def lab(browser_ready, tmp_path_factory):
    """A JupyterLab on a temporary copy of solutions/, always stopped afterwards."""
    tmp = tmp_path_factory.mktemp("jupyterlab")
    root = bs.copy_coursework(REPO, tmp / "work", "solutions")
    server = bs.JupyterLab(root, tmp / "state")
    start = time.monotonic()
    try:
        server.start()
        TIMINGS["jupyterlab start"] = time.monotonic() - start
        yield server
    finally:
        server.stop()
        ARTIFACTS.mkdir(parents=True, exist_ok=True)
        if server.log_path.exists():
            (ARTIFACTS / "jupyterlab.log").write_bytes(server.log_path.read_bytes())
        (ARTIFACTS / "timings.json").write_text(
            json.dumps({k: round(v, 1) for k, v in TIMINGS.items()}, indent=2) + "\n"
        )


@pytest.fixture(scope="module")
def browser(browser_ready):
    """Headless Debian Chromium, through Playwright."""
    from playwright.sync_api import sync_playwright

    with sync_playwright() as playwright:
        chromium = bs.launch_chromium(playwright)
        try:
            yield chromium
        finally:
            chromium.close()


@dataclass(frozen=True)
class Ran:
    """One notebook after Run All Cells: its page, what the page shows, and the saved file."""

    name: str
    page: object = field(repr=False)
    outputs: bs.Outputs = field(repr=False)
    saved: nbformat.NotebookNode = field(repr=False)
    seconds: float
    page_errors: list = field(repr=False)        # uncaught JavaScript exceptions
    outside_requests: list = field(repr=False)   # URLs the page asked for beyond the server


def run_in_lab(lab, browser, name):
    """Open ``name`` in its own browser context, run all cells, screenshot, save, read back.

    The screenshot is taken even when the run fails, to show where it stopped.
    """
    context = browser.new_context(viewport=VIEWPORT)
    page = context.new_page()
    page.set_default_timeout(60_000)
    page_errors, outside = [], []
    page.on("pageerror", lambda error: page_errors.append(str(error)))
    context.on("request", lambda request: None if bs.is_local(request.url, lab)
               else outside.append(request.url))
    try:
        start = time.monotonic()
        bs.open_notebook(page, lab, name)
        TIMINGS[f"{name}: open"] = time.monotonic() - start
        seconds = bs.run_all_cells(page, timeout=RUN_TIMEOUT)
        TIMINGS[f"{name}: run all cells"] = seconds
        outputs = bs.read_outputs(page)
    finally:
        bs.screenshot(page, ARTIFACTS / f"{Path(name).stem}.png")
    bs.save_notebook(page)
    saved = nbformat.read(lab.root_dir / name, as_version=4)
    return Ran(name, page, outputs, saved, seconds, page_errors, outside)


@pytest.fixture(scope="module")
def motion_run(request):
    if not (SOLUTIONS / MOTION).exists():
        pytest.skip(f"solutions/{MOTION} not present yet")
    run = run_in_lab(request.getfixturevalue("lab"), request.getfixturevalue("browser"), MOTION)
    yield run
    run.page.context.close()


@pytest.fixture(scope="module")
def vision_run(request):
    present = [name for name in VISION if (SOLUTIONS / name).exists()]
    if not present:
        pytest.skip(f"none of {', '.join('solutions/' + n for n in VISION)} present yet")
    run = run_in_lab(request.getfixturevalue("lab"), request.getfixturevalue("browser"), present[0])
    yield run
    run.page.context.close()


RUNS = ["motion_run", "vision_run"]


@pytest.mark.parametrize("which", RUNS)
def test_every_code_cell_runs(request, which):
    run = request.getfixturevalue(which)
    shown = run.outputs.prompts
    not_run = [i for i, p in enumerate(shown) if not bs.EXECUTED_PROMPT.match(p)]
    all_run = bool(shown) and not not_run
    assert all_run, (
        f"{run.name}: expected every code cell to show an execution count, got prompts "
        f"{shown} (code cells {not_run} did not run)")
    unsaved = [i for i, cell in enumerate(run.saved.cells)
               if cell.cell_type == "code" and cell.execution_count is None]
    assert not unsaved, f"{run.name}: saved code cells {unsaved} have no execution count"


@pytest.mark.parametrize("which", RUNS)
def test_no_error_output(request, which):
    run = request.getfixturevalue(which)
    errors = run.outputs.errors
    assert not errors, f"{run.name}: expected no error output, got:\n" + "\n---\n".join(errors)
    saved_errors = [
        f"cell {i}: {out.get('ename')}: {out.get('evalue')}"
        for i, cell in enumerate(run.saved.cells) if cell.cell_type == "code"
        for out in cell.outputs if out.output_type == "error"
    ]
    assert not saved_errors, f"{run.name}: saved error outputs: {saved_errors}"


@pytest.mark.parametrize("which", RUNS)
def test_page_stays_healthy_and_offline(request, which):
    run = request.getfixturevalue(which)
    assert not run.page_errors, f"{run.name}: uncaught JavaScript errors: {run.page_errors}"
    assert not run.outside_requests, (
        f"{run.name}: the page asked for URLs beyond the local server: {run.outside_requests}")


@pytest.mark.parametrize("which", RUNS)
def test_figures_render_as_images(request, which):
    run = request.getfixturevalue(which)
    images, figures = run.outputs.images, run.outputs.figures
    empty = [im for im in images if im["width"] == 0 or im["height"] == 0]
    assert figures, f"{run.name}: expected at least one figure image, got images {images}"
    assert not empty, f"{run.name}: images that did not load (natural size 0): {empty}"


def test_joint_slider_changes_camera_images(motion_run):
    page = motion_run.page
    labels = bs.slider_labels(page)
    assert {"q1", "q2", "q3", "q4"} <= set(labels), (
        f"expected joint sliders q1..q4 in {MOTION}, got slider labels {labels}")
    before = bs.widget_image_digests(page)
    assert len(before) >= 2, f"expected two camera images in the viewer, got {len(before)}"

    start = time.monotonic()
    # q2 rather than q1: with the arm upright, turning joint 1 shows nothing in the cameras.
    readouts = bs.move_slider(page, "q2")
    assert readouts[0] != readouts[1], f"the q2 slider did not move: readout {readouts}"
    after = bs.wait_for_new_images(page, before, timeout=60.0)
    TIMINGS[f"{MOTION}: slider to new images"] = time.monotonic() - start
    bs.screenshot(page, ARTIFACTS / f"{Path(MOTION).stem}-slider.png")

    changed = [i for i, (b, a) in enumerate(zip(before, after)) if b != a]
    assert changed, (
        f"moving q2 from {readouts[0]} to {readouts[1]} left the camera images unchanged "
        f"(sha256 before {before}, after {after})")


def test_harness_sees_a_traceback(lab, browser):
    """A notebook that raises must fail these checks: the harness is not blind."""
    cells = [
        nbformat.v4.new_code_cell("import sys\nprint('50%|#####     |', file=sys.stderr)"),
        nbformat.v4.new_code_cell("1 / 0"),
    ]
    notebook = nbformat.v4.new_notebook(cells=cells, metadata={"kernelspec": {
        "name": "python3", "display_name": "Python 3", "language": "python"}})
    nbformat.write(notebook, lab.root_dir / "zz_raises.ipynb")

    context = browser.new_context(viewport=VIEWPORT)
    try:
        page = context.new_page()
        bs.open_notebook(page, lab, "zz_raises.ipynb")
        bs.run_all_cells(page, timeout=60.0)
        errors = bs.read_outputs(page).errors
    finally:
        context.close()
    assert any("ZeroDivisionError" in text for text in errors), (
        f"expected the ZeroDivisionError to be found, got {errors}")
    assert not any("50%" in text for text in errors), (
        f"stderr without a traceback was taken for an error: {errors}")
