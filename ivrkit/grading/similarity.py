"""Copies flagged, not guessed: a similarity report for the instructor to review.

For each notebook, the code of every submission's solution cells (the cells matched by
``grade_id``, and the cells the student added) is fingerprinted by winnowing with copydetect
(the method of MOSS: k-grams of tokens, with names and literals normalised, so renaming
variables changes nothing), and compared with every other submission of the same notebook and
with the kit's reference: the solution notebook's own solution regions and the source of the
kit functions its cells list as their answers (``metadata.ivrkit.kit_answers``). What the
released notebook already gives every student (signatures, docstrings, stubs: its lines) is
taken out before fingerprinting, so it never counts. Pairs whose shared code is at least ``threshold`` of *both* sides are
reported, with their score and the matching lines, in ``similarity.md`` beside the gradebook.
These are flags for an instructor's eye, never automatic zeros: short exercises can be solved
alike honestly.

copydetect is an instructors' dependency, pinned in the repository's ``environment.txt``;
without it, :func:`similarity_report` raises ``ImportError`` with the fix, and ``ivrkit grade``
says it wrote no report.
"""

import importlib
import inspect
import io
from dataclasses import dataclass
from itertools import combinations
from pathlib import Path

from ivrkit import coursework
from ivrkit.grading.plan import kit_answers

#: Tokens per fingerprinted k-gram: shorter runs of shared tokens are noise.
NOISE = 25
#: Default share of both sides' code that must be shared for a pair to be reported.
THRESHOLD = 0.7
#: Submissions with fewer fingerprinted tokens than this are too short to compare.
MIN_TOKENS = 60


@dataclass(frozen=True)
class Match:
    """Two texts that share most of their code.

    Attributes
    ----------
    notebook : str
    first, second : str
        The submissions' paths, or ``"kit reference: ..."`` for the kit's own code.
    similarity : (float, float)
        The share of each side's fingerprinted code found in the other, 0..1.
    lines : list of (str, str)
        The matching passages, as they read in each.
    """

    notebook: str
    first: str
    second: str
    similarity: tuple
    lines: list

    @property
    def score(self):
        """The smaller of the two shares: how much of *both* is shared."""
        return min(self.similarity)


def _copydetect():
    try:
        return importlib.import_module("copydetect")
    except ImportError as error:
        raise ImportError("the similarity report needs copydetect, an instructors' package: "
                          "pip install -r environment.txt in the repository (or pip "
                          "install copydetect==0.5.0)") from error


def submitted_code(submission, solution):
    """Return the code a submission wrote: its solution cells and the code cells it added.

    Parameters
    ----------
    submission, solution : nbformat.NotebookNode

    Returns
    -------
    str
    """
    roles = {coursework.grade_id(c): coursework.cell_role(c) for c in solution.cells
             if coursework.grade_id(c)}
    given = {cell.source.strip() for cell in coursework.release_notebook(solution).cells
             if cell.cell_type == "code"}
    parts = []
    for cell in submission.cells:
        if cell.get("cell_type") != "code":
            continue
        gid = coursework.grade_id(cell)
        source = cell.get("source", "")
        if roles.get(gid) == "solution" or (gid not in roles and source.strip() not in given):
            parts.append(source)
    return "\n\n".join(parts)


def reference_code(solution):
    """Return ``{label: code}``: the kit's answers to the notebook's exercises.

    The solution notebook's solution cells, and the source file of each kit function its cells
    name in ``metadata.ivrkit.kit_answers``.
    """
    references = {"kit reference: the solution notebook": "\n\n".join(
        coursework.full_source(c.source) for c in solution.cells
        if c.cell_type == "code" and coursework.cell_role(c) == "solution")}
    for cell in solution.cells:
        for dotted in kit_answers(cell):
            module = _module_of(dotted)
            if module is not None:
                references.setdefault(f"kit reference: {module.__name__}",
                                      inspect.getsource(module))
    return references


def _module_of(dotted):
    name, _, _ = dotted.partition(":")
    parts = name.split(".")
    for cut in range(len(parts), 0, -1):
        try:
            module = importlib.import_module(".".join(parts[:cut]))
        except ImportError:
            continue
        value = module
        for part in parts[cut:]:
            value = getattr(value, part, None)
        return inspect.getmodule(value) or module
    return None


def _given_lines(solution):
    """The lines every student is given: the released notebook's code, stripped."""
    return {line.strip() for cell in coursework.release_notebook(solution).cells
            if cell.cell_type == "code" for line in cell.source.splitlines() if line.strip()}


def _own(code, given):
    """``code`` without the lines every student was given (signatures, docstrings, stubs)."""
    return "\n".join(line for line in code.splitlines() if line.strip() not in given)


