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


def secret_lines(kinds=(coursework.SOLUTION, coursework.HIDDEN)):
    """Every line of every solution region and hidden test of the solution notebooks."""
    lines = set()
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        nb = nbformat.read(path, as_version=4)
        for index, cell in enumerate(nb.cells):
            for kind, _, region in split_regions(cell.source, f"{path.name}, cell {index}"):
                if kind in kinds:
                    lines |= {line.strip() for line in region if len(line.strip()) >= 12}
    return lines


def answer_modules():
    """The kit's modules that implement an exercise's method (its cells' kit_answers)."""
    import inspect

    from ivrkit.coursework.answers import resolve_name
    from ivrkit.grading.plan import kit_answers

    files = set()
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        for cell in nbformat.read(path, as_version=4).cells:
            for dotted in kit_answers(cell):
                module = inspect.getmodule(resolve_name(dotted))
                if module is not None and module.__name__.startswith("ivrkit"):
                    files.add(module.__name__.replace(".", "/") + ".py")
                    files.add(module.__name__.replace(".", "/") + "/__init__.py")
    return files


@pytest.fixture(scope="module")
def kit(tmp_path_factory):
    folder = tmp_path_factory.mktemp("kit") / "ivr-kit"
    assert main(["release", str(SOLUTIONS), str(tmp_path_factory.mktemp("notebooks")),
                 "--student-kit", str(folder), "--title", "IVR 2027"]) == 0
    return folder


def test_the_kit_holds_what_students_need(kit):
    names = {path.relative_to(kit).as_posix() for path in kit.rglob("*") if path.is_file()}
    notebooks = {f"notebooks/{path.name}" for path in SOLUTIONS.glob("*.ipynb")}
    wheels = [name for name in names if name.startswith("wheels/")]
    binder = {"binder/requirements.txt", "binder/runtime.txt", "binder/postBuild"}
    assert names == notebooks | binder | {"README.md", "environment.txt", *wheels}, names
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
    """The notebooks, README and requirements hold no line of a solution or hidden test; the
    wheel holds no hidden test line, and no substantial solution line outside the kit's own
    answers. Those modules (named by the exercises' ``kit_answers``) are the kit's reference
    stages, shipped by design so that later notebooks run without an earlier one finished:
    calling them scores 0 and copying them is flagged by the similarity report. Short lines are
    idioms (``t = np.asarray(t, dtype=float)``, ``for _ in range(5):``) and may coincide."""
    secrets = secret_lines()
    hidden = secret_lines((coursework.HIDDEN,))
    allowed = answer_modules()
    assert secrets, "the solution notebooks have solution regions"
    texts = {}
    for path in kit.rglob("*"):
        if path.suffix == ".whl":
            with zipfile.ZipFile(path) as wheel:
                texts |= {f"{path.name}!{name}": wheel.read(name).decode("utf-8", "replace")
                          for name in wheel.namelist()}
        elif path.is_file():
            texts[str(path.relative_to(kit))] = path.read_text(encoding="utf-8", errors="replace")
    answer_lines = {line.strip() for name, text in texts.items()
                    if "!" in name and name.split("!", 1)[1] in allowed
                    for line in text.splitlines()}

    def forbidden(name, line):
        if "!" not in name:
            return True
        if line in hidden:
            # In the wheel, a hidden test's idioms (`for _ in range(5):`) may be the kit's too.
            return len(line.replace(" ", "")) >= 20
        # A long solution line elsewhere in the kit that no answer module has: the kit's code
        # and the model answer share a method that isn't the exercise's own reference.
        return (len(line.replace(" ", "")) >= 32 and name.split("!", 1)[1] not in allowed
                and line not in answer_lines)

    found = sorted({(name, line) for name, text in texts.items()
                    for line in {raw.strip() for raw in text.splitlines()} & secrets
                    if forbidden(name, line)})
    assert found == [], f"{len(found)} solution or hidden-test lines in the kit: {found[:20]}"


def test_an_existing_kit_is_never_overwritten(kit, capsys):
    assert main(["release", str(SOLUTIONS), str(kit / "notebooks"), "--student-kit",
                 str(kit)]) == 1
    assert "kit must be a new or empty folder" in capsys.readouterr().err


def test_the_readme_says_to_do_one_option(kit):
    readme = (kit / "README.md").read_text()
    options = [path.stem for path in sorted(SOLUTIONS.glob("*.ipynb"))
               if nbformat.read(path, as_version=4).metadata.get("ivrkit", {}).get("option")]
    assert options == ["07_null_space_control", "08_joint1_moving", "09_black_joints"]
    assert (f"then **one** of {options[0]}, {options[1]} or {options[2]}: they are options"
            in readme), readme


def test_course_is_refused_naming_what_seeds_the_worlds(tmp_path, capsys):
    assert main(["release", str(SOLUTIONS), str(tmp_path / "nb"), "--student-kit",
                 str(tmp_path / "kit"), "--course", "IVR 2027"]) == 2
    error = capsys.readouterr().err
    assert "--course is now --title" in error and "world cell" in error
    assert not (tmp_path / "kit").exists() and not (tmp_path / "nb").exists()


@pytest.fixture(scope="module")
def class_kits(tmp_path_factory):
    """A kit released with a class list of three."""
    folder = tmp_path_factory.mktemp("class")
    ids = ["s1000001", "s1000002", "s1000003"]
    (folder / "ids.txt").write_text("\n".join(ids) + "\n")
    assert main(["release", str(SOLUTIONS), str(folder / "notebooks"), "--student-kit",
                 str(folder / "ivr-kit"), "--class-list", str(folder / "ids.txt")]) == 0
    return folder / "ivr-kit", folder / "ivr-kit-students", ids


def _texts(folder):
    return {path: path.read_bytes() for path in folder.rglob("*") if path.is_file()}


def test_the_shared_kit_lists_no_student(class_kits):
    kit, _, ids = class_kits
    assert not (kit / "students").exists()
    for path, data in _texts(kit).items():
        for student_id in ids:
            assert student_id.encode() not in data, (path, student_id)


def test_each_student_gets_a_kit_of_their_own_with_nothing_of_the_others(class_kits):
    kit, folder, ids = class_kits
    assert sorted(path.name for path in folder.iterdir()) == [f"{i}.zip" for i in ids]
    shared = {path.relative_to(kit).as_posix() for path in _texts(kit)}
    for student_id in ids:
        with zipfile.ZipFile(folder / f"{student_id}.zip") as archive:
            members = {name: archive.read(name) for name in archive.namelist()}
        top = f"ivr-kit-{student_id}/"
        assert {name.removeprefix(top) for name in members} == shared, student_id
        for name, data in members.items():
            for other in ids:
                if other != student_id:
                    assert other.encode() not in data, (student_id, name, other)
            if name.endswith(".ipynb"):
                nb = nbformat.reads(data.decode(), as_version=4)
                assert nb.metadata["ivrkit"]["student_id"] == student_id, name
