"""The student kit holds what students get, and no line of any solution or hidden test."""

import re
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
    wheel holds no hidden test line and no substantial solution line (the modules the
    exercises' ``kit_answers`` name are the instructors' side and not in the wheel at all:
    earlier stages stand in from the simulator, :mod:`ivrkit.standins`). Short lines are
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


def test_no_model_solution_stands_for_most_of_its_length_in_the_wheel(kit):
    """Issue 21's bar, with the grader's own fingerprints (copydetect's winnowing, names and
    literals normalised, :data:`ivrkit.grading.similarity.NOISE` tokens a k-gram): no solution
    cell's own code (less what the released notebook gives) has half of it in one file of the
    wheel."""
    import io

    copydetect = pytest.importorskip("copydetect")
    from ivrkit.grading.similarity import NOISE

    (wheel,) = (kit / "wheels").glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        files = {name: copydetect.CodeFingerprint(name, NOISE, 1, fp=io.StringIO(
            archive.read(name).decode())) for name in archive.namelist() if name.endswith(".py")}
    shares, covered = {}, set()
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        solution = nbformat.read(path, as_version=4)
        given = {line.strip() for cell in coursework.release_notebook(solution, path.name).cells
                 if cell.cell_type == "code" for line in cell.source.splitlines()}
        for cell in solution.cells:
            if cell.cell_type != "code" or coursework.cell_role(cell) != "solution":
                continue
            own = "\n".join(line for line in coursework.full_source(cell.source).splitlines()
                            if line.strip() not in given)
            mine = copydetect.CodeFingerprint("solution.py", NOISE, 1, fp=io.StringIO(own))
            share, name = max((copydetect.compare_files(mine, theirs)[1][0], name)
                              for name, theirs in files.items())
            shares[path.stem, coursework.grade_id(cell)] = (round(float(share), 2), name)
            covered.add(path.stem)
    assert len(covered) == 9 and ("01_sinusoidal_motion", "fit_signal") in shares, sorted(shares)
    most = {key: value for key, value in shares.items() if value[0] >= 0.5}
    assert most == {}, f"model solutions standing for most of their length in the wheel: {most}"


def test_the_kits_files_mention_only_what_the_kit_has(kit):
    """The kit's README and requirements speak of the kit: ivrkit from its wheel (not
    "editable"), no README table or section the kit's README lacks, no file it does not hold."""
    readme = (kit / "README.md").read_text()
    headings = {line.lstrip("#").strip().lower() for line in readme.splitlines()
                if line.startswith("#")}
    for name in ("README.md", "environment.txt", "binder/requirements.txt", "binder/postBuild"):
        text = (kit / name).read_text()
        assert "editable" not in text.lower() and "-e ." not in text.splitlines(), name
        for part in re.findall(r"README's (\w+)", text):
            assert part.lower() in headings, f"{name} refers to the README's {part}: {headings}"
        for path in re.findall(r"(?<![\w/.])((?:docs|notebooks|wheels|binder)/[\w./-]*\w)", text):
            assert (kit / path.split("#")[0]).exists(), f"{name} names {path}, not in the kit"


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


# -- the kit installed as a student installs it ----------------------------------------------------

def every_kit_answer():
    """``{dotted name: notebook}`` of every name in a solution cell's ``kit_answers``."""
    from ivrkit.grading.plan import kit_answers

    names = {}
    for path in sorted(SOLUTIONS.glob("*.ipynb")):
        for cell in nbformat.read(path, as_version=4).cells:
            names |= {name: path.stem for name in kit_answers(cell)}
    return names


def count_exercises():
    """``(exercises listing kit answers, exercises)``: the graded solution cells of 01-09."""
    from ivrkit.grading.plan import kit_answers

    cells = [cell for path in sorted(SOLUTIONS.glob("*.ipynb"))
             for cell in nbformat.read(path, as_version=4).cells
             if cell.cell_type == "code" and coursework.cell_role(cell) == "solution"]
    return sum(1 for cell in cells if kit_answers(cell)), len(cells)