def _passages(code, slices):
    """The lines of ``code`` that the ``(starts, ends)`` character slices touch."""
    starts, ends = slices
    out = []
    for start, end in zip(starts, ends):
        first = code.rfind("\n", 0, int(start)) + 1
        last = code.find("\n", int(end))
        out.append(code[first:len(code) if last < 0 else last].strip("\n"))
    return out


def similarity_report(submissions, *, threshold=THRESHOLD):
    """Compare submissions with each other and with the kit's reference; return the matches.

    Parameters
    ----------
    submissions : sequence of (str or Path, str or Path)
        Each student's notebook with its solution notebook.
    threshold : float, 0..1
        Report a pair when at least this share of *both* sides' code is shared (of the
        student's side, against the kit's reference).

    Returns
    -------
    list of Match
        Highest scores first.

    Raises
    ------
    ImportError
        Without copydetect (with the command that installs it).
    ValueError
        If ``threshold`` is not within 0..1.
    """
    if not 0 <= threshold <= 1:
        raise ValueError(f"threshold must be within 0..1, got {threshold!r}")
    detector = _copydetect()
    by_notebook = {}
    for path, solution_path in submissions:
        try:
            submission = coursework.read_notebook(path)
        except Exception:  # unreadable: the gradebook says so already
            continue
        by_notebook.setdefault(Path(solution_path), []).append((str(path), submission))
    matches = []
    for solution_path, group in sorted(by_notebook.items()):
        solution = coursework.read_notebook(solution_path)
        given = _given_lines(solution)

        def fingerprint(label, code):
            code = _own(code, given)
            return label, code, detector.CodeFingerprint("code.py", NOISE, 1,
                                                         fp=io.StringIO(code))

        students = [fingerprint(path, submitted_code(nb, solution)) for path, nb in group]
        students = [s for s in students if s[2].token_coverage >= MIN_TOKENS]
        kit = [fingerprint(label, code) for label, code in reference_code(solution).items()]
        pairs = [*combinations(students, 2), *((s, k) for s in students for k in kit)]
        for (label1, code1, print1), (label2, code2, print2) in pairs:
            _, similarity, slices = detector.compare_files(print1, print2)
            if min(similarity) >= threshold or (label2.startswith("kit reference")
                                                and similarity[0] >= threshold):
                matches.append(Match(solution_path.stem, label1, label2,
                                     (float(similarity[0]), float(similarity[1])),
                                     list(zip(_passages(code1, slices[0]),
                                              _passages(code2, slices[1])))))
    return sorted(matches, key=lambda match: -max(match.similarity))


def report_text(matches, *, threshold=THRESHOLD):
    """Return the similarity report as Markdown: a summary table (pair, notebook, share),
    then each pair's matching lines.

    >>> print(report_text([]).splitlines()[2])
    No two submissions, and no submission and the kit's reference, share 70 % of their code.
    >>> match = Match("01_x", "s1_01_x.ipynb", "s2_01_x.ipynb", (0.9, 0.8), [])
    >>> print("\\n".join(report_text([match]).splitlines()[4:7]))
    | pair | notebook | share |
    |---|---|---|
    | `s1_01_x.ipynb` and `s2_01_x.ipynb` | 01_x | 90 % / 80 % |
    """
    lines = ["# Similarity report", "",
             f"No two submissions, and no submission and the kit's reference, share "
             f"{threshold:.0%} of their code.".replace("%", " %") if not matches else
             f"{len(matches)} pairs share at least {threshold:.0%} of their code "
             f"(winnowing fingerprints, names and literals normalised). These are flags to "
             f"review, not verdicts: short exercises can be solved alike honestly.".replace(
                 "%", " %"), ""]
    if matches:  # the summary first: one line a pair, the passages after
        lines += ["| pair | notebook | share |", "|---|---|---|"]
        lines += [f"| `{match.first}` and `{match.second}` | {match.notebook} | "
                  f"{match.similarity[0]:.0%} / {match.similarity[1]:.0%} |".replace("%", " %")
                  for match in matches]
        lines += ["", "The share is of the first's code and of the second's. The matching "
                  "lines of each pair follow.", ""]
    for match in matches:
        lines += [f"## {match.notebook}: `{match.first}` and `{match.second}`", "",
                  f"Shared: {match.similarity[0]:.0%} of the first, {match.similarity[1]:.0%} "
                  f"of the second.".replace("%", " %"), ""]
        for first, second in match.lines[:5]:
            lines += ["```python", first, "```", "matches", "```python", second, "```", ""]
    return "\n".join(lines)
