"""Grading submissions against the solution notebooks' tests (the instructor's side).

``python -m ivrkit grade SUBMISSION.ipynb ... [--solutions DIR] [--out gradebook.csv] [--json]
[--timeout SECONDS] [--jobs N] [--sandbox {auto,bubblewrap,none}] [--memory 3G]`` matches each
submission to its solution notebook by file name (``s1234_03_angle_estimation.ipynb`` ->
``03_angle_estimation``), runs it in a fresh kernel in a temporary copy of its folder, in a
sandbox where there is one, and reports points per test and per notebook. ``--out`` writes
a CSV gradebook atomically, the course totals (``students.csv``, every student of
``--class-list`` out of the course's maximum), a Markdown feedback file per submission and per
student into ``feedback/`` and the grading itself (``grades.json``) beside it;
``--merge json/*.json --out ...`` writes them from the JSON of many such runs, and
``--from grades/ --manual marks.csv`` again with the written answers' marks, without grading.
What can be checked (the solutions, the class list, the marks file) is checked before any
kernel starts (:mod:`ivrkit.grading.command`).
In a notebook, students call :func:`ivrkit.coursework.check_my_work` to run the visible tests.

How a submission is kept from earning points it did not earn
------------------------------------------------------------
1. The tests, hidden ones included, come from the solution notebook, never the submission;
   so does every instructor cell. From the submission only the code of its solution cells
   (matched by ``grade_id``) and the code cells the student added are taken
   (:func:`ivrkit.grading.plan.assemble`). One kernel runs it all, once
   (:func:`ivrkit.grading.execute.execute`).
2. Before the first student cell a guard (:mod:`ivrkit.grading.kernel.guard`, with its own copy of the
   builtins) snapshots numpy, ivrkit,
   builtins and every package the instructor's cells use (module dicts, class methods,
   function code and defaults), ``sys`` hooks, IPython's hooks (custom exception handlers,
   input and AST transformers, events) and the instructor's names (test helpers). Before each
   test and each instructor cell, and each time a function the student defined returns, it
   puts all of that back (:mod:`ivrkit.grading.kernel.calls`); what an instructor cell does is kept.
3. A test counts only if its cell published a fresh random nonce on its last line, its
   kernel reply says ``ok`` and it has no error output: an exception swallowed by a hook, a
   ``sys.exit``, a crash or a timeout all leave the nonce unpublished. What the student's code
   prints is never read; the verdict is reached here, outside the kernel.
4. Results that are objects of the student's own classes are refused (an ``__eq__`` that
   always says True cannot pass a comparison); a graded function that calls the simulator's
   truth itself (``Sim.truth``, pybullet's state getters) fails; a background thread running
   student code fails the tests.
5. The kernel runs in a temporary copy of the folder, the submission is only read, and the
   gradebook and feedback are written last, atomically, so files the student's code writes
   change nothing. Timeouts, ``os._exit`` and crashes cost the step that caused them; a new
   kernel replays the steps before it and grading goes on.
6. What the guard undid is reported in the notes; code that reaches into the interpreter or
   the grader (``set_custom_exc``, ``sys.modules``, ``__code__``, ``ctypes``, ...) is listed in
   ``flags`` for the instructor to review (the gradebook's ``flags`` column). Limit: code
   running in the same process can, in principle, defeat any in-process guard; code written
   to attack this grader is caught by the flags and by an instructor's eye, not by proof.
7. What the kernel can reach outside itself is walled off (:mod:`ivrkit.grading.sandbox`): on
   Linux with bubblewrap it sees only the copy of the submission's folder, Python and the
   kit; not the solutions, the other submissions, the instructor's files or the network; its
   memory, processes and files are limited. Without a sandbox (``--sandbox none``, or no
   bwrap, e.g. on macOS and Windows), every grade says ``"sandbox": "none"``: the kernel ran
   as the instructor, and code that reads the solutions from disk could score.

8. The world the tests run in is the grader's (:mod:`ivrkit.grading.identity`): the student's
   id is read from the submission without running it (metadata, nbgrader folder, file name
   as platforms give it, folder, id cell, in that order; no id or ids that disagree are
   flagged; with a class list only its ids count, and a submission naming none is kept
   apart, not graded), the solution's id cell is
   replaced by that id, the guard keeps the instructor's ``world`` and ``STUDENT_ID`` like
   any instructor name, and before every test the world's key and name are checked against
   the grader's own :class:`ivrkit.World`. Saved outputs that show another world are flagged.

9. The solution's display-only cells (``metadata.ivrkit.display_only``: a figure, a long demo)
   are not run (:mod:`ivrkit.grading.display`): only an instructor's cell can be marked, the
   plan refuses a marked cell whose names a later cell reads, and runs it after all for a
   submission whose own cells need it. Students' cells always run; the marks come from the
   tests, which call the student's functions on fresh inputs.

Modules, in the order a grade is made:

- :mod:`ivrkit.grading.command` — the command line: what is checked before any kernel starts,
  and what a run writes;
- :mod:`ivrkit.grading.course` — the course the solutions make: which notebooks count, what
  each is worth, each student's total (``students.csv``);
- :mod:`ivrkit.grading.grade` — match each submission to its solution and grade it
  (:func:`grade`, :func:`grade_submission`, :func:`match_solution`);
- :mod:`ivrkit.grading.identity` — whose submission it is (platforms' file names, a class
  list), so which world it is graded in;
- :mod:`ivrkit.grading.plan` — the cells one kernel runs (:func:`assemble`), reading them with
  :mod:`ivrkit.grading.names` and leaving out :mod:`ivrkit.grading.display`'s display cells;
- :mod:`ivrkit.grading.execute` — running them in a fresh kernel (nbclient);
- :mod:`ivrkit.grading.sandbox` — the kernel's walls and limits (bubblewrap, control groups);
- :mod:`ivrkit.grading.report` — the gradebook and the feedback files;
- :mod:`ivrkit.grading.manual` — the written answers, marked by hand (``marks.csv``);
- :mod:`ivrkit.grading.merge` — one class's grades from the JSON of many grading jobs, and the
  grades a run keeps (``grades.json``) to merge marks onto without grading again;
- :mod:`ivrkit.grading.kernel` — the guard, sent as text into the grading kernel (standard
  library only).
"""

from ivrkit.grading.grade import grade, grade_submission, match_solution
from ivrkit.grading.report import NotebookGrade, write_feedback, write_gradebook

__all__ = ["NotebookGrade", "grade", "grade_submission", "match_solution", "write_feedback",
           "write_gradebook"]