@pytest.fixture(scope="module")
def kit_python(kit, tmp_path_factory):
    """The Python of a fresh virtual environment with the kit installed by its README's command."""
    import subprocess
    import sys

    readme = (kit / "README.md").read_text()
    command = "pip install -r environment.txt"
    assert command in readme, readme
    venv = tmp_path_factory.mktemp("student") / ".venv"
    subprocess.run([sys.executable, "-m", "venv", str(venv)], check=True)
    python = venv / "bin" / "python"
    result = subprocess.run([str(python), "-m", *command.split()], cwd=kit, capture_output=True,
                            text=True)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-3000:]
    return python


def run_in(python, code):
    """Run ``code`` with ``python`` in an empty folder (never this checkout's, whose ivrkit
    would come first on ``sys.path``)."""
    import subprocess
    import tempfile

    with tempfile.TemporaryDirectory() as empty:
        result = subprocess.run([str(python), "-c", code], capture_output=True, text=True,
                                cwd=empty)
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    return result.stdout


def test_no_kit_answer_resolves_in_the_kit(kit_python):
    import json

    names = every_kit_answer()
    found = json.loads(run_in(kit_python, (
        "import json\nfrom ivrkit.coursework.answers import resolve_name\n"
        f"names = {sorted(names)!r}\n"
        "print(json.dumps([n for n in names if resolve_name(n) is not None]))\n")))
    assert found == [], f"kit answers importable in the kit: {found}"
    listed, exercises = count_exercises()
    assert listed == exercises == 25, (
        f"{listed} of the {exercises} exercises (graded solution cells) list kit answers")


def test_the_kit_imports_no_module_of_the_instructors_side(kit_python):
    out = run_in(kit_python, (
        "import importlib.util as u\n"
        "for name in ('ivrkit.vision', 'ivrkit.kinematics', 'ivrkit.control', 'ivrkit.law',\n"
        "             'ivrkit.grading', 'ivrkit.bench', 'ivrkit.coursework.references'):\n"
        "    print(name, u.find_spec(name) is not None)\n"
        "import ivrkit, ivrkit.sim, ivrkit.standins, ivrkit.coursework, ivrkit.plots\n"
        "from ivrkit.world import World\n"
        "print(World.for_student('s1234567', course='ivr-2027').key)\n"))
    lines = out.split("\n")
    assert all(line.endswith("False") for line in lines[:7]), out
    from ivrkit.world import World
    assert lines[7] == World.for_student("s1234567", course="ivr-2027").key, (
        "the same id must give the same world in the kit and in the repository")


def help_texts(source):
    """The docstrings and comments of a module's ``source``: what ``help()`` and a reader see,
    not its code (``__main__``'s table names the instructors' commands in order to leave them
    out)."""
    import ast
    import io
    import tokenize

    comments = [token.string for token in tokenize.generate_tokens(io.StringIO(source).readline)
                if token.type == tokenize.COMMENT]
    docstrings = [node.value.value for node in ast.walk(ast.parse(source))  # a string alone
                  if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant)
                  and isinstance(node.value.value, str)]
    return comments + docstrings


def test_the_wheels_help_names_no_module_it_lacks(kit):
    """What ``help()`` shows a student (docstrings, and comments beside the code) names only
    modules the student kit holds: a name such as ``ivrkit.control.damped_pinv`` would point at
    the instructors' side, and at an answer."""
    (wheel,) = (kit / "wheels").glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        sources = {name: archive.read(name).decode() for name in archive.namelist()
                   if name.endswith(".py")}
    held = {name.removesuffix(".py").removesuffix("/__init__").replace("/", ".")
            for name in sources}
    repository = {".".join(path.relative_to(ROOT).with_suffix("").parts).removesuffix(".__init__")
                  for path in (ROOT / "ivrkit").rglob("*.py")}
    assert {"ivrkit.vision", "ivrkit.control.pinv"} <= repository - held
    named, lacking = set(), set()
    for name, source in sorted(sources.items()):
        for text in help_texts(source):
            for dotted in re.findall(r"\bivrkit(?:\.\w+)+", text):
                parts = dotted.split(".")
                module = next(".".join(parts[:k]) for k in range(len(parts), 0, -1)
                              if ".".join(parts[:k]) in repository)
                named.add(dotted)
                if module not in held:
                    lacking.add(f"{name} names {dotted}")
    assert {"ivrkit.loop.follow_target", "ivrkit.standins"} <= named, sorted(named)
    assert not lacking, "the kit's help names what it does not hold:\n" + "\n".join(sorted(lacking))


