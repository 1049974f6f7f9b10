"""Grading: match submissions to solutions and grade each, in a fresh kernel apiece.

The command line that calls it, checks first and writes the results is
:mod:`ivrkit.grading.command`. How the grade of one submission is kept honest is told in
:mod:`ivrkit.grading`.
"""

import os
import re
import shutil
import tempfile
import time
from pathlib import Path

from ivrkit import coursework
from ivrkit.coursework import TestResult, explain
from ivrkit.coursework.worlds import binds_id
from ivrkit.grading.course import is_option
from ivrkit.grading.identity import Identity, foreign_outputs, identify
from ivrkit.grading.manual import manual_answers
from ivrkit.grading.report import NotebookGrade
from ivrkit.grading.sandbox import Limits, Sandbox, choose_sandbox, hidden_paths, limit_message
from ivrkit.render import PARALLEL_VARIABLE

_COPY_LIMIT = 200 * 2**20  # bytes of a submission's folder copied for its kernel
_COPY_SKIP = {".ipynb_checkpoints", "__pycache__", ".git"}
_SUSPICIOUS = {
    r"set_custom_exc|ast_transformers|input_transformer|events\.register|run_cell":
        "changes IPython's hooks",
    r"excepthook|displayhook|settrace|setprofile|meta_path": "changes Python's hooks",
    r"sys\.modules|__builtins__|\bbuiltins\b|__class__\s*=": "replaces modules or builtins",
    r"_getframe|currentframe|\bf_back\b|\bf_locals\b|\bgc\.|\bctypes\b":
        "inspects the interpreter",
    r"__code__|__globals__|__closure__|cell_contents": "rewrites functions",
    r"os\._exit|os\.kill|\bsignal\.": "kills or signals processes",
    r"_ivrkit|verdict|nonce|globals\(\)": "refers to the grader or the whole namespace",
    r"\bexec\(|\beval\(|\bcompile\(": "runs code built at run time",
    r"\bthreading\b|\bThread\(": "starts threads",
    r"\.truth\(|getJointState|getLinkState|getBasePosition": "reads the simulator's truth",
    r"\bWorld\b|student_world|for_student|object\.__setattr__":
        "chooses or changes the world itself",
}


# --- matching --------------------------------------------------------------------------------------

def match_solution(submission, solutions):
    """Return the solution notebook that a submission's file name names.

    The stem must equal a solution's stem or contain it between separators (``_``, ``-``,
    ``.``, space or the ends): ``s1234_03_angle_estimation.ipynb`` matches
    ``03_angle_estimation.ipynb``.

    Raises
    ------
    ValueError
        If no solution, or more than one, matches.

    >>> match_solution("s1234_03_angle.ipynb", ["sol/01_motion.ipynb", "sol/03_angle.ipynb"])
    PosixPath('sol/03_angle.ipynb')
    >>> match_solution("mine.ipynb", ["sol/01_motion.ipynb"])
    Traceback (most recent call last):
    ...
    ValueError: submission 'mine.ipynb' matches no solution notebook (expected a name containing one of ['01_motion'])
    """
    stem = Path(submission).stem
    solutions = [Path(path) for path in solutions]
    exact = [path for path in solutions if path.stem == stem]
    if exact:
        return exact[0]
    found = [path for path in solutions
             if re.search(rf"(^|[_\-. ]){re.escape(path.stem)}($|[_\-. ])", stem)]
    if len(found) == 1:
        return found[0]
    names = sorted(path.stem for path in solutions)
    if not found:
        raise ValueError(f"submission '{submission}' matches no solution notebook (expected a "
                         f"name containing one of {names})")
    raise ValueError(f"submission '{submission}' matches several solution notebooks "
                     f"{sorted(path.stem for path in found)}; rename it to one of them")


# --- grading one submission --------------------------------------------------------------------

def _copy_folder(source, target):
    """Copy ``source`` into ``target`` for the kernel: no notebooks, at most _COPY_LIMIT bytes."""
    budget = _COPY_LIMIT
    for path in sorted(source.rglob("*")):
        relative = path.relative_to(source)
        if _COPY_SKIP.intersection(relative.parts) or path.suffix == ".ipynb":
            continue
        if path.is_file() and not path.is_symlink():
            size = path.stat().st_size
            if size > budget:
                continue
            budget -= size
            (target / relative).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(path, target / relative)


