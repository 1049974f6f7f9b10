"""The autograder zip Gradescope takes: ``setup.sh``, ``run_autograder`` and what they install.

``python -m ivrkit gradescope solutions --out autograder.zip`` writes, at the zip's root:

- ``setup.sh``: run once, as root, when Gradescope builds the autograder's image (its Ubuntu
  22.04 or 24.04 base). It installs bubblewrap (apt) for the sandbox, a CPython 3.11 of its own
  whatever the image's Python is, and the kit into a virtual environment in
  ``/opt/ivrkit/venv``;
- ``run_autograder``: run for every submission; it grades ``/autograder/submission/*.ipynb``
  with that environment's ``python -m ivrkit gradescope`` and writes
  ``/autograder/results/results.json``;
- ``requirements.txt``: the repository's pinned ``environment.txt`` but for JupyterLab and the
  test runners (:data:`NOT_GRADING`), ivrkit installed from
- ``wheels/ivrkit-<version>-py3-none-any.whl``: the instructors' kit, built from this checkout
  (ivrkit is on no package index), the whole package;
- ``solutions/``: the solution notebooks, whose tests grade (Gradescope unpacks the zip into
  ``/autograder/source/``, which students' code cannot see where the sandbox runs).

The Python: uv (https://docs.astral.sh/uv/, a pinned release) installs a managed CPython 3.11,
the same on both images, without touching the image's own ``python3`` (3.10 on 22.04, 3.12 on
24.04). Two variables change where things go, for an emulated container
(``tests/grading/test_gradescope.py``) or an image that has what is needed:
``IVRKIT_GRADESCOPE_PYTHON`` names a CPython 3.11-3.13 to make the environment with (no uv, no
download); ``IVRKIT_GRADESCOPE_PREFIX`` replaces ``/opt/ivrkit``. pip reads its usual
configuration (``PIP_INDEX_URL``, ``PIP_FIND_LINKS``, ``pip.conf``) to install the pins.
"""

import re
import tempfile
import zipfile
from pathlib import Path

#: The uv release setup.sh installs (a pinned version, as requirements-dev.txt's).
UV_VERSION = "0.13.15"
#: The CPython setup.sh asks uv for.
PYTHON_VERSION = "3.11"

SETUP_SH = r"""#!/usr/bin/env bash
# ivrkit's autograder: runs once, as root, when Gradescope builds the image (Ubuntu 22.04/24.04).
# IVRKIT_GRADESCOPE_PYTHON: a CPython 3.11-3.13 to use instead of uv's; IVRKIT_GRADESCOPE_PREFIX:
# where the environment goes instead of /opt/ivrkit (both for emulating the container).
set -euo pipefail
source_dir="$(cd "$(dirname "$0")" && pwd)"
prefix="${IVRKIT_GRADESCOPE_PREFIX:-/opt/ivrkit}"
mkdir -p "$prefix"

# The sandbox: bubblewrap. Where it cannot be installed (or cannot run), grading still runs,
# unsandboxed, and says so in the instructors' output.
if ! command -v bwrap >/dev/null 2>&1; then
    (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq bubblewrap) \
        || echo "setup.sh: bubblewrap could not be installed: grading will run unsandboxed"
fi

python="${IVRKIT_GRADESCOPE_PYTHON:-}"
if [ -z "$python" ]; then
    # A CPython of the kit's own, whatever the image's python3 is: uv's managed CPython.
    if ! command -v curl >/dev/null 2>&1; then
        apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq curl
    fi
    curl -LsSf "https://astral.sh/uv/@UV_VERSION@/install.sh" \
        | env UV_INSTALL_DIR="$prefix/bin" UV_NO_MODIFY_PATH=1 sh
    export UV_PYTHON_INSTALL_DIR="$prefix/python"
    "$prefix/bin/uv" python install "@PYTHON_VERSION@"
    python="$("$prefix/bin/uv" python find "@PYTHON_VERSION@")"
fi
"$python" -c 'import sys; assert (3, 11) <= sys.version_info[:2] <= (3, 13), sys.version'
"$python" -m venv "$prefix/venv"
"$prefix/venv/bin/python" -m pip install --quiet --upgrade pip
# The pins of the kit's environment.txt (but JupyterLab and the test runners); ivrkit itself
# from the wheel in this zip.
cd "$source_dir"
"$prefix/venv/bin/python" -m pip install --quiet -r requirements.txt
"$prefix/venv/bin/python" -m ivrkit doctor || true   # a record in the build log
echo "setup.sh: ivrkit installed in $prefix/venv"
"""

