"""The README and the pages of ``docs/`` hold together: every relative link and ``#anchor``
resolves, the README stays a front door, and each page says first what it is for.

Anchors follow GitHub's rules for headings: the heading's text (Markdown's backticks and
emphasis left out) lowercased, every character that is not a letter, digit, space, ``-`` or
``_`` dropped, spaces turned into ``-``; a repeated heading gets ``-1``, ``-2``, ... Links and
headings inside fenced code blocks and inline code are not links. No network: links with a
scheme (``https:``, ``mailto:``) are left alone.
"""

import re
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
PAGES = sorted((ROOT / "docs").glob("*.md"))
#: The pages by reader, each opening with a heading and then what it is for.
READER_PAGES = ("students", "instructors", "worlds", "design", "benchmarks")
#: The README is the front door: about this many lines at most.
README_LINES = 150
#: The README's figure, and how large it may be.
FIGURE, FIGURE_BYTES = ROOT / "docs" / "kit.png", 150_000

_FENCE = re.compile(r"^\s*(```|~~~)")
_HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")
_LINK = re.compile(r"!?\[(?:[^\]\\]|\\.)*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
_CODE_SPAN = re.compile(r"(`+).*?\1")


def _prose_lines(text):
    """(line number, line) of ``text``'s lines outside fenced and indented code blocks."""
    fenced, previous_blank = False, True
    for number, line in enumerate(text.split("\n"), 1):
        if _FENCE.match(line):
            fenced = not fenced
            continue
        indented = line.startswith("    ") and previous_blank
        previous_blank = line.strip() == "" or indented
        if not fenced and not indented:
            yield number, line


def slug(heading):
    """GitHub's anchor for a heading's text.

    >>> slug("What the world makes hard (and how the kit deals with it)")
    'what-the-world-makes-hard-and-how-the-kit-deals-with-it'
    >>> slug("Each student's world"), slug("Options 4.1 and 4.3"), slug("`ivrkit.World`")
    ('each-students-world', 'options-41-and-43', 'ivrkitworld')
    """
    text = re.sub(r"!?\[([^\]]*)\]\([^)]*\)", r"\1", heading)  # a link: its text
    text = text.replace("`", "").replace("*", "")
    text = re.sub(r"(?<!\w)_|_(?!\w)", "", text)  # emphasis, not snake_case
    text = "".join(ch for ch in text.lower() if ch.isalnum() or ch in " -_")
    return text.replace(" ", "-")


def anchors(path):
    """Every ``#anchor`` that the headings of the Markdown file at ``path`` make."""
    seen, result = {}, set()
    for _, line in _prose_lines(path.read_text(encoding="utf-8")):
        match = _HEADING.match(line)
        if match:
            base = slug(match.group(2))
            count = seen.get(base, 0)
            seen[base] = count + 1
            result.add(base if count == 0 else f"{base}-{count}")
    return result


def links(path):
    """The link targets in the Markdown file at ``path``, as (line number, target); a link's
    text may run over several lines."""
    numbered = list(_prose_lines(path.read_text(encoding="utf-8")))
    text = "\n".join(_CODE_SPAN.sub("", line) for _, line in numbered)
    return [(numbered[text.count("\n", 0, match.start(1))][0], match.group(1))
            for match in _LINK.finditer(text)]


def _documents():
    return [README, *PAGES]


@pytest.mark.parametrize("path", _documents(), ids=lambda p: str(p.relative_to(ROOT)))
def test_every_relative_link_and_anchor_resolves(path):
    broken = []
    for number, target in links(path):
        if re.match(r"^[a-z][a-z0-9+.-]*:", target, re.IGNORECASE):  # https:, mailto:, ...
            continue
        file_part, _, anchor = target.partition("#")
        linked = (path.parent / file_part).resolve() if file_part else path
        if not linked.exists():
            broken.append(f"line {number}: {target} (no file {linked.relative_to(ROOT)})")
        elif anchor and linked.suffix == ".md" and anchor not in anchors(linked):
            broken.append(f"line {number}: {target} (no heading makes #{anchor} in "
                          f"{linked.relative_to(ROOT)})")
    assert not broken, f"{path.relative_to(ROOT)}: broken links:\n" + "\n".join(broken)


def test_the_readme_is_a_front_door():
    lines = README.read_text(encoding="utf-8").split("\n")
    assert len(lines) <= README_LINES, (
        f"README.md: expected at most {README_LINES} lines, got {len(lines)}; move the detail "
        "into docs/")
    text = "\n".join(lines)
    for command in ("pip install -r environment.txt", "pytest"):  # what .ci/run runs
        assert f"\n{command} " in text, f"README.md: expected the command {command!r} in a line"
    for page in READER_PAGES:
        assert f"(docs/{page}.md)" in text, f"README.md: expected a link to docs/{page}.md"


def test_the_readme_figure_is_small():
    assert FIGURE.is_file(), f"expected the README's figure at {FIGURE} (python docs/figure.py)"
    size = FIGURE.stat().st_size
    assert size < FIGURE_BYTES, f"{FIGURE.name}: expected < {FIGURE_BYTES} bytes, got {size}"


def test_the_figure_script_draws_the_figure(tmp_path):
    out = tmp_path / "kit.png"
    process = subprocess.run([sys.executable, str(ROOT / "docs" / "figure.py"), str(out)],
                             cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert process.returncode == 0, process.stderr
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", f"expected a PNG at {out}"
    assert out.stat().st_size < FIGURE_BYTES, f"expected < {FIGURE_BYTES} bytes, got {out.stat().st_size}"


@pytest.mark.parametrize("page", READER_PAGES)
def test_each_page_opens_with_what_it_is_for(page):
    lines = (ROOT / "docs" / f"{page}.md").read_text(encoding="utf-8").split("\n")
    assert lines[0].startswith("# "), f"docs/{page}.md: expected a title first, got {lines[0]!r}"
    opening = " ".join(lines[1:4]).strip()
    assert opening.startswith("This page is for"), (
        f"docs/{page}.md: expected it to open with whom and what it is for "
        f"('This page is for ...'), got {opening[:80]!r}")


@pytest.mark.parametrize("heading, anchor", [
    ("Stuck? The doctor", "stuck-the-doctor"),
    ("JupyterLab (the reference set-up)", "jupyterlab-the-reference-set-up"),
    ("`check_my_work` and *emphasis*", "check_my_work-and-emphasis"),
])
def test_slugs_follow_githubs_rules(heading, anchor):
    assert slug(heading) == anchor


def test_a_broken_anchor_is_found(tmp_path):
    page = tmp_path / "page.md"
    page.write_text("# Title\n\n## A part\n\n[ok](#a-part), [bad](#no-part), `[code](#x)`\n\n"
                    "```\n[fenced](#y)\n```\n\n![two\nlines](#z)\n", encoding="utf-8")
    assert anchors(page) == {"title", "a-part"}
    assert links(page) == [(5, "#a-part"), (5, "#no-part"), (12, "#z")]
