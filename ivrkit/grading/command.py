"""``python -m ivrkit grade``: the grading command line, its checks and what it writes.

Three ways in, one way out (:func:`write_results`):

- ``grade SUBMISSION.ipynb ...``: everything that can be checked is checked before the first
  kernel starts — ``--solutions`` is a folder of solution notebooks
  (:func:`ivrkit.grading.course.read_course`) that the submissions' names match, the class
  list reads, and every row of the marks file names a notebook, a written answer and a student
  who handed that notebook in (:func:`ivrkit.grading.manual.check_marks`); a failed check exits
  2 and writes nothing. Then the submissions are graded (:func:`ivrkit.grading.grade`).
- ``grade --merge JSON ...``: the grades of many ``--json`` jobs, gathered
  (:mod:`ivrkit.grading.merge`).
- ``grade --from FOLDER``: the grades the last ``--out FOLDER/...`` run kept in
  ``FOLDER/grades.json``, with ``--manual``'s marks merged: no kernel runs.

Every run with ``--out`` writes, beside the gradebook: ``students.csv`` (the course totals,
:mod:`ivrkit.grading.course`), ``feedback/`` (a file a graded submission and a file a student),
``similarity.md`` and ``grades.json`` (the grades as graded, for ``--from``).
"""

import json
import sys
from pathlib import Path

from ivrkit.grading import merge
from ivrkit.grading.course import course_feedback_text, course_totals, read_course, students_text
from ivrkit.grading.grade import grade as grade_all
from ivrkit.grading.grade import identify_file, match_solution
from ivrkit.grading.manual import apply_marks, check_marks, read_marks
from ivrkit.grading.report import _atomic_write, write_feedback, write_gradebook
from ivrkit.grading.sandbox import SandboxError, choose_sandbox, describe, limits_from
from ivrkit.grading.sandbox import add_arguments as add_sandbox_arguments


def _positive(text):
    value = float(text)
    if not value > 0:
        raise ValueError(text)
    return value


def add_arguments(parser):
    """Add the ``grade`` command's arguments to an argparse parser."""
    parser.add_argument("submissions", nargs="*", metavar="SUBMISSION.ipynb",
                        help="the students' notebooks")
    parser.add_argument("--solutions", default="solutions",
                        help="folder of solution notebooks; they also say what the course "
                             "counts (default: solutions)")
    parser.add_argument("--out", help="write a CSV gradebook here, and beside it students.csv, "
                                      "feedback/, similarity.md and grades.json")
    parser.add_argument("--json", action="store_true", help="print the results as JSON")
    parser.add_argument("--timeout", type=_positive, default=300.0,
                        help="seconds one cell or test may run (default: 300)")
    parser.add_argument("--jobs", type=int, default=1,
                        help="submissions graded at once (default: 1)")
    parser.add_argument("--kernel", default="python3", help="Jupyter kernel (default: python3)")
    parser.add_argument("--similarity", type=float, default=0.7, metavar="SHARE",
                        help="flag pairs sharing at least this share of their code, 0..1, in "
                             "similarity.md beside the gradebook (default: 0.7)")
    parser.add_argument("--manual", metavar="MARKS.csv",
                        help="merge the written answers' marks (columns student, notebook, "
                             "grade_id, points, comment), checked before any grading")
    parser.add_argument("--class-list", metavar="IDS.txt",
                        help="one student id a line (as release takes): every listed student "
                             "gets a row in students.csv; a submission is graded as the listed "
                             "id its name holds, and one that holds none is kept apart")
    add_sandbox_arguments(parser)
    merge.add_arguments(parser)


# --- the checks made before anything runs ------------------------------------------------------

def _class_list(path):
    if not path:
        return None
    from ivrkit.coursework.worlds import read_class_list

    try:
        return tuple(read_class_list(path))
    except OSError as error:
        raise ValueError(f"--class-list: {error}") from None


def _matched(submissions, solutions, course):
    """``{submission: notebook name or None}``; refused if none of two or more matches (the
    wrong --solutions). A lone submission that matches nothing is graded as not graded: under
    GNU parallel each job grades one, and its JSON must say so for ``--merge``."""
    paths = [Path(solutions) / f"{notebook.name}.ipynb" for notebook in course.notebooks]
    names = {}
    for submission in submissions:
        try:
            names[submission] = match_solution(submission, paths).stem
        except ValueError:
            names[submission] = None
    if len(submissions) > 1 and not any(names.values()):
        raise ValueError(f"--solutions: none of the {len(submissions)} submissions matches a "
                         f"notebook in {solutions} ({', '.join(n.name for n in course.notebooks)}"
                         f"); is it the folder they were released from?")
    return names


