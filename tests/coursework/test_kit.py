"""The student kit holds what students get, and no line of any solution or hidden test."""

import zipfile
from pathlib import Path

import nbformat
import pytest

from ivrkit import coursework
from ivrkit.__main__ import main
from ivrkit.coursework.cells import split_regions

ROOT = Path(__file__).resolve().parents[2]
SOLUTIONS = ROOT / "solutions"


def secret_lines():
    """Every line of every solution region and hidden test of the solution notebooks."""
    lines = set()
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for index, cell in enumerate(nb.cells):
            for kind, _, region in split_regions(cell.source, f"{path.name}, cell {index}"):
                if kind in (coursework.SOLUTION, coursework.HIDDEN):
                    lines |= {line.strip() for line in region if len(line.strip()) >= 12}
    return lines


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kit") / "ivr-kit"
    assert main(["release", str(SOLUTIONS), str(tmp_path_factory.mktemp("notebooks")),
                 "--student-kit", str(folder), "--course", "IVR 2027"]) == 0
    return folder


def test_the_kit_holds_what_students_need(kit):
    names = {path.relative_to(kit).as_posix() for path in kit.rglob("*") if path.is_file()}
    notebooks = {f"notebooks/{path.name}" for path in SOLUTIONS.glob("*.ipynb")}
    wheels = [name for name in names if name.startswith("wheels/")]
    assert names == notebooks | {"README.md", "environment.txt", *wheels}, names
    assert len(wheels) == 1 and wheels[0].endswith("-py3-none-any.whl"), wheels
    requirements = (kit / "environment.txt").read_text()
    assert f"./{wheels[0]}" in requirements.splitlines() and "-e ." not in requirements
    readme = (kit / "README.md").read_text()
    for step in ("pip install -r environment.txt", "jupyter lab notebooks/", "check_my_work",
                 "Submit"):
        assert step in readme, step
    with zipfile.ZipFile(kit / wheels[0]) as wheel:
        members = wheel.namelist()
    assert "ivrkit/data/urdf/robot.urdf" in members and "ivrkit/__init__.py" in members
    assert not any(m.startswith(("solutions/", "tests/", "notebooks/")) for m in members)


def test_no_solution_line_or_hidden_test_is_in_the_kit(kit):
    """The notebooks, README and requirements hold no secret line at all; the wheel, which is
    the kit's own public code, holds none of the solutions' substantial lines either, so a
    model answer in solutions/ is the instructor's, not a copy of the kit's reference (short
    generic lines such as ``if axis == "x":`` may coincide)."""
    secrets = secret_lines()
    assert secrets, "the solution notebooks have solution regions"
    texts = {}
    for path in kit.rglob("*"):
        if path.suffix == ".whl":
            with zipfile.ZipFile(path) as wheel:
                texts |= {f"{path.name}!{name}": wheel.read(name).decode("utf-8", "replace")
                          for name in wheel.namelist()}
        elif path.is_file():
            texts[str(path.relative_to(kit))] = path.read_text(encoding="utf-8", errors="replace")
    found = sorted({(name, line) for name, text in texts.items()
                    for line in {raw.strip() for raw in text.splitlines()} & secrets
                    if "!" not in name or len(line.replace(" ", "")) >= 24})
    assert found == [], f"{len(found)} solution or hidden-test lines in the kit: {found[:20]}"


def test_an_existing_kit_is_never_overwritten(kit, capsys):
    assert main(["release", str(SOLUTIONS), str(kit / "notebooks"), "--student-kit",
                 str(kit)]) == 1
    assert "kit must be a new or empty folder" in capsys.readouterr().err
