"""Progress bars for long runs: a widget in a notebook, a text bar in a terminal (tqdm).

>>> list(progress_bar(range(3), enabled=False, description="ticks"))
[0, 1, 2]
"""


def progress_bar(iterable, *, enabled=True, description="", unit="tick"):
    """Wrap ``iterable`` in a tqdm progress bar, or return it as it is when not ``enabled``.

    Parameters
    ----------
    iterable : iterable
    enabled : bool
        Whether to show the bar.
    description : str
        Shown before the bar.
    unit : str
        What one item is called.

    Returns
    -------
    iterable
        The same items, in the same order.
    """
    if not enabled:
        return iterable
    from tqdm.auto import tqdm

    return tqdm(iterable, desc=description, unit=unit, leave=False)
