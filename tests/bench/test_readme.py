"""The benchmark table of ``docs/benchmarks.md``, the README's line, ``docs/bench.md`` and
``docs/bench.json`` are one run.

Each is parsed on its own and compared row by row, so a number typed by hand, or a table left
from an older run, fails here. Regenerate all three from one run (see docs/benchmarks.md)::

    python -m ivrkit bench --plot docs/bench.png --save docs/bench.json \\
        --page docs/benchmarks.md --page README.md > docs/bench.md
"""

import re
from pathlib import Path

import pytest

from ivrkit import bench
from ivrkit.bench import readme
from ivrkit.bench.results import BenchResult, Row, Section

ROOT = Path(__file__).resolve().parents[2]
PAGE = ROOT / "docs" / "benchmarks.md"
README = ROOT / "README.md"
BENCH_MD = ROOT / "docs" / "bench.md"
BENCH_JSON = ROOT / "docs" / "bench.json"
REGENERATE = ("regenerate with: python -m ivrkit bench --from docs/bench.json "
              "--page docs/benchmarks.md --page README.md > docs/bench.md")


def _table_rows(lines):
    """The cells of each Markdown table row in ``lines`` (header and separator rows left out)."""
    rows = []
    for line in lines:
        if not line.startswith("|") or re.fullmatch(r"\|(-+\|)+", line.strip()):
            continue
        cells = [cell.strip().replace("\\|", "|")
                 for cell in re.split(r"(?<!\\)\|", line.strip())[1:-1]]
        rows.append(cells)
    return rows[1:] if rows and rows[0][:2] in (["measure", "ivrkit"], ["", ""]) else rows


def _page_block(text, start=readme.START, end=readme.END, name="docs/benchmarks.md"):
    lines = text.split("\n")
    starts = [i for i, line in enumerate(lines) if line.strip() == start]
    ends = [i for i, line in enumerate(lines) if line.strip() == end]
    assert len(starts) == 1 and len(ends) == 1 and starts[0] < ends[0], (
        f"{name}: expected one {start} line, then one {end}; got {len(starts)} and {len(ends)}")
    return lines[starts[0] + 1:ends[0]]


def _bench_md_sections(text):
    """docs/bench.md as {section title: {row name: cells}}."""
    sections, title, lines = {}, None, []
    for line in text.split("\n") + ["## end"]:
        if line.startswith("## "):
            if title is not None:
                sections[title] = {cells[0]: cells for cells in _table_rows(lines)}
            title, lines = line[3:], []
        else:
            lines.append(line)
    return sections


@pytest.fixture(scope="module")
def saved():
    assert BENCH_JSON.is_file(), f"expected the saved run at {BENCH_JSON}"
    return bench.from_json(BENCH_JSON.read_text(encoding="utf-8"))


def test_docs_bench_md_is_the_saved_run(saved):
    tables = _bench_md_sections(BENCH_MD.read_text(encoding="utf-8"))
    expected_titles = [section.title for section in saved.sections] + ["Machine"]
    assert list(tables) == expected_titles, (
        f"docs/bench.md: expected sections {expected_titles}, got {list(tables)}")
    for section in saved.sections:
        got = tables[section.title]
        assert list(got) == [row.name for row in section.rows], (
            f"docs/bench.md, {section.title}: expected rows {[r.name for r in section.rows]}, "
            f"got {list(got)}")
        for row in section.rows:
            expected = [row.name, row.text(), row.report, row.requirement(), row.note]
            assert got[row.name] == expected, (
                f"docs/bench.md, {section.title}, {row.name!r}: expected {expected} "
                f"(docs/bench.json), got {got[row.name]}")
    assert f"`{saved.command}` ({saved.seconds:.0f} s)" in BENCH_MD.read_text(encoding="utf-8"), (
        f"docs/bench.md: expected the run's command `{saved.command}`")


def test_the_pages_table_is_the_saved_run(saved):
    got = _table_rows(_page_block(PAGE.read_text(encoding="utf-8")))
    expected = _table_rows(readme.readme_table(saved).split("\n"))
    got_labels, expected_labels = [row[0] for row in got], [row[0] for row in expected]
    assert got_labels == expected_labels, (
        f"docs/benchmarks.md's bench table: expected rows {expected_labels}, got {got_labels}; "
        f"{REGENERATE}")
    for got_row, expected_row in zip(got, expected):
        assert got_row == expected_row, (
            f"docs/benchmarks.md's bench table, {got_row[0]!r}: expected {expected_row} "
            f"(docs/bench.json), got {got_row}; {REGENERATE}")
    caption = readme.readme_table(saved).split("\n")[0]
    assert caption in _page_block(PAGE.read_text(encoding="utf-8")), (
        f"docs/benchmarks.md's bench table: expected the caption {caption!r}; {REGENERATE}")


def test_the_pages_numbers_are_docs_bench_md_numbers(saved):
    """Straight from one text to the other: each value on the page is its rows' values in
    bench.md."""
    page_rows = {row[0]: row for row in _table_rows(
        _page_block(PAGE.read_text(encoding="utf-8")))}
    tables = _bench_md_sections(BENCH_MD.read_text(encoding="utf-8"))
    by_key = {}
    for section in saved.sections:
        by_key[section.key] = tables[section.title]
    for headline in readme.HEADLINES:
        md_values = [by_key[headline.section][name][1] for name in headline.rows]
        numbers = re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", page_rows[headline.label][1])
        expected = [re.findall(r"-?\d+(?:\.\d+)?(?:e-?\d+)?", value)[0] for value in md_values]
        assert numbers == expected, (
            f"docs/benchmarks.md {headline.label!r}: expected {expected} "
            f"(docs/bench.md: {md_values}), got {numbers}")


