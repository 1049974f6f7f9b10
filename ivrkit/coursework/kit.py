"""The student kit: exactly what an instructor hands out, and nothing of the answers.

``python -m ivrkit release solutions notebooks --student-kit DIR`` writes ``DIR`` with

- ``notebooks/``: the student notebooks (as the release step writes them: no solution, no
  hidden test, no output);
- ``wheels/ivrkit-<version>-py3-none-any.whl``: the student side of ivrkit, built from this
  checkout (ivrkit is not on a package index): the modules that set the work (the world,
  ``Sim``, cameras and rendering, trajectories, the recorder, plots, the stand-ins, the student
  side of coursework) and their data, listed once, in ``pyproject.toml``'s import-linter
  contract "Student side" (:func:`student_modules`), which also proves that none of them
  imports a module that answers an exercise. Never the vision pipeline, kinematics, control,
  the law, bench, grading, ``solutions/`` or tests; its long description is the kit's README;
- ``environment.txt``: the repository's pinned requirements less what only instructors need
  (:data:`INSTRUCTORS_ONLY`), installing ivrkit from that wheel instead of from the checkout;
- ``binder/``: what repo2docker reads (Binder, and a JupyterHub image built from the kit):
  ``requirements.txt`` (the same lines as ``environment.txt``), ``runtime.txt`` (the Python)
  and ``postBuild`` (the widgets' front end where the hub's server runs in a Python of its own);
- ``README.md``: for students: install, open, which notebooks to do, check your work, submit.

Nothing else is copied: no ``solutions/``, no grading data, no tests, no class list. With a
class list, each student's kit is a zip of its own *beside* the shared kit
(``<kit>-students/<id>.zip``: the shared kit with the notebooks that student's id is written
in, and nothing of anyone else's), so that the shared kit can be handed to all.
"""

import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
from pathlib import Path

#: The import-linter contract whose source modules are the student side (its name starts so).
STUDENT_CONTRACT = "Student side"
#: Requirements of the repository's environment.txt that the kit leaves out: grading's own.
INSTRUCTORS_ONLY = ("copydetect", "nbgrader")


STUDENT_README = """# {course}: the coursework kit

## Install (once)

You need Python 3.11, 3.12 or 3.13. In a terminal, in this folder:

```bash
python3 -m venv .venv
source .venv/bin/activate          # Windows: .venv\\Scripts\\activate
pip install -r environment.txt
python -m ivrkit doctor            # checks that everything works; ends with a one-line verdict
```

## Open the notebooks

```bash
jupyter lab notebooks/
```

{plan} Each says at the top what you write, how it is
marked and which of the report's figures your code makes. Fill in every cell that says
`YOUR CODE HERE` (code) or `YOUR ANSWER HERE` (written answers). Later notebooks use the
functions you wrote in earlier ones, when those sit beside them in `notebooks/`.

## Check your work

The last cell of each notebook, `check_my_work("NN_name")`, runs the visible tests on your code
and shows which pass. Hidden tests run when your work is graded, so passing the visible ones does
not guarantee full marks. If it cannot find your notebook (for example on Colab), give it the
path: `check_my_work("NN_name", path="NN_name.ipynb")`.

## Submit

Save each notebook (File ▸ Save) and hand in the `.ipynb` files, named as they are or with your
student id in front: `s1234567_03_angle_estimation.ipynb`. Add cells wherever you like, but don't
rename functions or delete or move the given cells: the grader finds your answers by their cells.
"""


#: The Python repo2docker installs for the kit (binder/runtime.txt): the oldest the kit supports.
BINDER_PYTHON = "3.11"

BINDER_POSTBUILD = """#!/usr/bin/env bash
# repo2docker (Binder, a JupyterHub image): where the notebook server runs in a Python of its own
# (NB_PYTHON_PREFIX), it needs the widgets' front end; binder/requirements.txt put the kit in the
# kernel's Python (KERNEL_PYTHON_PREFIX).
set -euo pipefail
if [ -n "${{NB_PYTHON_PREFIX:-}}" ] && [ "${{NB_PYTHON_PREFIX}}" != "${{KERNEL_PYTHON_PREFIX:-}}" ]; then
    "${{NB_PYTHON_PREFIX}}/bin/python" -m pip install --no-cache-dir "jupyterlab_widgets=={widgets}"
fi
"""


