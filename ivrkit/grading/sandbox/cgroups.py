"""Control groups for a sandboxed kernel: a cap on its tasks and its memory, all processes together.

Resource limits (``setrlimit``) count per process, and a root grader's processes are not held
by ``RLIMIT_NPROC`` at all; a control group counts the whole sandbox. :func:`limited` makes one
where the grader may: cgroup v1 (a ``pids`` and a ``memory`` hierarchy under
``/sys/fs/cgroup``, a group beside the grader's own) or cgroup v2 (``/sys/fs/cgroup`` itself, a
group under ``ivrkit-grading`` at its top, for a root grader). The kernel's launcher joins it
before bwrap starts (:meth:`Group.joining`), so everything the kernel starts is inside. Where
neither can be made (not root, a read-only ``/sys/fs/cgroup``), :func:`limited` yields None and
the sandbox keeps its resource limits only.
"""

import os
import secrets
import signal
import sys
import time
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

MOUNT = Path("/sys/fs/cgroup")
# Join the groups named before '--' (write our pid to their cgroup.procs), then exec the rest.
_JOIN = (
    "import os, sys\n"
    "args = sys.argv[1:]\n"
    "end = args.index('--')\n"
    "for procs in args[:end]:\n"
    "    with open(procs, 'w') as stream:\n"
    "        stream.write(str(os.getpid()))\n"
    "os.execv(args[end + 1], args[end + 1:])\n")


@dataclass(frozen=True)
class Group:
    """A control group made for one sandbox: its folders (one per v1 hierarchy, or one v2)."""

    folders: tuple
    version: int

    def joining(self, command):
        """Return ``command`` run by a launcher that first joins this group."""
        procs = [str(Path(folder) / "cgroup.procs") for folder in self.folders]
        return [sys.executable, "-I", "-S", "-c", _JOIN, *procs, "--", *command]

    def __repr__(self):
        return f"Group(v{self.version}, {', '.join(str(f) for f in self.folders)})"


def _own_paths():
    """``{controller: path}`` of the grader's own groups, from /proc/self/cgroup (v2: key '')."""
    paths = {}
    for line in Path("/proc/self/cgroup").read_text().splitlines():
        _, controllers, path = line.split(":", 2)
        for controller in controllers.split(","):
            paths[controller] = path
    return paths


def _write(path, text):
    with open(path, "w") as stream:
        stream.write(text)


def _make_v1(name, memory, tasks):
    own = _own_paths()
    folders = []
    for controller, limit_file, value in (("pids", "pids.max", tasks),
                                          ("memory", "memory.limit_in_bytes", memory)):
        base = MOUNT / controller
        if controller not in own or not (base / "cgroup.procs").exists():
            continue
        folder = base / own[controller].lstrip("/") / name
        try:
            folder.mkdir()
        except OSError:
            continue
        try:
            _write(folder / limit_file, str(value))
            if controller == "memory" and (folder / "memory.memsw.limit_in_bytes").exists():
                _write(folder / "memory.memsw.limit_in_bytes", str(value))  # no swapping out
        except OSError:
            _remove(folder)
            continue
        folders.append(folder)
    return Group(tuple(folders), 1) if folders else None


def _make_v2(name, memory, tasks):
    parent = MOUNT / "ivrkit-grading"
    try:
        wanted = {"pids", "memory"} & set((MOUNT / "cgroup.controllers").read_text().split())
        if not wanted:
            return None
        enable = " ".join(f"+{controller}" for controller in sorted(wanted))
        _write(MOUNT / "cgroup.subtree_control", enable)
        parent.mkdir(exist_ok=True)
        _write(parent / "cgroup.subtree_control", enable)
        folder = parent / name
        folder.mkdir()
    except OSError:
        return None
    try:
        if "pids" in wanted:
            _write(folder / "pids.max", str(tasks))
        if "memory" in wanted:
            _write(folder / "memory.max", str(memory))
            if (folder / "memory.swap.max").exists():
                _write(folder / "memory.swap.max", "0")
    except OSError:
        _remove(folder)
        return None
    return Group((folder,), 2)


def make(memory, tasks):
    """Make a control group capping ``tasks`` and ``memory`` bytes; return it, or None.

    >>> group = make(2**30, 64)
    >>> group is None or all(Path(folder).is_dir() for folder in group.folders)
    True
    >>> remove(group)
    """
    if not sys.platform.startswith("linux") or not MOUNT.is_dir():
        return None
    name = f"ivrkit-{secrets.token_hex(6)}"
    try:
        if (MOUNT / "cgroup.controllers").exists():
            return _make_v2(name, memory, tasks)
        return _make_v1(name, memory, tasks)
    except OSError:
        return None


def _remove(folder, wait=3.0):
    """Remove an emptied group, killing what is left in it (the kernel is gone by now)."""
    deadline = time.monotonic() + wait
    while True:
        try:
            folder.rmdir()
            return
        except FileNotFoundError:
            return
        except OSError:
            if time.monotonic() > deadline:
                return  # left for the system: an empty group costs nothing
        try:
            for pid in (folder / "cgroup.procs").read_text().split():
                os.kill(int(pid), signal.SIGKILL)
        except (OSError, ValueError):
            pass
        time.sleep(0.05)


def remove(group):
    """Remove a group made by :func:`make` (None is fine)."""
    for folder in (group.folders if group else ()):
        _remove(Path(folder))


@contextmanager
def limited(*, memory, tasks):
    """Yield a :class:`Group` capping tasks and memory for as long as it is needed, or None."""
    group = make(memory, tasks)
    try:
        yield group
    finally:
        remove(group)


def available():
    """Return what a sandbox's group can cap here (``"cgroup v1: pids, memory"``), or ``""``.

    >>> isinstance(available(), str)
    True
    """
    group = make(2**30, 64)
    if group is None:
        return ""
    try:
        if group.version == 2:
            controls = (Path(group.folders[0]) / "cgroup.controllers").read_text().split()
        else:
            controls = [Path(folder).parts[len(MOUNT.parts)] for folder in group.folders]
        return f"cgroup v{group.version}: {', '.join(sorted(controls))}"
    finally:
        remove(group)
