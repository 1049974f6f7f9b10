"""What an instructor chooses for the sandbox: the mode, the limits, and how a limit is told.

``--sandbox {auto,bubblewrap,none}`` and the limits ``--memory``, ``--processes``, ``--disk``
(:func:`add_arguments`) become a mode and a :class:`Limits`; :func:`limit_message` tells a
student, in plain words, which limit their code hit.
"""

import re
from dataclasses import dataclass

MODES = ("auto", "bubblewrap", "none")
_SIZE = re.compile(r"^\s*(\d+(?:\.\d+)?)\s*([KMGT]?)i?B?\s*$", re.IGNORECASE)


def parse_size(text):
    """Return a size in bytes from ``"3G"``, ``"512M"``, ``"1.5GiB"`` or a number of bytes.

    Raises
    ------
    ValueError
        If ``text`` is not a positive size.

    >>> parse_size("3G"), parse_size("512M"), parse_size("4096")
    (3221225472, 536870912, 4096)
    >>> parse_size("lots")
    Traceback (most recent call last):
    ...
    ValueError: size must be a number of bytes with an optional K, M, G or T suffix, got 'lots'
    """
    match = _SIZE.match(str(text))
    if not match or float(match.group(1)) <= 0:
        raise ValueError(f"size must be a number of bytes with an optional K, M, G or T "
                         f"suffix, got {text!r}")
    return int(float(match.group(1)) * 1024 ** " KMGT".index(match.group(2).upper() or " "))


def format_size(size):
    """Return ``size`` bytes in short binary units.

    >>> format_size(3 * 2**30), format_size(1536 * 2**20), format_size(100)
    ('3 GiB', '1.5 GiB', '100 B')
    """
    for unit, scale in (("TiB", 2**40), ("GiB", 2**30), ("MiB", 2**20), ("KiB", 2**10)):
        if size >= scale:
            return f"{size / scale:.3g} {unit}"
    return f"{size} B"


@dataclass(frozen=True)
class Limits:
    """What one sandboxed kernel may use.

    Attributes
    ----------
    memory : int, bytes
        Address space of each process (``RLIMIT_AS``: an allocation past it raises
        ``MemoryError``), and the memory of the whole sandbox where a control group can be
        made (:mod:`ivrkit.grading.sandbox.cgroups`).
    processes : int
        Processes and threads together (a kernel has about fifteen threads, numpy one per CPU).
    disk : int, bytes
        The largest file the kernel may write (``RLIMIT_FSIZE``); also the size of its ``/tmp``
        and of its ``/dev/shm``.

    >>> Limits(memory=2**30)
    Limits(memory 1 GiB, 256 processes, files 1 GiB)
    >>> Limits(processes=0)
    Traceback (most recent call last):
    ...
    ValueError: processes must be a positive integer, got 0
    """

    memory: int = 3 * 2**30
    processes: int = 256
    disk: int = 2**30

    def __post_init__(self):
        for name in ("memory", "processes", "disk"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, int) or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value!r}")

    def __repr__(self):
        return (f"Limits(memory {format_size(self.memory)}, {self.processes} processes, "
                f"files {format_size(self.disk)})")


def limit_message(ename, evalue, limits=None, part="visible"):
    """Return in a student's words which limit an error hit, or None if it was none of them.

    ``limits`` are the sandbox's (None: the kernel ran unsandboxed, where only memory can
    run out); ``part`` is ``"visible"`` or ``"hidden"``, as for
    :func:`ivrkit.coursework.explain`.

    >>> limit_message("MemoryError", "", Limits())
    'a test ran out of memory (the grader allows 3 GiB); use smaller arrays or fewer copies'
    >>> limit_message("OSError", "[Errno 27] File too large", Limits(), part="hidden")
    'a hidden test wrote a file larger than the 1 GiB allowed'
    >>> limit_message("ValueError", "bad") is None
    True
    """
    where = "a hidden test" if part == "hidden" else "a test"
    if ename.endswith("MemoryError"):  # numpy's is _ArrayMemoryError
        cap = f" (the grader allows {format_size(limits.memory)})" if limits else ""
        return f"{where} ran out of memory{cap}; use smaller arrays or fewer copies"
    if limits is None:
        return None
    if "[Errno 27]" in evalue:  # EFBIG, from RLIMIT_FSIZE
        return f"{where} wrote a file larger than the {format_size(limits.disk)} allowed"
    if "[Errno 11]" in evalue or "can't start new thread" in evalue:  # EAGAIN: out of tasks
        return (f"{where} started more processes or threads than the {limits.processes} "
                f"allowed")
    return None


def add_arguments(parser):
    """Add ``--sandbox``, ``--memory``, ``--processes`` and ``--disk`` to an argparse parser."""
    group = parser.add_argument_group("sandbox", "where each submission's kernel runs")
    group.add_argument("--sandbox", choices=MODES, default="auto",
                       help="bubblewrap: only the submission's folder, Python and the kit in "
                            "view, no network; none: as this user, with all it can reach; "
                            "auto: bubblewrap where it works (default)")
    group.add_argument("--memory", type=parse_size, default=Limits().memory, metavar="SIZE",
                       help="memory per kernel process, e.g. 3G (default: 3G)")
    group.add_argument("--processes", type=int, default=Limits().processes, metavar="N",
                       help="processes and threads per kernel (default: 256)")
    group.add_argument("--disk", type=parse_size, default=Limits().disk, metavar="SIZE",
                       help="largest file a kernel may write, and the size of its /tmp "
                            "(default: 1G)")


def limits_from(args):
    """Return the :class:`Limits` of parsed ``--memory``, ``--processes`` and ``--disk``."""
    return Limits(memory=args.memory, processes=args.processes, disk=args.disk)