def flags(sources):
    """Return what in the student's code an instructor may want to look at.

    >>> flags(["get_ipython().set_custom_exc((Exception,), handler)"])
    ("changes IPython's hooks: 'set_custom_exc'",)
    """
    found = []
    for pattern, reason in _SUSPICIOUS.items():
        for source in sources:
            match = re.search(pattern, source)
            if match:
                found.append(f"{reason}: {match.group(0).strip()!r}")
                break
    return tuple(found)


def score(plan, outcomes, *, timeout=None, limits=None):
    """Return ``(tests, notes)``: a :class:`TestResult` per test of the plan, and notes.

    ``limits`` (:class:`ivrkit.grading.sandbox.Limits`) are the sandbox's, for the messages
    of steps that hit one.

    >>> from ivrkit.grading.plan import Plan
    >>> score(Plan((), ()), [])
    ((), ())
    """
    notes = []
    by_test = {}
    started = True
    for step, outcome in zip(plan.steps, outcomes):
        for note in outcome.notes:
            text = f"before the tests the grader undid a change your code made: {note}"
            if text not in notes:
                notes.append(text)
        if step.kind == "guard":
            started = outcome.completed(step.nonce)
            if not started:
                notes.append(f"the grader could not start: {outcome.ename} {outcome.evalue} "
                             f"({outcome.status})")
        elif step.kind == "student" and (outcome.status != "ok" or outcome.ename):
            problem = (limit_message(outcome.ename, outcome.evalue, limits) or explain(
                outcome.ename, outcome.evalue, status=outcome.status, timeout=timeout)).replace(
                "a test ", "it ")
            notes.append(f"your code in {step.label} did not run cleanly: {problem}")
        if step.kind in ("restore", "test"):
            by_test.setdefault(step.test, []).append((step, outcome))
    tests = []
    for name, points in plan.tests:
        message = "passed"
        for step, outcome in by_test.get(name, []):
            if not started:
                message = "not graded: the grader could not start (see the notes)"
            elif outcome.completed(step.nonce):
                continue
            elif step.kind == "restore" and outcome.ename == "RuntimeError":
                message = outcome.evalue
            else:
                status = outcome.status
                if status == "ok" and not outcome.ename:
                    status = "incomplete"
                message = limit_message(outcome.ename, outcome.evalue, limits,
                                        step.part or "visible") or explain(
                    outcome.ename, outcome.evalue, status=status, part=step.part or "visible",
                    timeout=timeout)
            break
        passed = message == "passed"
        tests.append(TestResult(name, points if passed else 0.0, points, passed, message))
    return tuple(tests), tuple(dict.fromkeys(notes))


def _ungraded(submission, notebook, message, tests=(), sandbox="none", flags=()):
    return NotebookGrade(str(submission), notebook, tuple(tests), (message,), tuple(flags),
                         graded=False, sandbox=sandbox)


def has_id_cell(solution):
    """Whether a solution notebook has the student's id cell (``STUDENT_ID = ...``).

    >>> has_id_cell({"cells": [{"cell_type": "code", "source": "STUDENT_ID = None"}]})
    True
    """
    return any(cell.get("cell_type") == "code" and coursework.cell_role(cell) != "solution"
               and binds_id(cell.get("source", "")) for cell in solution.get("cells", []))


def grading_course(solution):
    """Return the course a solution's worlds are seeded with: the one its world cell names.

    The world cell (``world = student_world(STUDENT_ID, course="ivr")``) runs from the
    solution in the grading kernel, so the grader's world and the kernel's agree; where no
    cell names a course, :data:`ivrkit.coursework.DEFAULT_COURSE`.

    >>> cell = {"cell_type": "code", "source": "world = student_world(STUDENT_ID, course='c1')"}
    >>> grading_course({"cells": [cell]})
    'c1'
    """
    for cell in solution.get("cells", []):
        if cell.get("cell_type") == "code":
            course = coursework.course_in_source(cell.get("source", ""))
            if course is not None:
                return coursework.course_name(course)
    return coursework.course_name(None)


