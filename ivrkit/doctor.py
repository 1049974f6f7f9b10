"""``python -m ivrkit doctor``: the one command a teaching assistant asks a stuck student to run.

It prints one line per check — the Python and the platform, which pybullet distribution is
installed, whether one 800 px render and one vision step work and how long they take, whether
JupyterLab and the widget packages are there and agree — then a one-line verdict. The exit status
is 1 when something the notebooks need is missing or broken; that check's line names the fix.

Each check is a small function returning a :class:`Check`, so that tests, or a notebook cell,
can run them one at a time:

>>> check_pybullet(names=("no-such-distribution",)).status
'fail'
>>> check_widgets({"jupyterlab": "4.6.7", "ipywidgets": "8.1.9", "jupyterlab_widgets": "1.1.11",
...                "ipykernel": "7.4.0", "matplotlib": "3.11.2"}).detail
'ipywidgets 8.1.9 needs jupyterlab_widgets 3, got 1.1.11'
"""

import hashlib
import importlib.metadata as metadata
import platform
import sys
import time
from dataclasses import dataclass
from typing import Literal

from ivrkit.checks import check_choice

#: The two distributions that install the ``pybullet`` module; exactly one may be installed.
PYBULLET_DISTRIBUTIONS = ("pybullet", "pybullet-arm64")

#: The tested platforms, ``(platform.system(), platform.machine())`` -> CPython 3.x minor versions
#: (the Platforms table of docs/students.md).
SUPPORTED = {("Linux", "x86_64"): (11, 12, 13), ("Darwin", "arm64"): (11, 12, 13),
             ("Darwin", "x86_64"): (11, 12), ("Windows", "AMD64"): (11, 12, 13)}

#: What the notebooks import besides the kit, with what the widget viewer needs of each.
NOTEBOOK_DISTRIBUTIONS = ("jupyterlab", "ipywidgets", "jupyterlab_widgets", "ipykernel",
                          "matplotlib")

#: The fix for anything missing: the README's install command, in the environment it made.
INSTALL = "pip install -r environment.txt (in the kit's folder, its .venv activated)"

STATUSES = ("ok", "warn", "fail")
_LABELS = {"ok": "ok", "warn": "WARN", "fail": "FAIL"}


@dataclass(frozen=True)
class Check:
    """The outcome of one check.

    Attributes
    ----------
    name : str
        What was checked: ``"python"``, ``"platform"``, ``"pybullet"``, ``"render"``,
        ``"vision"`` or ``"notebooks"``.
    status : {"ok", "warn", "fail"}
        ``"fail"``: the notebooks will not work until ``fix`` is done. ``"warn"``: they may work,
        but this is outside what the kit is tested on.
    detail : str
        What was found, in one line.
    fix : str
        What to do about it; empty when nothing is to be done.

    Raises
    ------
    ValueError
        If ``status`` is not one of ``STATUSES``.
    """

    name: str
    status: Literal["ok", "warn", "fail"]
    detail: str
    fix: str = ""

    def __post_init__(self):
        check_choice("status", self.status, STATUSES)

    def __repr__(self):
        return f"Check({self.name!r}, {self.status!r}, {self.detail!r})"


def installed_version(name):
    """The installed version of distribution ``name``, or None if it is not installed.

    >>> installed_version("no-such-distribution") is None
    True
    """
    try:
        return metadata.version(name)
    except metadata.PackageNotFoundError:
        return None


def check_python(version=None):
    """Is this CPython 3.11, 3.12 or 3.13, the versions the kit is tested on?

    Parameters
    ----------
    version : tuple of int, optional
        ``(major, minor, micro)``; default this interpreter's.

    Returns
    -------
    Check
        ``"warn"`` outside 3.11–3.13 (``pip install -r environment.txt`` refuses those).

    >>> check_python((3, 12, 1)).status, check_python((3, 14, 0)).status
    ('ok', 'warn')
    """
    version = tuple(sys.version_info[:3]) if version is None else tuple(version)
    detail = f"{'.'.join(map(str, version))} ({platform.python_implementation()}), {sys.executable}"
    if (3, 11) <= version[:2] <= (3, 13):
        return Check("python", "ok", detail)
    return Check("python", "warn", detail + ": the kit is tested on 3.11, 3.12 and 3.13",
                 fix="make the .venv with Python 3.11, 3.12 or 3.13 (docs/students.md: Platforms)")


