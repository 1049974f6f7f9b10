"""The grading kernel's sandbox: each submission's kernel in bubblewrap (Linux), with limits.

Without a sandbox the grading kernel runs as the instructor: a solution cell can read the
solution notebooks, the other submissions, the home folder and the network, and allocate all
the memory there is. With ``sandbox="bubblewrap"`` (``bwrap``, Debian's ``bubblewrap``) the
kernel starts in namespaces of its own (mount, PID, network, IPC, UTS, user), where it sees:

- read-only: ``/usr`` (system libraries and tools) and a few files of ``/etc`` that the dynamic
  linker reads; the kernel's Python (its prefixes, the folders on its ``sys.path``, the folders
  of editable installs) and the kit's package folder;
- writable: the temporary copy of the submission's folder (its working folder) and the
  sandbox's own folder (the kernel's connection file and sockets, and ``HOME``);
- a ``/tmp`` and a ``/dev/shm`` of their own, of limited size; a ``/proc`` that shows only the
  kernel's processes; a minimal ``/dev``;
- nothing else: no solutions, no home folder, no grader's working folder or repository, no other
  submission; no capabilities; a network namespace with only its own loopback, so nothing on
  the machine or beyond is reachable. The kernel talks to the grader through Unix sockets
  (ZeroMQ ``ipc``) in the sandbox's folder. The environment is cleared but for a few
  variables (:data:`PASSED_ON`).

Limits (:class:`Limits`, set in :mod:`~ivrkit.grading.sandbox.options`): the memory of each
process (``RLIMIT_AS``: an allocation past it raises ``MemoryError``), processes and threads
(``RLIMIT_NPROC``, which bwrap's user namespace makes count the sandbox's tasks only; it does
not hold root), the size of every file written (``RLIMIT_FSIZE``) and of ``/tmp`` and
``/dev/shm``. Where the grader may make a control group (root; cgroup v1, or v2 at the top of
``/sys/fs/cgroup``: :mod:`~ivrkit.grading.sandbox.cgroups`), the tasks and the memory of the
whole sandbox are capped there too. What the kernel prints is never kept
(:mod:`ivrkit.grading.execute` keeps errors and verdicts only).

A bind that would bring a hidden folder into view (a prefix that holds the solutions, say) is
refused with :class:`SandboxError` rather than made.

Modules: :mod:`~ivrkit.grading.sandbox.options` (the mode, the limits, their messages),
:mod:`~ivrkit.grading.sandbox.bubblewrap` (the walls: bwrap's argv and the kernel manager),
:mod:`~ivrkit.grading.sandbox.cgroups` (the caps on the sandbox as a whole).
"""

from ivrkit.grading.sandbox.bubblewrap import (PASSED_ON, Sandbox, SandboxError, check_hidden,
                                               choose_sandbox, describe, hidden_paths,
                                               python_folders)
from ivrkit.grading.sandbox.options import (MODES, Limits, add_arguments, format_size,
                                            limit_message, limits_from, parse_size)

__all__ = ["MODES", "PASSED_ON", "Limits", "Sandbox", "SandboxError", "add_arguments",
           "check_hidden", "choose_sandbox", "describe", "format_size", "hidden_paths",
           "limit_message", "limits_from", "parse_size", "python_folders"]