def notebook_plan(notebooks):
    """Return the README's sentence on which notebooks to do: the required ones in order, then
    one of the options (notebooks whose metadata says ``"ivrkit": {"option": true}``).

    >>> import nbformat
    >>> def nb(option):
    ...     return nbformat.v4.new_notebook(metadata={"ivrkit": {"option": option}})
    >>> print(notebook_plan({"01_a": nb(False), "07_x": nb(True), "08_y": nb(True)}))
    Do 01_a in order, then **one** of 07_x or 08_y: they are options, and if you hand in more than one, the best counts.
    """
    required = [name for name, nb in notebooks.items()
                if not nb.metadata.get("ivrkit", {}).get("option", False)]
    options = [name for name in notebooks if name not in required]
    text = f"Do {', '.join(required)} in order"
    if not options:
        return text + "."
    choice = " or ".join([", ".join(options[:-1]), options[-1]] if len(options) > 1 else options)
    return (text + f", then **one** of {choice}: they are options, and if you hand in more "
                   f"than one, the best counts.")


def write_binder(kit):
    """Write ``kit/binder/``, what repo2docker reads, from the kit's ``environment.txt``.

    repo2docker runs ``pip install -r binder/requirements.txt`` in the kit's folder (the wheel's
    ``./wheels/...`` path is relative to it) after copying the whole kit, since the
    requirements name a local file. Returns the files written.
    """
    import importlib.metadata

    kit = Path(kit)
    binder = kit / "binder"
    binder.mkdir(exist_ok=True)
    shutil.copy2(kit / "environment.txt", binder / "requirements.txt")
    (binder / "runtime.txt").write_text(f"python-{BINDER_PYTHON}\n", encoding="utf-8")
    try:
        widgets = importlib.metadata.version("jupyterlab_widgets")
    except importlib.metadata.PackageNotFoundError:  # no widgets here: the server's own then
        widgets = "3.*"
    post = binder / "postBuild"
    post.write_text(BINDER_POSTBUILD.format(widgets=widgets), encoding="utf-8")
    post.chmod(0o755)
    return sorted(binder.iterdir())


def write_student_kits(kit, notebooks, folder, student_ids):
    """Write each student's own kit as ``folder/<id>.zip``: the shared kit's files, with the
    notebooks that student's id is written in (:func:`write_student_notebooks`).

    Each zip holds one folder, ``<kit name>-<id>/``, and nothing of any other student.
    Returns the zips written.

    Raises
    ------
    FileExistsError
        If ``folder`` holds files already (nothing is overwritten).
    """
    import zipfile

    kit, folder = Path(kit), Path(folder)
    if folder.exists() and any(folder.iterdir()):
        raise FileExistsError(f"the per-student kits' folder must be new or empty, got "
                              f"'{folder}' with files in it")
    folder.mkdir(parents=True, exist_ok=True)
    shared = sorted(path for path in kit.rglob("*") if path.is_file()
                    and path.relative_to(kit).parts[0] != "notebooks")
    zips = []
    with tempfile.TemporaryDirectory(prefix="ivrkit-kits-") as scratch:
        written = write_student_notebooks(notebooks, scratch, student_ids)
        for student_id in student_ids:
            top = f"{kit.name}-{student_id}"
            target = folder / f"{student_id}.zip"
            with zipfile.ZipFile(target, "w", zipfile.ZIP_DEFLATED) as archive:
                for path in shared:
                    archive.write(path, f"{top}/{path.relative_to(kit).as_posix()}")
                for path in written:
                    if path.parent.name == student_id:
                        archive.write(path, f"{top}/notebooks/{path.name}")
            zips.append(target)
    return zips


def project_root():
    """Return the folder of the checkout ivrkit runs from (with ``pyproject.toml``), or None."""
    here = Path(__file__).resolve().parents[2]
    return here if (here / "pyproject.toml").is_file() else None


def student_modules(root):
    """The student side's modules, as ``pyproject.toml``'s "Student side" contract lists them.

    Parameters
    ----------
    root : str or Path
        The checkout.

    Returns
    -------
    list of str
        Dotted names (a package stands for all its modules).

    Raises
    ------
    ValueError
        If ``pyproject.toml`` has no such contract.

    >>> "ivrkit.world" in student_modules(project_root())
    True
    >>> "ivrkit.vision" in student_modules(project_root())
    False
    """
    settings = tomllib.loads((Path(root) / "pyproject.toml").read_text(encoding="utf-8"))
    for contract in settings.get("tool", {}).get("importlinter", {}).get("contracts", []):
        if contract.get("name", "").startswith(STUDENT_CONTRACT):
            return list(contract["source_modules"])
    raise ValueError(f"pyproject.toml in {root} must have an import-linter contract named "
                     f"{STUDENT_CONTRACT!r}..., got none")


