"""The benchmark: ``python -m ivrkit bench`` measures accuracy and speed on this machine.

- :mod:`ivrkit.bench.cli` — the command and :func:`measure`, which runs the sections;
- :mod:`ivrkit.bench.accuracy` — vision, the FK table and control, against ground truth;
- :mod:`ivrkit.bench.worlds` — vision and control across per-student worlds;
- :mod:`ivrkit.bench.speed` — renders, the vision tick and the notebooks' run times;
- :mod:`ivrkit.bench.results` — rows and sections, and their Markdown and JSON forms;
- :mod:`ivrkit.bench.readme` — ``docs/benchmarks.md``'s headline table and the README's line,
  written from a run.

This package lists their public names.
"""

from ivrkit.bench.cli import SECTIONS, measure, plot
from ivrkit.bench.readme import (HEADLINES, SUMMARY, Headline, blocks, find_block, readme_table,
                                 summary_line, update_page, update_readme, write_readme)
from ivrkit.bench.results import BenchResult, Row, Section, from_json, to_json, to_markdown

__all__ = ["HEADLINES", "SECTIONS", "SUMMARY", "BenchResult", "Headline", "Row", "Section",
           "blocks", "find_block", "from_json", "measure", "plot", "readme_table", "summary_line",
           "to_json", "to_markdown", "update_page", "update_readme", "write_readme"]