def test_the_wheel_describes_the_kit_and_needs_no_instructors_package(kit):
    (wheel,) = (kit / "wheels").glob("*.whl")
    with zipfile.ZipFile(wheel) as archive:
        metadata = next(archive.read(n).decode() for n in archive.namelist()
                        if n.endswith("METADATA"))
    assert "## Install (once)" in metadata and "check_my_work" in metadata
    requirements = (kit / "environment.txt").read_text().lower()
    assert "copydetect" not in requirements and "nbgrader" not in requirements


# -- a perfect student in the kit ------------------------------------------------------------------

#: The notebooks a perfect student runs in the kit: all nine.
KIT_READY = ("01_sinusoidal_motion", "02_reconstruction", "03_angle_estimation",
             "04_target_detection", "05_forward_kinematics", "06_closed_loop_control",
             "07_null_space_control", "08_joint1_moving", "09_black_joints")
#: Which stage label each notebook prints when the student's earlier notebook stands beside it.
OWN_STAGES = {"03_angle_estimation": "your locate_spheres",
              "04_target_detection": "your closest_point",
              "05_forward_kinematics": "your locate_spheres",
              "06_closed_loop_control": "your locate_spheres",
              "07_null_space_control": "your controller",
              "08_joint1_moving": "your locate_spheres", "09_black_joints": "your joint_angles"}
# 06's loop on the student's FK of 05; 07's runs on the student's vision of 02 and 04.
MORE_OWN_STAGES = {"06_closed_loop_control": "forward kinematics: your forward_kinematics (05)",
                   "07_null_space_control": "vision: your locate_spheres, your locate_target"}

EXECUTE = """
import sys
from pathlib import Path

import nbformat
from nbclient import NotebookClient

path = Path(sys.argv[1])
nb = nbformat.read(path, as_version=4)
NotebookClient(nb, timeout=1200, kernel_name="python3",
               resources={"metadata": {"path": str(path.parent)}}).execute()
nbformat.write(nb, path)
"""


def perfect_student(released, solution):
    """``released`` with each solution cell's model answer pasted in (by cell id)."""
    from ivrkit.coursework.cells import cell_role, full_source

    answers = {cell.get("id"): cell.source for cell in solution.cells
               if cell_role(cell) == "solution"}
    for cell in released.cells:
        if cell_role(cell) == "solution" and cell.get("id") in answers:
            cell.source = full_source(answers[cell["id"]])
    return released


def run_notebooks(python, paths):
    """Execute each notebook in place with ``python``'s kernel, two at a time; ``{path: error}``."""
    import os
    import subprocess
    from concurrent.futures import ThreadPoolExecutor

    env = dict(os.environ, PATH=f"{Path(python).parent}{os.pathsep}{os.environ['PATH']}")
    env.pop("IVRKIT_NBGRADER", None)

    def run(path):
        result = subprocess.run([str(python), "-c", EXECUTE, str(path)], capture_output=True,
                                text=True, env=env, cwd=path.parent)
        error = re.sub(r"\x1b\[[0-9;]*m", "", result.stderr)  # the traceback without its colours
        return path, None if result.returncode == 0 else error[-1500:]

    with ThreadPoolExecutor(2) as pool:
        return dict(pool.map(run, paths))


def outputs(path):
    nb = nbformat.read(path, as_version=4)
    return "\n".join(out.get("text", "") + str(out.get("data", {}).get("text/plain", ""))
                     + str(out.get("data", {}).get("text/html", ""))
                     for cell in nb.cells if cell.cell_type == "code"
                     for out in cell.get("outputs", []))