def student_files(root):
    """The files of the student kit's package: the student side's modules, their data, and
    the ``__init__.py`` of every package above them (relative paths, sorted).

    >>> files = student_files(project_root())
    >>> "ivrkit/world/arm.py" in files, "ivrkit/coursework/__init__.py" in files
    (True, True)
    >>> any(name.startswith(("ivrkit/vision/", "ivrkit/grading/")) for name in files)
    False
    """
    root = Path(root)
    files = {"ivrkit/__init__.py", "ivrkit/__main__.py"}
    for dotted in student_modules(root):
        path = root.joinpath(*dotted.split("."))
        parts = dotted.split(".")
        for k in range(1, len(parts)):
            files.add("/".join(parts[:k]) + "/__init__.py")
        if path.is_dir():
            files |= {p.relative_to(root).as_posix() for p in path.rglob("*")
                      if p.is_file() and "__pycache__" not in p.parts and p.suffix != ".pyc"}
        else:
            files.add(path.with_suffix(".py").relative_to(root).as_posix())
    return sorted(files)


def build_wheel(destination, *, root=None, readme=None, files=None):
    """Build the student kit's wheel of ivrkit (:func:`student_files`) into ``destination``.

    Parameters
    ----------
    destination : str or Path
    root : str or Path, optional
        The checkout (this one by default).
    readme : str, optional
        The wheel's long description: the kit's README (the repository's README, written for
        instructors, is never copied).
    files : sequence of str, optional
        The checkout's files to package, relative to ``root``: the student side
        (:func:`student_files`) by default; the Gradescope autograder passes every file of
        the package (:func:`package_files`).

    Returns
    -------
    Path
        The wheel.

    Raises
    ------
    FileNotFoundError
        If there is no checkout to build from (ivrkit installed from a wheel itself).
    RuntimeError
        If the build fails (with pip's message).
    """
    root = project_root() if root is None else Path(root)
    if root is None or not (root / "pyproject.toml").is_file():
        raise FileNotFoundError("the student kit builds ivrkit's wheel from a checkout of the "
                                "kit, but ivrkit was not installed from one; run the command "
                                "in the repository (pip install -e .)")
    destination = Path(destination)
    destination.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ivrkit-wheel-") as scratch:
        # A copy of only the student side, so nothing else of the checkout can leak in.
        source = Path(scratch) / "src"
        source.mkdir()
        shutil.copy2(root / "pyproject.toml", source / "pyproject.toml")
        (source / "README.md").write_text(
            readme or STUDENT_README.format(course="ivrkit", plan="Do the notebooks in order."),
            encoding="utf-8")
        for name in (student_files(root) if files is None else files):
            (source / name).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(root / name, source / name)
        result = subprocess.run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet",
                                 "-w", str(Path(scratch) / "out"), str(source)],
                                capture_output=True, text=True)
        if result.returncode != 0:
            raise RuntimeError(f"building ivrkit's wheel failed:\n{result.stderr[-3000:]}")
        built = sorted((Path(scratch) / "out").glob("ivrkit-*.whl"))
        target = destination / built[0].name
        shutil.copy2(built[0], target)
    return target


def package_files(root):
    """Every file of the ivrkit package in checkout ``root``, relative to it (no bytecode).

    >>> "ivrkit/__init__.py" in package_files(project_root())
    True
    """
    root = Path(root)
    return sorted(path.relative_to(root).as_posix() for path in (root / "ivrkit").rglob("*")
                  if path.is_file() and "__pycache__" not in path.parts
                  and path.suffix != ".pyc")


def student_requirements(requirements, wheel):
    """The repository's requirements with ivrkit installed from ``wheel`` (a relative path),
    less :data:`INSTRUCTORS_ONLY` (with the comment lines just above each).

    >>> text = ("numpy==2.4.6\\n# ivrkit itself (editable)\\n-e .\\n"
    ...         "# grading's similarity report\\ncopydetect==0.5.0\\n")
    >>> print(student_requirements(text, "wheels/ivrkit-0.1.0-py3-none-any.whl"))
    numpy==2.4.6
    # ivrkit itself, from the kit's wheel
    ./wheels/ivrkit-0.1.0-py3-none-any.whl
    <BLANKLINE>
    """
    lines = []
    for line in requirements.splitlines():
        if re.fullmatch(r"\s*-e\s+\.\s*", line):
            line = f"./{wheel}"
        if line.lstrip().startswith("#"):
            line = _kit_wording(line)
        name = re.match(r"\s*([A-Za-z0-9_.-]+)", line)
        if name and name.group(1).lower() in INSTRUCTORS_ONLY:
            while lines and lines[-1].lstrip().startswith("#"):
                lines.pop()
            continue
        lines.append(line)
    return "\n".join(lines) + "\n"