def check_platform(system=None, machine=None, minor=None):
    """Is this one of the tested platform and Python pairs (docs/students.md's Platforms table)?

    Parameters
    ----------
    system, machine : str, optional
        As ``platform.system()`` and ``platform.machine()`` name them; default this machine's.
    minor : int, optional
        The Python 3 minor version; default this interpreter's.

    Returns
    -------
    Check
        ``"warn"`` outside the table: pip may find no wheel there for some package.

    >>> check_platform("Darwin", "x86_64", 13).status
    'warn'
    >>> check_platform("Windows", "AMD64", 13).status
    'ok'
    """
    system = platform.system() if system is None else system
    machine = platform.machine() if machine is None else machine
    minor = sys.version_info[1] if minor is None else minor
    detail = _platform_text(system, machine)
    if minor in SUPPORTED.get((system, machine), ()):
        return Check("platform", "ok", detail)
    return Check("platform", "warn", f"{detail} with Python 3.{minor} is not a tested pair",
                 fix="use a platform and Python from the Platforms table of docs/students.md")


def expected_pybullet(system=None, machine=None, minor=None):
    """Which pybullet distribution environment.txt installs here.

    The official ``pybullet`` where it has a wheel (Linux x86_64, CPython 3.11), the
    ``pybullet-arm64`` fork everywhere else: the markers in environment.txt and pyproject.toml.

    >>> expected_pybullet("Linux", "x86_64", 11), expected_pybullet("Linux", "x86_64", 13)
    ('pybullet', 'pybullet-arm64')
    """
    system = platform.system() if system is None else system
    machine = platform.machine() if machine is None else machine
    minor = sys.version_info[1] if minor is None else minor
    official = system == "Linux" and machine == "x86_64" and minor == 11
    return "pybullet" if official else "pybullet-arm64"


def check_pybullet(names=PYBULLET_DISTRIBUTIONS):
    """Is exactly one distribution of the ``pybullet`` module installed, and which?

    Parameters
    ----------
    names : tuple of str
        The distributions that provide the module.

    Returns
    -------
    Check
        ``"fail"`` if none or more than one is installed (two overwrite each other's files);
        ``"warn"`` if it is not the one environment.txt chooses here.

    >>> check_pybullet(names=("no-such-distribution",)).fix.startswith("pip install")
    True
    """
    found = {name: installed_version(name) for name in names}
    found = {name: version for name, version in found.items() if version is not None}
    if not found:
        return Check("pybullet", "fail", f"none of {', '.join(names)} is installed", fix=INSTALL)
    listed = " and ".join(f"{name} {version}" for name, version in found.items())
    if len(found) > 1:
        return Check("pybullet", "fail",
                     f"{listed} are installed: they overwrite each other's `pybullet` module",
                     fix=f"pip uninstall -y {' '.join(found)}, then {INSTALL}")
    (name, version), = found.items()
    expected = expected_pybullet()
    if name != expected:
        return Check("pybullet", "warn", f"{listed}, where environment.txt installs {expected}",
                     fix=f"pip uninstall -y {name}, then {INSTALL}")
    return Check("pybullet", "ok", listed)


