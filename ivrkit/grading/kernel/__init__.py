"""What runs inside a grading kernel: the guard that undoes a submission's tampering.

These modules are not imported by the grader: :mod:`ivrkit.grading.plan` sends their text into
each grading kernel (:func:`source`), where they run in a namespace of their own. So they may
import only the standard library (a test checks it), and each other only for their doctests.
"""

from pathlib import Path

#: The kernel's modules, in the order their texts are run.
MODULES = ("calls", "hooks", "guard")


def source(name):
    """Return the text of one of the kernel's modules (:data:`MODULES`).

    >>> "class Guard" in source("guard")
    True
    """
    if name not in MODULES:
        raise ValueError(f"name must be one of {MODULES!r}, got {name!r}")
    return (Path(__file__).parent / f"{name}.py").read_text(encoding="utf-8")
