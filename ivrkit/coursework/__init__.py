"""Coursework: the notebooks' cells, the release step, and the student's ``check_my_work``.

The student side (the student kit holds these):

- :mod:`ivrkit.coursework.cells` — cells in nbgrader's schema and the marker regions in them;
- :mod:`ivrkit.coursework.release` — solution notebooks to student notebooks
  (``python -m ivrkit release``);
- :mod:`ivrkit.coursework.student` — what the student runs: :func:`check_my_work`;
- :mod:`ivrkit.coursework.answers` — whether a graded function calls the kit's own answer to
  its exercise (``check_my_work`` warns before the grader scores it 0);
- :mod:`ivrkit.coursework.worlds` — the student's world: :func:`student_world` from the
  notebook's ``STUDENT_ID`` and the course;
- :mod:`ivrkit.coursework.stages` — the student's earlier stages reused by later notebooks
  (:func:`student_stage`), with the simulator standing in where one is unfinished;
- :mod:`ivrkit.coursework.scenes` — hard scenes (the arm in front of the target, the box
  touching it) for the notebooks' tests;
- :mod:`ivrkit.coursework.poses` — the spheres of given joint angles, and poses that hide the
  red sphere behind the green one, for the tests of notebooks 02 and 03;
- :mod:`ivrkit.coursework.pipeline` — the student's stages joined into the loop
  (:func:`~ivrkit.coursework.pipeline.joint_angle_observer`), for figures 1–3.

The instructors' side, in the repository's install and never in the student kit: ``kit``
(writes the student kit and its wheel), ``refresh`` (the outputs nbval checks, ``python -m
ivrkit refresh``) and ``references`` (reference answers with the students' signatures, for the
hidden tests).

This package lists the public names of ``cells``, ``release``, ``stages``, ``worlds`` and
``student``; the others work with the simulator, so they are imported where used
(``from ivrkit.coursework import scenes``).

>>> from ivrkit import coursework
>>> coursework.student_source("x = 1\\n### BEGIN SOLUTION\\nx = 2\\n### END SOLUTION")
'x = 1\\n# YOUR CODE HERE\\nraise NotImplementedError()'
"""

from ivrkit.coursework.cells import (CODE_STUB, HIDDEN, MARKDOWN_STUB, SOLUTION, cell_points,
                                     cell_role, check_nbgrader_metadata, describe_cell,
                                     full_source, grade_id, nbgrader_metadata, python_source,
                                     split_regions, student_source, visible_source)
from ivrkit.coursework.release import (ReleaseResult, notebook_text, read_notebook, release,
                                       release_notebook, released_text)
from ivrkit.coursework.stages import Stage, find_student_notebook, student_stage
from ivrkit.coursework.worlds import (DEFAULT_COURSE, ID_NAME, check_student_id,
                                      course_in_source, course_name, id_in_source,
                                      keep_world, student_world)
from ivrkit.coursework.student import (CheckResult, TestResult, check_my_work, explain,
                                       find_notebook)

__all__ = ["CODE_STUB", "DEFAULT_COURSE", "HIDDEN", "ID_NAME", "MARKDOWN_STUB", "SOLUTION",
           "cell_points", "cell_role", "check_my_work", "check_nbgrader_metadata",
           "check_student_id", "CheckResult", "course_in_source", "course_name", "describe_cell", "explain",
           "find_notebook", "find_student_notebook", "full_source", "grade_id", "id_in_source", "keep_world",
           "nbgrader_metadata", "notebook_text", "python_source", "read_notebook", "release",
           "release_notebook", "released_text", "ReleaseResult", "split_regions", "Stage",
           "student_source", "student_stage", "student_world", "TestResult", "visible_source"]
