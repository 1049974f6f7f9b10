"""Progress bars for long runs, fitted to where they are shown.

- In a notebook: a widget (tqdm's), redrawn as the run goes.
- In a terminal: a text bar (tqdm's), redrawn in place.
- In a file or a pipe (a CI log, a grader's batch): one line as the run starts and one as it
  ends, never the hundreds of carriage-return frames a bar would write there.

>>> list(progress_bar(range(3), enabled=False, description="ticks"))
[0, 1, 2]
>>> import io
>>> log = io.StringIO()
>>> list(progress_bar(range(3), description="ticks", file=log))
[0, 1, 2]
>>> print(log.getvalue().splitlines()[0])
ticks: 3 ticks
"""

import sys
import time


def progress_bar(iterable, *, enabled=True, description="", unit="tick", file=None):
    """Wrap ``iterable`` in a progress bar, or return it as it is when not ``enabled``.

    Parameters
    ----------
    iterable : iterable
    enabled : bool
        Whether to show progress.
    description : str
        Shown before the bar.
    unit : str
        What one item is called.
    file : file-like, optional
        Where the bar goes; the standard error by default. A live bar in a notebook or when
        ``file`` is a terminal; otherwise (a file, a pipe) a line at the start and one at the
        end of the run.

    Returns
    -------
    iterable
        The same items, in the same order.
    """
    if not enabled:
        return iterable
    stream = sys.stderr if file is None else file
    if file is None and _in_notebook():
        from tqdm.auto import tqdm

        return tqdm(iterable, desc=description, unit=unit, leave=False)
    if _is_terminal(stream):
        from tqdm import tqdm

        return tqdm(iterable, desc=description, unit=unit, leave=False, file=stream)
    return _two_lines(iterable, description, unit, stream)


def _in_notebook():
    """True in a Jupyter kernel (where tqdm.auto draws a widget); IPython is not imported."""
    shell = getattr(sys.modules.get("IPython"), "get_ipython", lambda: None)()
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def _is_terminal(stream):
    try:
        return bool(stream.isatty())
    except (AttributeError, ValueError):  # no isatty, or a closed stream
        return False


def _two_lines(iterable, description, unit, stream):
    """Yield from ``iterable``, writing a line as it starts and one as it ends (or stops)."""
    label = f"{description}: " if description else ""
    try:
        total = len(iterable)
    except TypeError:
        total = None
    counted = "" if total is None else f"{total} "
    print(f"{label}{counted}{unit}{'s' * (total != 1)}", file=stream, flush=True)
    start, done = time.perf_counter(), 0
    try:
        for item in iterable:
            yield item
            done += 1
    finally:
        seconds = time.perf_counter() - start
        rate = f", {done / seconds:.1f} {unit}/s" if seconds > 0 and done else ""
        ended = "" if total is None or done == total else f"stopped after {done} of "
        print(f"{label}{ended}{counted or f'{done} '}{unit}{'s' * ((total or done) != 1)} in "
              f"{seconds:.1f} s{rate}", file=stream, flush=True)
