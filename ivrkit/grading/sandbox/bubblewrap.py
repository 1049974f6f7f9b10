"""The sandbox's walls: a kernel started inside bubblewrap (``bwrap``), seeing only what it needs.

:meth:`Sandbox.kernels` writes a kernel spec whose argv runs the kernel under bwrap and gives
nbclient a kernel manager that talks to it over Unix sockets; :meth:`Sandbox.bwrap_argv` is
the file system the kernel sees. What is in view and what is not is told in
:mod:`ivrkit.grading.sandbox`.
"""

import functools
import itertools
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

from ivrkit.grading.sandbox import cgroups
from ivrkit.grading.sandbox.options import MODES, Limits, format_size

#: Environment variables the kernel gets from the grader; all others are cleared.
PASSED_ON = ("LANG", "LC_ALL", "TZ", "MPLBACKEND", "PYDEVD_DISABLE_FILE_VALIDATION",
             "OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "PYTHONHASHSEED",
             "IVRKIT_PARALLEL_RENDER")
_TOPS = ("bin", "sbin", "lib", "lib32", "lib64", "libx32")  # beside /usr, or links into it
_ETC = ("ld.so.cache", "ld.so.conf", "ld.so.conf.d", "localtime")
_SPEC = "ivrkit-sandbox"
# Set inside the sandbox, then exec the kernel: the limits apply to it and all it starts.
_SET_LIMITS = (
    "import os, resource, sys\n"
    "args = sys.argv[1:]\n"
    "end = args.index('--')\n"
    "for item in args[:end]:\n"
    "    name, value = item.split('=')\n"
    "    resource.setrlimit(getattr(resource, 'RLIMIT_' + name), (int(value), int(value)))\n"
    "os.execv(args[end + 1], args[end + 1:])\n")
# What the kernel's Python needs to run: asked of that Python itself.
_ASK_PYTHON = (
    "import importlib.util, json, sys\n"
    "kit = importlib.util.find_spec('ivrkit')\n"
    "editable = [path for finder in sys.meta_path for path in getattr(\n"
    "    sys.modules.get(getattr(finder, '__module__', '')), 'MAPPING', {}).values()]\n"
    "print(json.dumps({'prefixes': sorted({sys.prefix, sys.exec_prefix, sys.base_prefix,\n"
    "                                      sys.base_exec_prefix}),\n"
    "                  'path': sys.path, 'editable': editable,\n"
    "                  'kit': list(kit.submodule_search_locations or []) if kit else []}))\n")


class SandboxError(RuntimeError):
    """The sandbox cannot be made as asked (no bwrap, or a bind would show a hidden folder)."""


# --- is bubblewrap here? -------------------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def bubblewrap_version():
    """Return bwrap's version as a tuple, or raise :class:`SandboxError` saying why it won't run.

    bwrap must be on ``PATH`` and able to make its namespaces here (a container may forbid them).
    """
    if not sys.platform.startswith("linux"):
        raise SandboxError(f"bubblewrap runs on Linux only, not on {sys.platform}")
    bwrap = shutil.which("bwrap")
    if bwrap is None:
        raise SandboxError("bwrap is not installed (Debian/Ubuntu: apt-get install bubblewrap)")
    try:
        version = subprocess.run([bwrap, "--version"], capture_output=True, text=True,
                                 timeout=30).stdout
        # With the /proc and /dev the kernel gets: a container may allow the namespaces but
        # not a /proc of their own (Docker's masked /proc), and the kernel would die at start.
        probe = subprocess.run([bwrap, "--unshare-all", "--ro-bind", "/", "/", "--proc", "/proc",
                                "--dev", "/dev", "--", "true"],
                               capture_output=True, text=True, timeout=30)
    except (OSError, subprocess.TimeoutExpired) as error:
        raise SandboxError(f"bwrap did not run ({error})") from None
    if probe.returncode != 0:
        raise SandboxError(f"bwrap cannot make namespaces here: {probe.stderr.strip()}")
    return tuple(int(part) for part in re.findall(r"\d+", version)[:3]) or (0,)