#: What the repository's requirements say that the kit does not have, and what the kit's say
#: instead: the kit installs ivrkit from its wheel, and its README
#: has no Platforms table (the repository's docs/students.md does).
KIT_WORDING = ((r"\s*\(editable\)", ", from the kit's wheel"),
               (r"the README's Platforms table says where each is tested",
                "`python -m ivrkit doctor` checks yours"))


def _kit_wording(comment):
    """A comment line of the repository's requirements as the kit's say it (:data:`KIT_WORDING`).

    >>> _kit_wording("# ivrkit itself (editable); its requires-python turns away others.")
    "# ivrkit itself, from the kit's wheel; its requires-python turns away others."
    >>> _kit_wording("# (the README's Platforms table says where each is tested).")
    '# (`python -m ivrkit doctor` checks yours).'
    """
    for pattern, replacement in KIT_WORDING:
        comment = re.sub(pattern, replacement, comment)
    return comment


def write_student_notebooks(notebooks, folder, student_ids):
    """Write each student's own copy of the notebooks, their id written in, into ``folder/<id>/``.

    Parameters
    ----------
    notebooks : sequence of str or Path
        The released notebooks.
    folder : str or Path
    student_ids : sequence of str

    Returns
    -------
    list of Path
        The files written.

    Raises
    ------
    ValueError
        If an id is not an id or a notebook has no id cell
        (:func:`ivrkit.coursework.worlds.notebook_for_student`).
    """
    import nbformat

    from ivrkit.coursework.worlds import notebook_for_student

    written = []
    for path in sorted(Path(path) for path in notebooks):
        nb = nbformat.read(path, as_version=4)
        for student_id in student_ids:
            target = Path(folder) / student_id / path.name
            target.parent.mkdir(parents=True, exist_ok=True)
            mine = notebook_for_student(nb, student_id)
            nbformat.validate(mine)
            target.write_text(nbformat.writes(mine, version=4) + "\n", encoding="utf-8")
            written.append(target)
    return written


def write_student_kit(notebooks, kit, *, title="IVR", root=None, student_ids=(),
                      student_kits=None):
    """Write the student kit into folder ``kit`` (which must not exist yet or be empty).

    Parameters
    ----------
    notebooks : str or Path, or sequence of them
        The student notebooks as the release step just wrote them: their folder, or the files.
    kit : str or Path
        Where to write the kit.
    title : str
        The README's title (the course's name). Not the course that seeds the students'
        worlds: that is the one the notebooks' world cell names.
    root : str or Path, optional
        The checkout to build ivrkit's wheel from (this one by default).
    student_ids : sequence of str, optional
        A class list: each student also gets a kit of their own, a zip in ``student_kits``
        (:func:`write_student_kits`); the shared kit never lists them.
    student_kits : str or Path, optional
        Where the per-student zips go: ``<kit>-students/`` beside the kit by default.

    Returns
    -------
    list of Path
        The files written (the kit's, then the per-student zips).

    Raises
    ------
    FileExistsError
        If ``kit`` (or the per-student kits' folder) holds files already (nothing is
        overwritten).
    """
    kit = Path(kit)
    if kit.exists() and any(kit.iterdir()):
        raise FileExistsError(f"kit must be a new or empty folder, got '{kit}' with files in it")
    student_kits = Path(student_kits or kit.with_name(f"{kit.name}-students"))
    if student_ids and student_kits.exists() and any(student_kits.iterdir()):
        raise FileExistsError(f"the per-student kits' folder must be new or empty, got "
                              f"'{student_kits}' with files in it")
    root = project_root() if root is None else Path(root)
    if isinstance(notebooks, (str, Path)):
        released = sorted(Path(notebooks).glob("*.ipynb"))
    else:
        released = sorted(Path(path) for path in notebooks)
    (kit / "notebooks").mkdir(parents=True)
    for path in released:
        shutil.copy2(path, kit / "notebooks" / path.name)
    import nbformat

    plan = notebook_plan({path.stem: nbformat.read(path, as_version=4) for path in released})
    readme = STUDENT_README.format(course=title, plan=plan)
    wheel = build_wheel(kit / "wheels", root=root, readme=readme)
    requirements = (root / "environment.txt").read_text(encoding="utf-8")
    (kit / "environment.txt").write_text(
        student_requirements(requirements, wheel.relative_to(kit).as_posix()), encoding="utf-8")
    (kit / "README.md").write_text(readme, encoding="utf-8")
    write_binder(kit)
    files = sorted(path for path in kit.rglob("*") if path.is_file())
    if student_ids:
        files += write_student_kits(kit, released, student_kits, student_ids)
    return files