def _marks(args, course, handed_in, class_list):
    if not args.manual:
        return None
    try:
        return check_marks(read_marks(args.manual), course, handed_in=handed_in,
                           class_list=class_list, path=args.manual)
    except OSError as error:
        raise ValueError(f"--manual: {error}") from None


def _handed_in(grades):
    return {(grade.student, grade.notebook) for grade in grades if grade.graded and grade.student}


# --- the three ways in -------------------------------------------------------------------------

def run(args):
    """Run ``python -m ivrkit grade``; return 0, or 1 if a submission could not be graded,
    or 2 if the command itself cannot run as asked (and then nothing is written)."""
    given = [name for name, value in (("submissions to grade", args.submissions),
                                      ("--merge JSON files", args.merge),
                                      ("--from a folder", args.from_folder)) if value]
    if not given:
        print("ivrkit grade: give the submissions to grade, or --merge JSON files, or --from "
              "the folder of the last grading", file=sys.stderr)
        return 2
    if len(given) > 1:
        print(f"ivrkit grade: give {' or '.join(given)}, not both", file=sys.stderr)
        return 2
    try:
        if args.from_folder:
            return run_from(args)
        if args.merge:
            return run_merge(args)
        return run_grading(args)
    except ValueError as error:  # a check before anything is written
        print(f"ivrkit grade: {error}", file=sys.stderr)
        return 2


def run_grading(args):
    """``ivrkit grade SUBMISSION ...``: check, then grade, then write."""
    if args.jobs < 1:
        raise ValueError(f"--jobs must be a positive integer, got {args.jobs}")
    try:
        limits, (kind, why) = limits_from(args), choose_sandbox(args.sandbox)
    except SandboxError as error:  # no bwrap for "bubblewrap"
        raise ValueError(str(error)) from None
    course = read_course(args.solutions)
    class_list = _class_list(args.class_list)
    names = _matched(args.submissions, args.solutions, course)
    handed_in = None
    if args.manual:  # who handed in what, read without running anything
        handed_in = set()
        for submission, name in names.items():
            identity = identify_file(submission, name, class_list=class_list) if name else None
            if identity is not None and identity.student_id and not identity.kept_apart:
                handed_in.add((identity.student_id, name))
    marks = _marks(args, course, handed_in, class_list)
    print(f"ivrkit grade: {describe(kind, limits, why)}", file=sys.stderr)
    grades = grade_all(args.submissions, args.solutions, timeout=args.timeout, jobs=args.jobs,
                       kernel_name=args.kernel, sandbox=kind, limits=limits, class_list=class_list)
    return write_results(grades, args, course, class_list=class_list, marks=marks)


def run_merge(args):
    """``ivrkit grade --merge JSON ...``: the grades of many jobs, written as one run's."""
    grades = merge.read_grades(args.merge)
    course = read_course(args.solutions)
    merge.check_course(grades, course, args.solutions)
    class_list = _class_list(args.class_list)
    marks = _marks(args, course, _handed_in(grades), class_list)
    return write_results(grades, args, course, class_list=class_list, marks=marks)


def run_from(args):
    """``ivrkit grade --from FOLDER``: the last grading, marked again; no kernel runs."""
    if args.class_list:
        raise ValueError("--from: the class list is the grading's own (kept in grades.json); "
                         "grade again to change it")
    saved = merge.read_saved(args.from_folder)
    folder = Path(args.from_folder)
    folder = folder.parent if folder.suffix == ".json" else folder
    marks = _marks(args, saved.course, _handed_in(saved.grades), saved.class_list)
    args.out = args.out or str(folder / saved.gradebook)
    keep = Path(args.out).parent.resolve() != folder.resolve()  # a copy for --from there
    return write_results(saved.grades, args, saved.course, class_list=saved.class_list,
                         marks=marks, save=keep, similarity=False,
                         solutions=saved.solutions)


# --- the one way out ---------------------------------------------------------------------------

def write_similarity(grades, solutions, folder, *, threshold=0.7):
    """Write ``folder/similarity.md`` for the graded submissions; return a line saying what.

    Without copydetect (an instructors' package) nothing is written and the line says so.
    """
    from ivrkit.grading.similarity import report_text, similarity_report

    pairs = [(grade.submission, Path(solutions) / f"{grade.notebook}.ipynb") for grade in grades
             if grade.graded and grade.notebook]
    pairs = [(submission, solution) for submission, solution in pairs
             if solution.is_file() and Path(submission).is_file()]
    if not pairs:
        return (f"no similarity report: neither the submissions nor their solution notebooks "
                f"in {solutions} were found (pass --solutions)")
    try:
        matches = similarity_report(pairs, threshold=threshold)
    except ImportError as error:
        return f"no similarity report: {error}"
    path = Path(folder) / "similarity.md"
    _atomic_write(path, report_text(matches, threshold=threshold))
    return f"wrote {path}: {len(matches)} pairs to review"


