"""The benchmark: ``python -m ivrkit bench`` measures accuracy and speed on this machine.

- :mod:`ivrkit.bench.cli` — the command and :func:`measure`, which runs the sections;
- :mod:`ivrkit.bench.accuracy` — vision, the FK table and control, against ground truth;
- :mod:`ivrkit.bench.speed` — renders, the vision tick and the notebooks' run times;
- :mod:`ivrkit.bench.results` — rows and sections, and their Markdown and JSON forms.

This package lists their public names.
"""

from ivrkit.bench.cli import SECTIONS, measure, plot
from ivrkit.bench.results import BenchResult, Row, Section, to_json, to_markdown

__all__ = ["SECTIONS", "BenchResult", "Row", "Section", "measure", "plot", "to_json",
           "to_markdown"]