def choose_sandbox(mode="auto"):
    """Return ``(kind, why)``: ``"bubblewrap"`` or ``"none"``, and why there is none.

    Raises
    ------
    ValueError
        If ``mode`` is not one of :data:`MODES`.
    SandboxError
        If ``mode="bubblewrap"`` and bubblewrap cannot run here.

    >>> choose_sandbox("none")
    ('none', 'no sandbox was asked for (--sandbox none)')
    >>> choose_sandbox("jail")
    Traceback (most recent call last):
    ...
    ValueError: sandbox must be one of ('auto', 'bubblewrap', 'none'), got 'jail'
    """
    if mode not in MODES:
        raise ValueError(f"sandbox must be one of {MODES!r}, got {mode!r}")
    if mode == "none":
        return "none", "no sandbox was asked for (--sandbox none)"
    try:
        bubblewrap_version()
    except SandboxError as error:
        if mode == "bubblewrap":
            raise
        return "none", str(error)
    return "bubblewrap", ""


# --- what the kernel may see ---------------------------------------------------------------

@functools.lru_cache(maxsize=None)
def _python_needs(executable, pythonpath):
    # pythonpath (the grader's PYTHONPATH, which the asked Python inherits) is the cache key.
    try:
        result = subprocess.run([executable, "-c", _ASK_PYTHON], capture_output=True, text=True,
                                timeout=120, cwd="/")
        return json.loads(result.stdout)
    except (OSError, ValueError, subprocess.TimeoutExpired) as error:
        raise SandboxError(f"the kernel's interpreter {executable!r} is not a Python the "
                           f"sandbox can run ({error})") from None


def _outermost(paths):
    kept = []
    for path in sorted(set(paths), key=lambda p: (len(p.parts), str(p))):
        if not any(path.is_relative_to(outer) for outer in kept):
            kept.append(path)
    return sorted(kept)


def python_folders(executable):
    """Return ``(folders, extra_path)``: what a Python needs, and its sys.path outside them.

    The folders are its prefixes, its sys.path entries, editable installs' folders and the
    kit's package folder; ``extra_path`` is what ``PYTHONPATH`` must hold in the sandbox.

    >>> folders, extra = python_folders(sys.executable)
    >>> Path(sys.prefix).resolve() in [folder.resolve() for folder in folders]
    True
    """
    needs = _python_needs(executable, os.environ.get("PYTHONPATH", ""))
    prefixes = [Path(p) for p in needs["prefixes"]]
    entries = [Path(p) for p in needs["path"] if p and os.path.isabs(p) and os.path.exists(p)]
    extra = [str(p) for p in entries if not any(p.is_relative_to(q) for q in prefixes)]
    found = prefixes + entries + [Path(p) for p in needs["editable"] + needs["kit"]]
    folders = [path for path in found if path.exists()]
    folders += [path.resolve() for path in folders]
    return _outermost(folders), extra


def check_hidden(binds, hidden):
    """Raise :class:`SandboxError` if binding ``binds`` would show one of the ``hidden`` paths.

    >>> check_hidden([Path("/opt/python")], [Path("/home/me/solutions")])
    >>> check_hidden([Path("/home/me")], [Path("/home/me/solutions")])
    Traceback (most recent call last):
    ...
    ivrkit.grading.sandbox.bubblewrap.SandboxError: cannot sandbox the kernel: it needs /home/me, which holds /home/me/solutions (the grader's solutions, home or working folder)
    """
    for bind in binds:
        for secret in hidden:
            if Path(secret).is_relative_to(bind):
                raise SandboxError(f"cannot sandbox the kernel: it needs {bind}, which holds "
                                   f"{secret} (the grader's solutions, home or working folder)")


def hidden_paths(*paths):
    """Return the folders no bind may contain: ``paths``, the home and working folders, and the
    kit's source checkout (the repository) when the kit is installed from one.

    >>> Path.home().resolve() in hidden_paths()
    True
    """
    checkout = Path(__file__).resolve().parents[3]  # above ivrkit/grading/sandbox/
    repository = [checkout] if ((checkout / "pyproject.toml").exists()
                                or (checkout / ".git").exists()) else []
    found = [Path(p) for p in paths] + [Path.home(), Path.cwd()] + repository
    return tuple(dict.fromkeys(path.resolve() for path in found))


