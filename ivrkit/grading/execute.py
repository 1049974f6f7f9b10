"""Grading, step two: run a grading notebook's steps in a fresh kernel.

:func:`execute` runs the steps of a :class:`ivrkit.grading.plan.Plan` with nbclient, keeping only
error outputs and the guard's verdicts (a submission that prints megabytes costs no memory
here). A step that outlives its timeout is interrupted, and its kernel killed if the interrupt
does not stop it; when the kernel dies (``os._exit``, a crash, a kill) a new one replays the
steps before, except tests and the step that killed it, and the run goes on after that step.
Once one part of a test fails, its other parts are skipped. With a
:class:`ivrkit.grading.sandbox.Sandbox`, every kernel of the run starts in it.
"""

import asyncio
import os
import subprocess
from dataclasses import dataclass, field
from pathlib import Path

VERDICT_MIME = "application/vnd.ivrkit.verdict+json"
MAX_MESSAGE = 2000


@dataclass
class Outcome:
    """What one step did: status ``"ok"``, ``"error"``, ``"timeout"``, ``"dead"`` or ``"not run"``."""

    status: str = "not run"
    ename: str = ""
    evalue: str = ""
    nonces: list = field(default_factory=list)
    notes: list = field(default_factory=list)

    def completed(self, nonce):
        """True if the step ran to its end: no error and its verdict published."""
        return self.status == "ok" and not self.ename and nonce in self.nonces


# --- executing ------------------------------------------------------------------------------

def _client_class():
    from nbclient import NotebookClient

    class FilteringClient(NotebookClient):
        """Keeps error outputs and the guard's verdicts; drops everything else unread.

        ``kernel_manager`` (a function, or None for nbclient's own) makes the kernel manager:
        the sandbox's, when the kernel runs in one.
        """

        kernel_manager = None

        def create_kernel_manager(self):
            if self.kernel_manager is None:
                return super().create_kernel_manager()
            self.km = self.kernel_manager()
            return self.km

        def output(self, outs, msg, display_id, cell_index):
            kind, content = msg["msg_type"], msg["content"]
            if kind == "error":
                outs.append({"output_type": "error",
                             "ename": str(content.get("ename", ""))[:MAX_MESSAGE],
                             "evalue": str(content.get("evalue", ""))[:MAX_MESSAGE]})
            elif kind in ("display_data", "execute_result"):
                verdict = content.get("data", {}).get(VERDICT_MIME)
                if isinstance(verdict, dict):
                    outs.append({"output_type": "verdict", "verdict": verdict})
            return None

    return FilteringClient


def _outcome(cell, reply):
    outcome = Outcome(status="ok")
    for output in cell.get("outputs", []):
        if output["output_type"] == "error" and not outcome.ename:
            outcome.ename, outcome.evalue = output["ename"], output["evalue"]
        elif output["output_type"] == "verdict":
            outcome.nonces.append(str(output["verdict"].get("nonce")))
            outcome.notes = [str(note) for note in output["verdict"].get("notes", [])]
    content = (reply or {}).get("content", {})
    if reply is not None and content.get("status") != "ok":
        outcome.status = "error"
        if not outcome.ename:
            outcome.ename = str(content.get("ename") or "Error")[:MAX_MESSAGE]
            outcome.evalue = str(content.get("evalue") or "")[:MAX_MESSAGE]
    return outcome


async def _responsive(client, grace):
    """Interrupt the kernel; True if it then answers a probe within ``grace`` seconds."""
    from queue import Empty

    from nbclient.util import ensure_async

    try:
        await ensure_async(client.km.interrupt_kernel())
        msg_id = client.kc.execute("pass", store_history=False)
        deadline = asyncio.get_running_loop().time() + grace
        while True:
            left = deadline - asyncio.get_running_loop().time()
            if left <= 0:
                return False
            msg = await ensure_async(client.kc.shell_channel.get_msg(timeout=left))
            if msg["parent_header"].get("msg_id") == msg_id:
                return True
    except (Empty, RuntimeError, asyncio.TimeoutError):
        return False