def write_course(grades, course, folder, *, class_list=None):
    """Write ``folder/students.csv`` and each student's ``folder/feedback/<id>.md``; return how
    many students."""
    folder = Path(folder)
    _atomic_write(folder / "students.csv", students_text(grades, course, class_list))
    totals = course_totals(grades, course, class_list)
    for total in totals:
        _atomic_write(folder / "feedback" / f"{total.student}.md",
                      course_feedback_text(total, course))
    return len(totals)


def _summary(grades):
    lines = []
    for grade in grades:
        if not grade.graded:
            lines.append(f"{grade.submission}: NOT GRADED: {'; '.join(grade.notes)}")
            lines += [f"    flag: {flag}" for flag in grade.flags]
            continue
        lines.append(f"{grade.submission} [{grade.notebook}, world {grade.world}]: "
                     f"{grade.score:g} / {grade.max_score:g}")
        lines += [f"    {test.name}: {test.message}" for test in grade.tests if not test.passed]
        lines += [f"    flag: {flag}" for flag in grade.flags]
    return "\n".join(lines)


def write_results(grades, args, course, *, class_list=None, marks=None, save=True,
                  similarity=True, solutions=None):
    """Write what a run produced: the grades kept (``grades.json``), the marks merged, the
    gradebook, course totals, feedback and similarity report (``--out``), JSON or a summary.

    Grading, ``--merge`` and ``--from`` all end here.
    """
    solutions = args.solutions if solutions is None else solutions
    folder = Path(args.out).parent if args.out else None
    if folder is not None and save:  # as graded, before the marks: --from starts from these
        _atomic_write(folder / merge.SAVED, merge.saved_text(
            grades, course, class_list=class_list, gradebook=Path(args.out).name,
            solutions=Path(solutions).resolve()))
    if marks is not None:
        try:
            grades = apply_marks(grades, marks)
        except ValueError as error:  # keep the grading; write no gradebook half-marked
            again = (f"the grades are kept in {folder / merge.SAVED}; fix the marks file and "
                     f"merge it with: python -m ivrkit grade --from {folder} --manual "
                     f"{args.manual}" if folder is not None else "give --out to keep the grades")
            print(f"ivrkit grade: --manual: {error}\n{again}", file=sys.stderr)
            return 2
    if folder is not None:
        write_gradebook(grades, args.out)
        students = write_course(grades, course, folder, class_list=class_list)
        # feedback for what was graded: the rest (no solution matched, kept apart, the grader
        # failed) is the instructor's to settle, in the gradebook and the summary
        written = write_feedback([grade for grade in grades if grade.graded], folder / "feedback")
        print(f"wrote {args.out}, {folder / 'students.csv'} ({students} students, out of "
              f"{course.total_max:g} each) and {len(written) + students} feedback files in "
              f"{folder / 'feedback'}", file=sys.stderr)
        if similarity:
            print(write_similarity(grades, solutions, folder, threshold=args.similarity),
                  file=sys.stderr)
    if args.json:
        print(json.dumps([grade.to_dict() for grade in grades], indent=1))
    else:
        print(_summary(grades))
    nobody = [grade.submission for grade in grades if grade.graded and not grade.student]
    if nobody:
        print(f"ivrkit grade: {len(nobody)} graded submissions name no student id, so count for "
              f"no one in students.csv (give --class-list, or name them <id>_NN_name.ipynb): "
              f"{', '.join(nobody[:5])}{' ...' if len(nobody) > 5 else ''}", file=sys.stderr)
    unlisted = sorted({grade.student for grade in grades if grade.graded and grade.student
                       and class_list is not None and grade.student not in class_list})
    if unlisted:  # graded without the list (jobs merged with one): not counted, so said
        print(f"ivrkit grade: WARNING: {len(unlisted)} students graded are not on the class "
              f"list, so not in students.csv (were their jobs given --class-list?): "
              f"{', '.join(unlisted[:10])}{' ...' if len(unlisted) > 10 else ''}",
              file=sys.stderr)
    open_ = sum(grade.sandbox == "none" for grade in grades)
    if open_:
        print(f"ivrkit grade: WARNING: {open_} of {len(grades)} submissions were graded without "
              f"a sandbox (the gradebook's sandbox column says which): their code could read "
              f"what this user can, the solutions included", file=sys.stderr)
    return 0 if all(grade.graded for grade in grades) else 1