def check_render(image_size=800, *, repeats=3):
    """Can the simulator draw both cameras, by which path, and how long does one render take?

    Parameters
    ----------
    image_size : int, pixels
    repeats : int
        Renders timed each way, after one that starts the render worker (the median is given).

    Returns
    -------
    Check
        The detail gives the time of a render as the kit draws it (only the rectangles that can
        show something, :mod:`ivrkit.render.regions`) and of whole views (``full_frame=True``),
        how this pybullet hands back its buffers (NumPy arrays from the official build, Python
        tuples from the pybullet-arm64 fork, converted to bytes), and a digest of the pixels:
        two machines with the same digest drew the same images.

    >>> check_render(image_size=64).status
    'ok'
    """
    try:
        from ivrkit.render import BUFFERS
        from ivrkit.sim import Sim

        times = []
        for full_frame in (False, True):
            with Sim(image_size=image_size, full_frame=full_frame) as sim:
                images = sim.render()
                elapsed = []
                for _ in range(repeats):
                    start = time.perf_counter()
                    sim.render()
                    elapsed.append(time.perf_counter() - start)
                times.append(sorted(elapsed)[len(elapsed) // 2])
                if not full_frame:
                    drawn = images
    except Exception as error:  # whatever broke, the student needs its text and the fix
        return Check("render", "fail", f"{type(error).__name__}: {error}", fix=INSTALL)
    if any(image.shape != (image_size, image_size, 3) or image.min() == image.max()
           for image in drawn):
        return Check("render", "fail", f"the images are blank or of the wrong shape "
                     f"({drawn[0].shape}, {drawn[1].shape})", fix=INSTALL)
    digest = hashlib.sha256(b"".join(image.tobytes() for image in drawn)).hexdigest()[:12]
    path = ("NumPy arrays (the official pybullet)" if BUFFERS == "numpy" else
            "Python tuples, converted to bytes (the pybullet-arm64 fork, without NumPy)")
    return Check("render", "ok", f"two {image_size} px images in {times[0] * 1e3:.0f} ms, "
                 f"the parts that can show something (whole views: {times[1] * 1e3:.0f} ms); "
                 f"buffers as {path} (pixels sha256 {digest})")


def check_vision(image_size=800, *, joints=(0.0, 0.4, -0.3, 0.6), tolerance=2.0):
    """Do the cameras show each sphere where the simulator puts it?

    Each sphere's pixels in each camera (``Sim.segmentation``) are averaged and compared with
    the projection of its true centre (:meth:`ivrkit.Camera.project`): a renderer or camera
    model out of step with the other moves them apart.

    Parameters
    ----------
    image_size : int, pixels
    joints : (4,) float, radians
        Where the arm is placed (every sphere in full view of both cameras).
    tolerance : float, pixels
        The largest distance that counts as working (a sphere's disc averages to within a
        fraction of a pixel of its centre's projection).

    Returns
    -------
    Check
        The time of the segmentation, and the largest distance.

    >>> check_vision(image_size=400).status
    'ok'
    """
    try:
        import numpy as np

        from ivrkit.sim import Sim

        with Sim(image_size=image_size) as sim:
            sim.set_joints(joints)
            truth = sim.truth()
            start = time.perf_counter()
            masks = sim.segmentation()
            elapsed = time.perf_counter() - start
            error = 0.0
            for camera, mask in zip(sim.cameras, masks):
                for colour, centre in truth.spheres.items():
                    v, u = np.nonzero(mask[colour])
                    seen = np.array([u.mean(), v.mean()]) if len(u) else np.full(2, np.inf)
                    error = max(error, float(np.linalg.norm(seen - camera.project(centre))))
    except Exception as error:  # whatever broke, the student needs its text and the fix
        return Check("vision", "fail", f"{type(error).__name__}: {error}", fix=INSTALL)
    if not error <= tolerance:
        return Check("vision", "fail", f"a sphere shows {error:.2f} px from its centre's "
                     f"projection, more than the {tolerance} px tolerance",
                     fix="pip install --force-reinstall -r environment.txt")
    return Check("vision", "ok", f"both cameras' segmentation in {elapsed * 1e3:.0f} ms; "
                 f"every sphere within {error:.2f} px of its centre's projection")


def check_widgets(versions=None):
    """Are JupyterLab, ipywidgets and their glue installed, at versions that work together?

    The joint-slider viewer needs ipywidgets 8, which needs jupyterlab_widgets 3 and
    JupyterLab 3 or later; the figures need matplotlib and the notebooks a kernel (ipykernel).

    Parameters
    ----------
    versions : dict of str -> str or None, optional
        Version of each of ``NOTEBOOK_DISTRIBUTIONS`` (None: not installed); default the
        installed ones.

    Returns
    -------
    Check

    >>> check_widgets({"jupyterlab": "4.6.7", "ipywidgets": None, "jupyterlab_widgets": None,
    ...                "ipykernel": "7.4.0", "matplotlib": "3.11.2"}).detail
    'not installed: ipywidgets, jupyterlab_widgets'
    """
    if versions is None:
        versions = {name: installed_version(name) for name in NOTEBOOK_DISTRIBUTIONS}
    missing = [name for name in NOTEBOOK_DISTRIBUTIONS if versions.get(name) is None]
    if missing:
        return Check("notebooks", "fail", f"not installed: {', '.join(missing)}", fix=INSTALL)
    major = {name: int(versions[name].split(".")[0]) for name in NOTEBOOK_DISTRIBUTIONS}
    problem = None
    if major["ipywidgets"] != 8:
        problem = f"the joint-slider viewer needs ipywidgets 8, got {versions['ipywidgets']}"
    elif major["jupyterlab_widgets"] != 3:
        problem = (f"ipywidgets {versions['ipywidgets']} needs jupyterlab_widgets 3, "
                   f"got {versions['jupyterlab_widgets']}")
    elif major["jupyterlab"] < 3:
        problem = (f"ipywidgets {versions['ipywidgets']} needs JupyterLab 3 or later, "
                   f"got {versions['jupyterlab']}")
    if problem:
        return Check("notebooks", "fail", problem, fix=INSTALL)
    return Check("notebooks", "ok",
                 ", ".join(f"{name} {versions[name]}" for name in NOTEBOOK_DISTRIBUTIONS))


def run_checks(image_size=800):
    """Run every check, in the order the report prints them.

    Returns
    -------
    tuple of Check
    """
    return (check_python(), check_platform(), check_pybullet(), check_render(image_size),
            check_vision(image_size), check_widgets())


def verdict(checks):
    """The report's last line, and the exit status: 1 if any check failed, else 0.

    >>> verdict([Check("python", "ok", "3.13.0")])
    ('verdict: ready: everything the notebooks need works here', 0)
    >>> verdict([Check("pybullet", "fail", "none installed", fix="pip install ...")])[1]
    1
    """
    failed = [check.name for check in checks if check.status == "fail"]
    warned = [check.name for check in checks if check.status == "warn"]
    if failed:
        return (f"verdict: NOT READY: {len(failed)} problem(s) ({', '.join(failed)}); "
                f"do the fix shown, then run `python -m ivrkit doctor` again", 1)
    if warned:
        return (f"verdict: ready, but outside what the kit is tested on ({', '.join(warned)}): "
                f"see the Platforms table of docs/students.md", 0)
    return "verdict: ready: everything the notebooks need works here", 0


def format_report(checks):
    """The report as text: one line per check (and its fix, if any), then the verdict.

    >>> print(format_report([Check("python", "ok", "3.13.0")]))
    ivrkit doctor
      ok    python     3.13.0
    verdict: ready: everything the notebooks need works here
    """
    lines = ["ivrkit doctor"]
    for check in checks:
        lines.append(f"  {_LABELS[check.status]:<5} {check.name:<10} {check.detail}")
        if check.fix:
            lines.append(f"  {'':<5} {'':<10} fix: {check.fix}")
    lines.append(verdict(checks)[0])
    return "\n".join(lines)


def add_arguments(parser):
    """Options of ``python -m ivrkit doctor``: it has none, so that a student need type no more."""


def run(args):
    """Run the checks, print the report, return 1 if something the notebooks need is broken."""
    checks = run_checks()
    print(format_report(checks))
    return verdict(checks)[1]


def _platform_text(system, machine):
    # The OS version only for this machine: it is what decides which wheels pip can use.
    here = system == platform.system()
    if system == "Darwin":
        return f"macOS {platform.mac_ver()[0] if here else ''}".rstrip() + f" {machine}"
    if system == "Linux" and here:
        libc, version = platform.libc_ver()
        return f"Linux {machine}" + (f", {libc} {version}" if libc else "")
    if system == "Windows" and here:
        return f"Windows {platform.release()} {machine} ({platform.version()})"
    return f"{system} {machine}"