async def _execute(steps, cwd, timeout, kernel_name, max_restarts, grace, sandbox):
    env = dict(os.environ, MPLBACKEND="Agg", PYDEVD_DISABLE_FILE_VALIDATION="1")
    with sandbox.kernels(cwd, kernel_name, env) as kernels:
        return await _run_steps(steps, cwd, timeout, kernel_name, max_restarts, grace, kernels)


async def _run_steps(steps, cwd, timeout, kernel_name, max_restarts, grace, kernels):
    import nbformat
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    outcomes = [Outcome() for _ in steps]
    skip, failed, start, restarts = set(), set(), 0, 0
    while start < len(steps) and restarts <= max_restarts:
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s.source) for s in steps])
        replies = {}
        client = _client_class()(
            nb, timeout=timeout, kernel_name=kernel_name, allow_errors=True,
            interrupt_on_timeout=False, shutdown_kernel="immediate", record_timing=False,
            store_widget_state=False, iopub_timeout=10, startup_timeout=120,
            on_cell_executed=lambda cell, cell_index, execute_reply: replies.__setitem__(
                cell_index, execute_reply))
        client.kernel_manager = kernels.manager
        resume = None
        # The kernel's own stdout and stderr (not the cells' outputs) go nowhere: a student
        # writing to file descriptors 1 and 2 must not flood the grader's terminal.
        async with client.async_setup_kernel(cwd=str(cwd), env=kernels.env,
                                             stdout=subprocess.DEVNULL,
                                             stderr=subprocess.DEVNULL):
            replay = [i for i in range(start) if i not in skip
                      and steps[i].kind in ("guard", "instructor", "student", "reset", "accept")]
            for index in replay + list(range(start, len(steps))):
                fresh = index >= start
                if fresh and steps[index].kind == "test" and steps[index].test in failed:
                    continue  # the test has failed already; its other parts cannot save it
                try:
                    cell = await client.async_execute_cell(nb.cells[index], index)
                except (DeadKernelError, CellTimeoutError) as error:
                    timed_out = isinstance(error, CellTimeoutError)
                    if fresh:
                        outcomes[index] = Outcome("timeout" if timed_out else "dead")
                        failed.add(steps[index].test)
                    if timed_out and await _responsive(client, grace):
                        continue
                    skip.add(index)
                    resume = max(index + 1, start)
                    break
                if fresh:
                    outcomes[index] = _outcome(cell, replies.get(index))
                    if steps[index].kind == "test" and not outcomes[index].completed(
                            steps[index].nonce):
                        failed.add(steps[index].test)
        if resume is None:
            break
        start, restarts = resume, restarts + 1
    return outcomes


def execute(plan, cwd, *, timeout=300, kernel_name="python3", max_restarts=3, grace=None,
            sandbox=None):
    """Run a plan's steps in a fresh kernel in folder ``cwd``; return one :class:`Outcome` a step.

    Parameters
    ----------
    plan : ivrkit.grading.plan.Plan
    cwd : str or pathlib.Path
        The kernel's working folder.
    timeout : float, seconds
        How long one step may run before it is stopped.
    kernel_name : str
        The Jupyter kernel to start.
    max_restarts : int
        How many times a dead or stuck kernel is replaced before the remaining steps are given
        up ("not run").
    grace : float, seconds, optional
        How long an interrupted step has to stop before its kernel is killed; by default
        half the timeout, at most 5 s.
    sandbox : ivrkit.grading.sandbox.Sandbox, optional
        Where the kernel runs; by default as this user, unsandboxed.

    Raises
    ------
    ivrkit.grading.sandbox.SandboxError
        If the sandbox asked for cannot be made.

    >>> from ivrkit.grading.plan import Plan
    >>> execute(Plan((), ()), ".")
    []
    """
    if not plan.steps:
        return []
    from ivrkit.grading.sandbox import Sandbox

    grace = min(5.0, timeout / 2) if grace is None else grace
    return asyncio.run(_execute(plan.steps, Path(cwd), timeout, kernel_name, max_restarts, grace,
                                sandbox or Sandbox()))