RUN_AUTOGRADER = r"""#!/usr/bin/env bash
# ivrkit's autograder: runs for every submission; writes /autograder/results/results.json.
set -euo pipefail
prefix="${IVRKIT_GRADESCOPE_PREFIX:-/opt/ivrkit}"
cd /autograder
mkdir -p /autograder/results
exec "$prefix/venv/bin/python" -m ivrkit gradescope /autograder/source/solutions \
    --submission /autograder/submission --results /autograder/results/results.json \
    --timeout @TIMEOUT@
"""


#: What the repository's requirements hold that grading never runs: the notebook front end and
#: the test runners (left out of the autograder's image, which builds faster without them).
NOT_GRADING = ("jupyterlab", "nbval", "pytest", "pytest-xdist")


def grader_requirements(requirements, wheel):
    """The repository's requirements, pins kept, with ivrkit from ``wheel`` (a path relative to
    the zip) and without what grading never runs (:data:`NOT_GRADING`).

    >>> print(grader_requirements("numpy==2.4.6\\n-e .\\npytest==9.2.0\\n", "wheels/ivrkit.whl"),
    ...       end="")
    numpy==2.4.6
    ./wheels/ivrkit.whl
    """
    lines = []
    for line in requirements.splitlines():
        name = re.match(r"\s*([A-Za-z0-9_.\-]+)\s*==", line)
        if name and name[1].lower() in NOT_GRADING:
            continue
        lines.append(re.sub(r"^\s*-e\s+\.\s*$", f"./{wheel}", line))
    return "\n".join(lines) + "\n"


def _add(archive, name, data, executable=False):
    info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
    info.compress_type = zipfile.ZIP_DEFLATED
    info.external_attr = (0o100755 if executable else 0o100644) << 16
    archive.writestr(info, data)


def write_autograder(solutions, out, *, root=None, timeout=300.0):
    """Write Gradescope's autograder zip for the solution notebooks in folder ``solutions``.

    Parameters
    ----------
    solutions : str or pathlib.Path
        The folder of solution notebooks.
    out : str or pathlib.Path
        The zip to write (replaced if it exists).
    root : str or pathlib.Path, optional
        The checkout to build ivrkit's wheel from and read ``environment.txt`` in (this one).
    timeout : float, seconds
        How long one cell or test may run when grading.

    Returns
    -------
    list of str
        The zip's members.

    Raises
    ------
    FileNotFoundError
        If ``solutions`` holds no notebook, or there is no checkout to build from.

    >>> write_autograder("no/such/folder", "autograder.zip")
    Traceback (most recent call last):
    ...
    FileNotFoundError: solutions must be a folder of solution notebooks, got 'no/such/folder'
    """
    from ivrkit.coursework.kit import build_wheel, package_files, project_root

    notebooks = sorted(Path(solutions).glob("*.ipynb"))
    if not notebooks:
        raise FileNotFoundError(f"solutions must be a folder of solution notebooks, got "
                                f"'{solutions}'")
    root = project_root() if root is None else Path(root)
    if root is None or not (root / "environment.txt").is_file():
        raise FileNotFoundError("the autograder builds ivrkit's wheel from a checkout of the "
                                "kit (with environment.txt); run it in the repository")
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="ivrkit-wheel-") as scratch:
        # The whole package, nothing left out: grading runs the kit's reference stages.
        wheel = build_wheel(scratch, root=root, files=package_files(root),
                            readme=(root / "README.md").read_text(encoding="utf-8"))
        requirements = grader_requirements(
            (root / "environment.txt").read_text(encoding="utf-8"), f"wheels/{wheel.name}")
        setup = SETUP_SH.replace("@UV_VERSION@", UV_VERSION).replace(
            "@PYTHON_VERSION@", PYTHON_VERSION)
        partial = out.with_name(f".{out.name}.partial")
        with zipfile.ZipFile(partial, "w") as archive:
            _add(archive, "setup.sh", setup, executable=True)
            _add(archive, "run_autograder", RUN_AUTOGRADER.replace("@TIMEOUT@", f"{timeout:g}"),
                 executable=True)
            _add(archive, "requirements.txt", requirements)
            _add(archive, f"wheels/{wheel.name}", wheel.read_bytes())
            for path in notebooks:
                _add(archive, f"solutions/{path.name}", path.read_bytes())
            names = archive.namelist()
        partial.replace(out)
    return names