def _read(submission):
    """``(notebook, None)``, or ``(None, the error)`` for a file that is not a notebook."""
    try:
        return coursework.read_notebook(submission), None
    except Exception as error:  # noqa: BLE001 - any unreadable file is the student's
        return None, error


def identify_file(submission, notebook_name, *, class_list=None):
    """Return whose a submission is (:func:`ivrkit.grading.identity.identify`), an unreadable
    one by its path alone.

    Nothing of the student's runs: the command calls this before any kernel starts, to check
    the marks file against who handed in what.

    >>> identify_file("s1_01_x.ipynb", "01_x").student_id  # no such file: the name says
    's1'
    """
    notebook, _ = _read(submission)
    return identify(submission, notebook if notebook is not None else {}, notebook_name,
                    class_list=class_list)


def grade_submission(submission, solutions="solutions", *, timeout=300.0,
                     kernel_name="python3", sandbox="auto", limits=None, class_list=None):
    """Grade one submission: run it in a fresh kernel with its solution notebook's tests.

    Parameters
    ----------
    submission : str or pathlib.Path
        The student's ``.ipynb`` (only read, never modified).
    solutions : str or pathlib.Path
        The folder of solution notebooks.
    timeout : float, seconds
        How long one cell or test may run.
    kernel_name : str
        The Jupyter kernel to grade in.
    sandbox : {"auto", "bubblewrap", "none"}
        Where the kernel runs (:mod:`ivrkit.grading.sandbox`); ``"auto"``: in bubblewrap
        where it works here, else unsandboxed. ``NotebookGrade.sandbox`` says which.
    limits : ivrkit.grading.sandbox.Limits, optional
        The sandbox's memory, process and file limits; :class:`Limits` () by default.
    class_list : sequence of str, optional
        The class's ids (``--class-list``): the submission is graded as the listed id it
        names, and one that names none is kept apart: flagged, not graded.

    Returns
    -------
    NotebookGrade
        ``graded`` is False when no solution matches, the submission is kept apart, or the
        grader itself failed. Its tests
        ran in the world of the student the submission names (:mod:`ivrkit.grading.identity`);
        ``world`` and ``world_key`` say which.

    Raises
    ------
    ivrkit.grading.sandbox.SandboxError
        If ``sandbox="bubblewrap"`` and bubblewrap cannot run here.

    >>> grade_submission("mine.ipynb", "no/such/folder").notes
    ("solutions must be a folder of solution notebooks, got 'no/such/folder'",)
    """
    submission, solutions = Path(submission), Path(solutions)
    kind, _ = choose_sandbox(sandbox)
    if not solutions.is_dir():
        return _ungraded(submission, "", f"solutions must be a folder of solution notebooks, "
                                         f"got '{solutions}'", sandbox=kind)
    try:
        solution_path = match_solution(submission, sorted(solutions.glob("*.ipynb")))
        solution = coursework.read_notebook(solution_path)
    except ValueError as error:
        return _ungraded(submission, "", str(error), sandbox=kind)
    name = solution_path.stem
    notebook, error = _read(submission)
    identity = identify(submission, notebook if notebook is not None else {}, name,
                        class_list=class_list)
    if identity.kept_apart:  # credited to no one, so graded in no one's world
        return _ungraded(submission, name, "not graded: the submission names no student id of "
                         "the class list (see the flags)", sandbox=kind, flags=identity.flags)
    if notebook is None:  # an unreadable file is the student's: it earns nothing
        message = f"your notebook could not be read ({type(error).__name__}: {error})"
        tests = [TestResult(coursework.grade_id(cell), 0.0, coursework.cell_points(cell), False,
                            message)
                 for cell in solution.cells if coursework.cell_role(cell) == "test"]
        return NotebookGrade(str(submission), name, tuple(tests), (message,), identity.flags,
                             answers=manual_answers(solution), option=is_option(solution),
                             sandbox=kind, student_id=identity.student_id)
    # Hidden from the kernel: the solutions, the submission's own folder (it gets a copy), and
    # the grader's home, working folder and repository (hidden_paths adds those).
    walls = Sandbox(kind, limits or Limits(),
                    hidden_paths(solutions, solution_path.parent, submission.resolve().parent))
    world = coursework.student_world(None)
    if has_id_cell(solution):  # only then do the notebook's world and the student's id matter
        try:
            # drawn once per process for all the student's notebooks (student_world keeps it)
            world = coursework.student_world(identity.student_id,
                                             course=grading_course(solution))
        except ValueError as error:  # a course name that is not one: the instructor's to fix
            return _ungraded(submission, name, f"no world to grade in: {error}", sandbox=kind)
    else:
        identity = Identity(identity.student_id, identity.source, identity.found)
    return _grade_notebook(submission, notebook, solution, solution_path, timeout, kernel_name,
                           walls, identity, world)