def test_the_readmes_line_is_the_saved_run(saved):
    got = _page_block(README.read_text(encoding="utf-8"), readme.SUMMARY_START,
                      readme.SUMMARY_END, "README.md")
    expected = readme.summary_line(saved)
    assert got == [expected], f"README.md's bench line: expected {expected!r}, got {got}; " + (
        REGENERATE)
    assert "<!-- bench:start -->" not in README.read_text(encoding="utf-8"), (
        "README.md: expected no bench table (its home is docs/benchmarks.md)")


def test_the_readmes_line_shows_docs_bench_md_numbers(saved):
    """Each value of the README's line is the same row's value in docs/bench.md, as text."""
    line = _page_block(README.read_text(encoding="utf-8"), readme.SUMMARY_START,
                       readme.SUMMARY_END, "README.md")[0]
    tables = {section.key: _bench_md_sections(BENCH_MD.read_text(encoding="utf-8"))[
        section.title] for section in saved.sections}
    for headline in readme.SUMMARY:
        values = [tables[headline.section][name][1] for name in headline.rows]
        numbers = [re.findall(r"-?\d+(?:\.\d+)?", value)[0] for value in values]
        shown = f"{headline.label}: " + " / ".join(numbers)
        assert shown in line, f"README.md's bench line: expected {shown!r} (docs/bench.md)"


def _result(**values):
    rows = [Row(name, value, "m", limit=0.15) for name, value in values.items()]
    return BenchResult("python -m ivrkit bench", "full", {"cpu": "x", "cores": "2"},
                       [Section("vision", "Vision", rows)], seconds=3.0)


HEADLINE = (bench.Headline("a / b", "vision", ("a", "b"), "fig. 1"),)


def test_update_readme_rewrites_only_the_block():
    text = f"# Title\n\nbefore\n{readme.START}\nold table\n{readme.END}\nafter\n"
    updated = bench.update_readme(text, _result(a=0.01, b=0.2), HEADLINE)
    assert updated.startswith(f"# Title\n\nbefore\n{readme.START}\n"), updated
    assert updated.endswith(f"\n{readme.END}\nafter\n"), updated
    assert "| a / b | 0.010 / 0.200 m | < 0.15 m ✗ | fig. 1 |" in updated, updated
    assert "old table" not in updated
    again = bench.update_readme(updated, _result(a=0.01, b=0.2), HEADLINE)
    assert again == updated, "expected a second update with the same run to change nothing"


@pytest.mark.parametrize("text", ["no markers\n", f"{readme.END}\n{readme.START}\n",
                                  f"{readme.START}\n{readme.START}\n{readme.END}\n"])
def test_update_readme_needs_one_pair_of_markers(text):
    with pytest.raises(ValueError, match="the page must hold one '<!-- bench:start -->' line"):
        bench.update_readme(text, _result(a=0.01, b=0.02), HEADLINE)


def test_update_page_rewrites_each_block_the_page_holds():
    summary = (bench.Headline("b", "vision", ("b",)),)
    both = (f"# README\n{readme.SUMMARY_START}\nold line\n{readme.SUMMARY_END}\n"
            f"{readme.START}\nold table\n{readme.END}\n")
    updated = bench.update_page(both, _result(a=0.01, b=0.2), HEADLINE, summary)
    assert f"{readme.SUMMARY_START}\nThe latest full run: b: 0.200 m (< 0.15 m ✗).\n" in updated
    assert "| a / b | 0.010 / 0.200 m | < 0.15 m ✗ | fig. 1 |" in updated, updated
    assert "old" not in updated, updated
    only_line = f"intro\n{readme.SUMMARY_START}\n{readme.SUMMARY_END}\nafter"
    assert bench.update_page(only_line, _result(a=0.01, b=0.2), HEADLINE, summary) == (
        f"intro\n{readme.SUMMARY_START}\nThe latest full run: b: 0.200 m (< 0.15 m ✗).\n"
        f"{readme.SUMMARY_END}\nafter")


@pytest.mark.parametrize("text, message", [
    ("no markers\n", "got neither"),
    (f"{readme.SUMMARY_END}\n{readme.SUMMARY_START}\n", "must hold one '<!-- bench:summary"),
])
def test_update_page_needs_a_block(text, message):
    with pytest.raises(ValueError, match=message):
        bench.update_page(text, _result(a=0.01, b=0.02), HEADLINE)


def test_a_headline_names_the_row_it_lacks():
    with pytest.raises(ValueError, match=r"needs the rows \['b'\] of the section 'vision'"):
        readme.readme_table(_result(a=0.01), HEADLINE)
    with pytest.raises(ValueError, match="needs the section 'tick'"):
        readme.readme_table(_result(a=0.01), (bench.Headline("t", "tick", ("t",)),))


def test_a_run_reads_back_from_its_json():
    result = _result(a=0.01, b=None)
    again = bench.from_json(bench.to_json(result))
    assert again.sections[0].rows == result.sections[0].rows, (
        f"expected rows {result.sections[0].rows}, got {again.sections[0].rows}")
    assert bench.to_markdown(again) == bench.to_markdown(result)
