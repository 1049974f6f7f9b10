"""Tests of ivrkit.grading.similarity: near-identical submissions are reported, with the lines.

copydetect is in environment.txt, the instructors' install (the student kit's requirements
leave it out), so these tests run wherever the repository's install is: none is skipped.
"""

from importlib.metadata import version
from pathlib import Path

import nbformat
import pytest
from packaging.requirements import Requirement

from ivrkit import coursework
from ivrkit.__main__ import main
from ivrkit.grading.similarity import report_text, similarity_report

ROOT = Path(__file__).resolve().parents[2]
TOY = ROOT / "tests" / "fixtures" / "solutions" / "01_toy.ipynb"

NORM_A = '''def norm(v):
    """Length of v, summed by hand."""
    total = 0.0
    count = 0
    for value in v:
        square = value * value
        total = total + square
        count = count + 1
    if count == 0:
        return 0.0
    root = total ** 0.5
    if root < 0:
        raise ValueError("a length is never negative")
    return float(root)
'''
# The same code with every name changed: winnowing normalises names, so it is still a copy.
NORM_B = (NORM_A.replace("total", "acc").replace("value", "x").replace("square", "sq")
          .replace("count", "n").replace("root", "r"))
NORM_OWN = '''def norm(v):
    """Euclidean norm: the square root of the dot product with itself."""
    import math
    values = [float(x) for x in v]
    best = max((abs(x) for x in values), default=0.0)
    if best == 0.0:
        return 0.0
    scaled = [x / best for x in values]  # no overflow for huge entries
    return best * math.sqrt(math.fsum(x * x for x in scaled))
'''


def submission(folder, name, norm_source):
    nb = coursework.release_notebook(nbformat.read(TOY, as_version=4))
    for cell in nb.cells:
        if coursework.grade_id(cell) == "norm":
            cell.source = norm_source
        elif coursework.grade_id(cell) == "double":
            cell.source = "def double(x):\n    return 2.0 * np.asarray(x, dtype=float)"
        elif coursework.grade_id(cell) == "answer":
            cell.source = "answer = 42"
    path = folder / f"{name}_01_toy.ipynb"
    nbformat.write(nb, path)
    return path


def test_near_identical_pair_is_reported_with_its_lines(tmp_path):
    paths = [submission(tmp_path, "s1", NORM_A), submission(tmp_path, "s2", NORM_B),
             submission(tmp_path, "s3", NORM_OWN)]
    matches = similarity_report([(path, TOY) for path in paths])
    pairs = {(Path(m.first).name, Path(m.second).name) for m in matches}
    assert pairs == {("s1_01_toy.ipynb", "s2_01_toy.ipynb")}, matches
    match = matches[0]
    assert match.score > 0.9, match.similarity
    assert any("total ** 0.5" in first and "acc ** 0.5" in second for first, second in match.lines)
    text = report_text(matches)
    assert "s1_01_toy.ipynb" in text and "acc = acc + sq" in text


def test_a_copy_of_the_kits_reference_is_reported(tmp_path):
    solution = nbformat.read(TOY, as_version=4)
    answers = "\n\n".join(coursework.full_source(c.source) for c in solution.cells
                          if c.cell_type == "code" and coursework.cell_role(c) == "solution")
    path = submission(tmp_path, "s4", answers + "\n\n" + NORM_A)
    honest = submission(tmp_path, "s5", NORM_OWN)
    matches = similarity_report([(path, TOY), (honest, TOY)], threshold=0.2)
    assert any(m.first == str(path) and m.second.startswith("kit reference") for m in matches)
    assert not any(m.first == str(honest) and m.second.startswith("kit reference")
                   for m in matches), matches


def test_the_given_code_alone_is_no_copy(tmp_path):
    """Untouched notebooks share only what every student was given: nothing to report."""
    blank = coursework.release_notebook(nbformat.read(TOY, as_version=4))
    paths = []
    for name in ("s6", "s7"):
        paths.append(tmp_path / f"{name}_01_toy.ipynb")
        nbformat.write(blank, paths[-1])
    assert similarity_report([(path, TOY) for path in paths], threshold=0.1) == []


def test_the_instructors_install_brings_copydetect():
    """environment.txt pins copydetect, and this environment has the pinned version."""
    lines = (ROOT / "environment.txt").read_text().splitlines()
    pins = {r.name: r for r in map(Requirement, (line for line in lines if line.strip()
                                                 and not line.lstrip().startswith(("#", "-"))))}
    assert "copydetect" in pins, f"environment.txt pins no copydetect: {sorted(pins)}"
    assert pins["copydetect"].specifier.contains(version("copydetect")), (
        f"expected copydetect{pins['copydetect'].specifier}, got {version('copydetect')}")


def test_grade_writes_the_report_beside_the_gradebook(tmp_path):
    """The README's grade command names two identical submissions, and a renamed copy."""
    paths = [submission(tmp_path, "s1", NORM_A), submission(tmp_path, "s2", NORM_B),
             submission(tmp_path, "s3", NORM_A)]
    out = tmp_path / "grades" / "gradebook.csv"
    assert main(["grade", *map(str, paths), "--solutions", str(TOY.parent), "--out", str(out),
                 "--timeout", "30"]) == 0
    report = (out.parent / "similarity.md").read_text()
    for first, second in (("s1", "s3"), ("s1", "s2"), ("s2", "s3")):
        assert f"{first}_01_toy.ipynb` and `{tmp_path / second}_01_toy.ipynb`" in report, (
            f"expected the pair {first}, {second} in the report, got:\n{report}")
    assert "s1_01_toy.ipynb" in report and "s2_01_toy.ipynb" in report, report
    table = report[:report.index("## ")]  # the summary, before the first pair's passages
    assert "| pair | notebook | share |" in table, report
    row = next(line for line in table.splitlines() if "s1_01_toy.ipynb" in line)
    assert "s2_01_toy.ipynb" in row and "| 01_toy |" in row and " %" in row, row


def test_threshold_is_checked():
    with pytest.raises(ValueError, match="threshold must be within 0..1, got 2"):
        similarity_report([], threshold=2)