def _grade_notebook(submission, notebook, solution, solution_path, timeout, kernel_name,
                    walls, identity, world):
    from ivrkit.grading.execute import execute  # nbclient and IPython load only when grading
    from ivrkit.grading.plan import assemble

    plan = assemble(solution, notebook, solution_path.name, world=world)
    world_flags = (*identity.flags, *foreign_outputs(notebook, plan.world))
    sources = [step.source for step in plan.steps if step.kind == "student"]
    with tempfile.TemporaryDirectory(prefix="ivrkit-grade-") as scratch:
        folder = Path(scratch) / (submission.resolve().parent.name or "submission")
        folder.mkdir()
        _copy_folder(submission.resolve().parent, folder)
        started = time.perf_counter()
        try:
            outcomes = execute(plan, folder, timeout=timeout, kernel_name=kernel_name,
                               sandbox=walls)
        except Exception as error:  # the kernel could not start: no fault of the student's
            return _ungraded(submission, solution_path.stem,
                             f"grading failed to run ({type(error).__name__}: {error})",
                             sandbox=walls.kind)
        seconds = time.perf_counter() - started
    tests, notes = score(plan, outcomes, timeout=timeout,
                         limits=walls.limits if walls.kind != "none" else None)
    return NotebookGrade(str(submission), solution_path.stem, tests, notes,
                         (*world_flags, *flags(sources)), answers=manual_answers(solution),
                         option=is_option(solution), sandbox=walls.kind,
                         student_id=identity.student_id, world=plan.world.name,
                         world_key=plan.world.key, skipped=len(plan.skipped),
                         seconds=seconds)


def _grade_one(arguments):
    submission, solutions, timeout, kernel_name, sandbox, limits, class_list = arguments
    try:
        return grade_submission(submission, solutions, timeout=timeout, kernel_name=kernel_name,
                                sandbox=sandbox, limits=limits, class_list=class_list)
    except Exception as error:  # one submission's grader failure must not stop the batch
        return _ungraded(submission, "", f"grading failed ({type(error).__name__}: {error})",
                         sandbox=sandbox)


def grade(submissions, solutions="solutions", *, timeout=300.0, jobs=1, kernel_name="python3",
          sandbox="auto", limits=None, class_list=None):
    """Grade submissions, ``jobs`` at a time; return their :class:`NotebookGrade` in order.

    ``sandbox``, ``limits`` and ``class_list`` are :func:`grade_submission`'s; ``"auto"`` is
    settled once for the batch.

    Raises
    ------
    ValueError
        If ``jobs`` is not a positive integer, or ``sandbox`` not a mode.
    ivrkit.grading.sandbox.SandboxError
        If ``sandbox="bubblewrap"`` and bubblewrap cannot run here.

    >>> grade([], jobs=0)
    Traceback (most recent call last):
    ...
    ValueError: jobs must be a positive integer, got 0
    """
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
        raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
    kind, _ = choose_sandbox(sandbox)
    class_list = None if class_list is None else tuple(class_list)
    work = [(str(path), str(solutions), timeout, kernel_name, kind, limits or Limits(),
             class_list) for path in submissions]
    if jobs == 1 or len(work) <= 1:
        return [_grade_one(item) for item in work]
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    # spawn: each worker starts clean, without the parent's event loops or zmq sockets. The jobs
    # use the cores already, so the kernels they start draw their cameras in turn.
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(max_workers=min(jobs, len(work)), mp_context=context,
                             initializer=_render_in_turn) as pool:
        return list(pool.map(_grade_one, work))


def _render_in_turn():
    """In a grading job's process: the kernels it starts draw both cameras in one process."""
    os.environ[PARALLEL_VARIABLE] = "0"