def test_a_perfect_student_runs_through_in_the_kit(kit, kit_python, tmp_path):
    folder = tmp_path / "mine"
    folder.mkdir()
    paths = []
    for name in KIT_READY:
        released = nbformat.read(kit / "notebooks" / f"{name}.ipynb", as_version=4)
        solution = nbformat.read(SOLUTIONS / f"{name}.ipynb", as_version=4)
        paths.append(folder / f"{name}.ipynb")
        nbformat.write(perfect_student(released, solution), paths[-1])
    failed = {path.name: error for path, error in run_notebooks(kit_python, paths).items()
              if error}
    assert failed == {}, f"a perfect student's notebooks fail in the kit: {failed}"
    for name, label in OWN_STAGES.items():
        assert label in outputs(folder / f"{name}.ipynb"), f"{name}: figures not from {label}"
    for name, label in MORE_OWN_STAGES.items():
        assert label in outputs(folder / f"{name}.ipynb"), f"{name}: figures not from {label}"


def test_notebook_06_alone_runs_on_the_simulators_stand_ins(kit, kit_python, tmp_path):
    """06 with its own answers and no 02-05 beside it: the simulator stands in for the vision of
    02 and 04 (and gives the box), and its figures say so."""
    name = "06_closed_loop_control"
    folder = tmp_path / "alone" / "only"
    folder.mkdir(parents=True)
    released = nbformat.read(kit / "notebooks" / f"{name}.ipynb", as_version=4)
    solution = nbformat.read(SOLUTIONS / f"{name}.ipynb", as_version=4)
    path = folder / f"{name}.ipynb"
    nbformat.write(perfect_student(released, solution), path)
    assert run_notebooks(kit_python, [path]) == {path: None}
    printed = outputs(path)
    assert ("vision: the simulator's sphere positions, the simulator's target position, "
            "the simulator's box position") in printed, printed[-2000:]
    assert "forward kinematics: the simulator's end effector" in printed, printed[-2000:]
    nb = nbformat.read(path, as_version=4)
    figures = [out for cell in nb.cells if cell.cell_type == "code"
               for out in cell.get("outputs", []) if "image/png" in out.get("data", {})]
    assert len(figures) >= 3, f"06 drew {len(figures)} figures"


# -- Binder and hub images: what repo2docker reads in the kit --------------------------------------
# repo2docker installs binder/requirements.txt, in the kit's folder, with the Python
# binder/runtime.txt names. Those requirements are the kit's environment.txt byte for byte, so
# the venv above (installed by the README's command) is the one repo2docker builds; the perfect
# student's 01 ran in it. repo2docker itself (Docker) is not run here: what it adds is its own
# notebook server.

def test_the_binder_files_are_the_kits(kit):
    binder = kit / "binder"
    assert (binder / "requirements.txt").read_text() == (kit / "environment.txt").read_text()
    runtime = (binder / "runtime.txt").read_text().strip()
    assert runtime in {"python-3.11", "python-3.12", "python-3.13"}, runtime
    assert (binder / "postBuild").read_text().startswith("#!"), "postBuild must be a script"


RUN_ALLOWING_ERRORS = """
import json, sys
import nbformat
from nbclient import NotebookClient
nb = nbformat.read(sys.argv[1], as_version=4)
NotebookClient(nb, timeout=600, kernel_name="python3", allow_errors=True,
               resources={"metadata": {"path": sys.argv[2]}}).execute()
print(json.dumps([o["ename"] for c in nb.cells if c.cell_type == "code"
                  for o in c.get("outputs", []) if o["output_type"] == "error"]))
"""


def test_the_released_notebook_01_stops_only_at_its_stubs(kit, kit_python):
    """In the kit's (and Binder's) environment the student's notebook raises nothing but its
    ``YOUR CODE HERE`` stubs' NotImplementedError, and the NameError of cells using them."""
    import json
    import os
    import subprocess

    notebooks = kit / "notebooks"
    env = dict(os.environ, PATH=f"{Path(kit_python).parent}{os.pathsep}{os.environ['PATH']}")
    done = subprocess.run([str(kit_python), "-c", RUN_ALLOWING_ERRORS,
                           str(notebooks / "01_sinusoidal_motion.ipynb"), str(notebooks)],
                          cwd=notebooks, capture_output=True, text=True, env=env, timeout=1200)
    assert done.returncode == 0, done.stderr[-3000:]
    errors = json.loads(done.stdout.strip().splitlines()[-1])
    assert errors[:1] == ["NotImplementedError"], errors
    assert set(errors) <= {"NotImplementedError", "NameError"}, errors
