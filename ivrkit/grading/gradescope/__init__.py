"""``python -m ivrkit gradescope``: the grader as a Gradescope autograder.

Two uses of one command:

- ``python -m ivrkit gradescope solutions --out autograder.zip`` writes the zip an instructor
  uploads to a Gradescope programming assignment (:mod:`~ivrkit.grading.gradescope.bundle`);
- ``python -m ivrkit gradescope /autograder/source/solutions --submission
  /autograder/submission --results /autograder/results/results.json`` is what the zip's
  ``run_autograder`` runs for each submission: the notebooks uploaded are graded as
  ``python -m ivrkit grade`` grades them (:func:`ivrkit.grading.grade.grade`: the same tests,
  the sandbox where bubblewrap runs, the world of the student the submission names), and
  ``results.json`` is written in Gradescope's format (:mod:`~ivrkit.grading.gradescope.results`).

Where bubblewrap cannot run (a container that forbids user namespaces), the kernels run
unsandboxed, as ``--sandbox auto`` does anywhere; the instructors' output (stdout) and
``extra_data`` say so and why.
"""

import sys
from pathlib import Path

from ivrkit.grading.gradescope.bundle import write_autograder
from ivrkit.grading.gradescope.results import check_results, counted, hidden_tests, results

__all__ = ["check_results", "counted", "grade_upload", "hidden_tests", "results",
           "write_autograder"]


def uploaded_notebooks(folder):
    """Return the ``.ipynb`` files in ``folder`` and below (not JupyterLab's checkpoints).

    >>> uploaded_notebooks("no/such/folder")
    []
    """
    return sorted(path for path in Path(folder).rglob("*.ipynb")
                  if ".ipynb_checkpoints" not in path.parts and path.is_file())


def grade_upload(submission, solutions, *, timeout=300.0, sandbox="auto", limits=None):
    """Grade every notebook of one Gradescope submission; return ``results.json`` as a dict.

    Parameters
    ----------
    submission : str or pathlib.Path
        The folder Gradescope puts the upload in (``/autograder/submission``).
    solutions : str or pathlib.Path
        The folder of solution notebooks.
    timeout, sandbox, limits
        As :func:`ivrkit.grading.grade.grade_submission` takes them.

    >>> grade_upload("no/such/folder", "solutions")["tests"]
    []
    """
    from ivrkit.grading.grade import grade
    from ivrkit.grading.sandbox import choose_sandbox

    kind, why = choose_sandbox(sandbox)
    grades = grade(uploaded_notebooks(submission), solutions, timeout=timeout, sandbox=kind,
                   limits=limits)
    return results(grades, solutions, sandbox=kind, why=why)


def add_arguments(parser):
    """Add the ``gradescope`` command's arguments to an argparse parser."""
    from ivrkit.grading.sandbox import add_arguments as add_sandbox_arguments

    parser.add_argument("solutions", help="folder of solution notebooks (e.g. solutions)")
    parser.add_argument("--out", metavar="ZIP",
                        help="write the autograder zip here (e.g. autograder.zip)")
    parser.add_argument("--submission", metavar="DIR",
                        help="grade the notebooks in DIR (what run_autograder does with "
                             "/autograder/submission)")
    parser.add_argument("--results", metavar="JSON", default="/autograder/results/results.json",
                        help="with --submission: where to write Gradescope's results "
                             "(default: /autograder/results/results.json)")
    parser.add_argument("--timeout", type=float, default=300.0,
                        help="seconds one cell or test may run (default: 300)")
    add_sandbox_arguments(parser)


def run(args):
    """Run ``python -m ivrkit gradescope``; return 0, 1 if grading failed, 2 if misused."""
    import json

    from ivrkit.grading.report import _atomic_write
    from ivrkit.grading.sandbox import SandboxError, describe, limits_from

    if bool(args.out) == bool(args.submission):
        print("ivrkit gradescope: give either --out ZIP (write the autograder) or --submission "
              "DIR (grade an upload), one of the two", file=sys.stderr)
        return 2
    if not Path(args.solutions).is_dir():
        print(f"ivrkit gradescope: solutions must be a folder of solution notebooks, got "
              f"'{args.solutions}'", file=sys.stderr)
        return 2
    if args.out:
        try:
            names = write_autograder(args.solutions, args.out, timeout=args.timeout)
        except (OSError, RuntimeError) as error:
            print(f"ivrkit gradescope: {error}", file=sys.stderr)
            return 1
        print(f"wrote {args.out}: {len(names)} files (setup.sh, run_autograder, "
              f"requirements.txt, the wheel, {sum(n.startswith('solutions/') for n in names)} "
              f"solution notebooks); upload it as the assignment's autograder")
        return 0
    try:
        data = grade_upload(args.submission, args.solutions, timeout=args.timeout,
                            sandbox=args.sandbox, limits=limits_from(args))
    except (ValueError, SandboxError) as error:
        print(f"ivrkit gradescope: {error}", file=sys.stderr)
        return 2
    check_results(data)
    _atomic_write(args.results, json.dumps(data, indent=1))
    extra = data["extra_data"]
    print(describe(extra["sandbox"], limits_from(args), extra["no_sandbox_because"]))
    for grade in extra["grades"]:
        print(f"{grade['submission']} [{grade['notebook']}, world {grade['world']}, student "
              f"{grade['student_id']}]: {grade['score']:g} / {grade['max_score']:g}"
              + "".join(f"\n    flag: {flag}" for flag in grade["flags"]))
    print(f"score {data['score']:g}; wrote {args.results}")
    return 0