# --- the sandbox ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Sandbox:
    """How one submission's kernel is run: ``kind`` ``"bubblewrap"`` or ``"none"``.

    ``hidden`` lists folders that no bind may contain (see :func:`hidden_paths`).

    >>> with Sandbox("none").kernels(".", "python3", {"HOME": "/home/me"}) as kernels:
    ...     kernels
    Kernels(manager=None, env={'HOME': '/home/me'})
    """

    kind: str = "none"
    limits: Limits = field(default_factory=Limits)
    hidden: tuple = ()

    def __post_init__(self):
        if self.kind not in ("bubblewrap", "none"):
            raise ValueError(f"kind must be 'bubblewrap' or 'none', got {self.kind!r}")

    @contextmanager
    def kernels(self, cwd, kernel_name, env):
        """Yield the :class:`Kernels` that start kernels of ``kernel_name`` in ``cwd``.

        ``env`` is the environment the kernel would get unsandboxed; in the sandbox, only
        :data:`PASSED_ON` of it reaches the kernel, and the launcher (bwrap, whose ``/proc``
        entry the kernel can read) gets no more than the kernel. Each kernel started gets a
        fresh connection file; all share the sandbox's folder and control group, which are
        removed at the end. For ``kind="none"``, nbclient's own kernel manager is used.
        """
        if self.kind == "none":
            yield Kernels(None, dict(env))
            return
        root = Path(tempfile.mkdtemp(prefix="ivrkit-sandbox-")).resolve()
        try:
            with cgroups.limited(memory=self.limits.memory, tasks=self.limits.processes) as group:
                spec_dir = root / "kernels" / _SPEC
                spec_dir.mkdir(parents=True)
                spec, variables = self.kernel_spec(Path(cwd).resolve(), root, kernel_name, env,
                                                   group)
                (spec_dir / "kernel.json").write_text(json.dumps(spec, indent=1))
                yield Kernels(functools.partial(_kernel_manager, root, itertools.count(1)),
                              variables)
        finally:
            shutil.rmtree(root, ignore_errors=True)

    def kernel_spec(self, cwd, root, kernel_name, env, group=None):
        """Return the kernel spec (``kernel.json``) whose argv starts the kernel in bwrap, and
        the environment variables the kernel gets."""
        from jupyter_client.kernelspec import KernelSpecManager

        spec = KernelSpecManager().get_kernel_spec(kernel_name)
        argv = list(spec.argv)
        if argv and argv[0] in ("python", "python3", f"python3.{sys.version_info[1]}"):
            argv[0] = sys.executable
        executable = shutil.which(argv[0]) if argv else None
        if executable is None:
            raise SandboxError(f"kernel {kernel_name!r} has no runnable argv: {spec.argv!r}")
        argv[0] = os.path.abspath(executable)
        folders, extra = python_folders(argv[0])
        (root / "home").mkdir(exist_ok=True)
        (root / "ipc").mkdir(exist_ok=True)
        _seed_caches(root / "home")
        variables = {name: env[name] for name in PASSED_ON if name in env}
        variables.update(spec.env or {})
        variables.update(HOME=str(root / "home"), TMPDIR="/tmp",
                         PATH=f"{Path(argv[0]).parent}:/usr/local/bin:/usr/bin:/bin")
        if extra:
            variables["PYTHONPATH"] = os.pathsep.join(extra)
        variables.setdefault("LANG", "C.UTF-8")
        inner = [argv[0], "-I", "-S", "-c", _SET_LIMITS, f"AS={self.limits.memory}",
                 f"NPROC={self.limits.processes}", f"FSIZE={self.limits.disk}", "CORE=0", "--",
                 *argv]
        command = self.bwrap_argv(cwd, root, folders, variables) + ["--", *inner]
        if group is not None:
            command = group.joining(command)
        return {"argv": command, "display_name": f"{spec.display_name} (sandboxed)",
                "language": spec.language, "interrupt_mode": "message",
                "metadata": {"debugger": False}}, variables

    def bwrap_argv(self, cwd, root, folders, variables):
        """Return bwrap's options: namespaces, the file system the kernel sees, its variables.

        Raises
        ------
        SandboxError
            If a folder to bind holds one of :attr:`hidden`.
        """
        version = bubblewrap_version()
        modern = version >= (0, 8)  # --size and --disable-userns came with bubblewrap 0.8
        tops = [Path(f"/{name}") for name in _TOPS]
        system = [Path("/usr")] + [top for top in tops if top.is_dir() and not top.is_symlink()]
        binds = [path for path in _outermost(folders)
                 if not any(path.is_relative_to(outer) for outer in system)]
        check_hidden(system + binds + [cwd, root], self.hidden)
        size = ["--size", str(self.limits.disk)] if modern else []
        args = [shutil.which("bwrap"), "--unshare-all", "--unshare-user",
                *(["--disable-userns"] if modern else []), "--cap-drop", "ALL",
                "--die-with-parent", "--new-session", "--hostname", "grading"]
        for path in system:
            args += ["--ro-bind", str(path), str(path)]
        for top in tops:  # merged /usr: /bin -> usr/bin, ...
            if top.is_symlink():
                args += ["--symlink", os.readlink(top), str(top)]
        for name in _ETC:
            args += ["--ro-bind-try", f"/etc/{name}", f"/etc/{name}"]
        args += ["--proc", "/proc", "--dev", "/dev", *size, "--tmpfs", "/dev/shm",
                 "--remount-ro", "/dev", *size, "--tmpfs", "/tmp"]
        for path in binds:
            args += ["--ro-bind", str(path), str(path)]
        args += ["--bind", str(root), str(root), "--bind", str(cwd), str(cwd),
                 "--remount-ro", "/", "--chdir", str(cwd), "--clearenv"]
        for name, value in sorted(variables.items()):
            args += ["--setenv", name, str(value)]
        return args


@dataclass(frozen=True)
class Kernels:
    """How to start a run's kernels: ``manager()`` makes a kernel manager (None: nbclient's
    own), and ``env`` is the environment to launch them with."""

    manager: object
    env: dict


def _kernel_manager(root, numbers):
    """A kernel manager for the sandbox's kernel spec, talking over Unix sockets in ``root``."""
    from jupyter_client.kernelspec import KernelSpecManager
    from jupyter_client.manager import AsyncKernelManager

    number = next(numbers)
    socket_base = root / "ipc" / f"k{number}"
    if len(str(socket_base)) > 90:  # a Unix socket's path has at most 107 bytes
        raise SandboxError(f"the sandbox's folder {root} is too long a path for its sockets; "
                           f"set TMPDIR to a shorter folder")
    specs = KernelSpecManager(kernel_dirs=[str(root / "kernels")])
    return AsyncKernelManager(kernel_name=_SPEC, kernel_spec_manager=specs, transport="ipc",
                              ip=str(socket_base),
                              connection_file=str(root / "ipc" / f"kernel-{number}.json"))


def _seed_caches(home):
    """Give the kernel's fresh HOME the grader's matplotlib font list (saves ~1 s a kernel)."""
    cache = Path(os.environ.get("MPLCONFIGDIR") or
                 Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "matplotlib")
    fonts = sorted(cache.glob("fontlist-v*.json")) if cache.is_dir() else []
    if fonts:
        target = home / ".cache" / "matplotlib"
        target.mkdir(parents=True, exist_ok=True)
        shutil.copy(fonts[-1], target / fonts[-1].name)


def describe(kind, limits, why=""):
    """Return one line for the instructor: where the kernels ran and what they could reach.

    >>> print(describe("none", Limits(), "bwrap is not installed"))
    NO SANDBOX (bwrap is not installed): each kernel runs as this user, with every file this user can read (the solutions, the other submissions), the network and all the memory in reach
    """
    if kind == "none":
        return (f"NO SANDBOX ({why}): each kernel runs as this user, with every file this user "
                f"can read (the solutions, the other submissions), the network and all the "
                f"memory in reach")
    total = cgroups.available()
    processes = (f"{limits.processes} processes and threads" if "pids" in total
                 or os.geteuid() != 0 else "processes not limited (root, and no control group)")
    return (f"sandbox: bubblewrap (only the submission's folder, Python and the kit in view, "
            f"no network); memory {format_size(limits.memory)} per process"
            f"{' and in all (' + total + ')' if total else ''}; {processes}; files and /tmp "
            f"{format_size(limits.disk)}")
