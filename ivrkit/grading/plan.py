"""Grading, step one: the grading notebook, built from a solution and a submission.

:func:`assemble` merges a submission into its solution notebook. The result follows the
solution's cells in the solution's order:

- the instructor's cells (locked or plain code) come from the solution, but for those it marks
  display-only, which no later cell needs (:mod:`ivrkit.grading.display`): they are left out;
- each solution cell's place takes the student's code from the submission's cell with the same
  ``grade_id`` (every copy, in the submission's order, when the student duplicated it; the
  released stub when they deleted it), followed by the code cells the student added after it;
- the tests come from the solution with their hidden parts; test cells in the submission are
  ignored, whatever they say.

The guard (:mod:`ivrkit.grading.kernel.guard`) starts just before the first student cell; it restores
the world before every test and every instructor cell, and takes in what each instructor cell
did. Every test part ends by publishing a fresh random nonce through the guard.
"""

import secrets
from dataclasses import dataclass

from ivrkit import coursework
from ivrkit.coursework.worlds import ID_NAME, binds_id
from ivrkit.grading import kernel
from ivrkit.grading.display import display_cells, needed
from ivrkit.grading.names import bound_names, imported_modules
from ivrkit.world import World

# What a graded function may not call itself: the simulator's ground truth.
TRUTH_READERS = ("ivrkit.sim:Sim.truth", "ivrkit.sim:Sim.segmentation",
                 "pybullet:getJointState", "pybullet:getJointStates", "pybullet:getLinkState",
                 "pybullet:getLinkStates", "pybullet:getBasePositionAndOrientation")


@dataclass(frozen=True)
class Step:
    """One cell of the grading notebook.

    ``kind`` is ``"instructor"``, ``"student"``, ``"guard"`` (starts the guard), ``"restore"``
    (before a test), ``"test"`` (one part of a test cell), ``"reset"`` and ``"accept"``
    (before and after an instructor cell); ``nonce`` is the verdict the step
    must publish to count as completed; ``test`` and ``part`` name the test (its grade_id) and
    the part (``"visible"`` or ``"hidden"``).
    """

    kind: str
    source: str
    label: str
    test: str = None
    part: str = None
    nonce: str = None
    names: tuple = ()


@dataclass(frozen=True)
class Plan:
    """A grading notebook: its steps, and the tests as ``((grade_id, points), ...)``.

    ``world`` is the :class:`ivrkit.World` its tests run in: the one given to :func:`assemble`
    when the solution has an id cell (``STUDENT_ID = ...``), else the original. ``skipped``
    labels the solution's display-only cells left out (:mod:`ivrkit.grading.display`).
    """

    steps: tuple
    tests: tuple
    world: object = None
    skipped: tuple = ()

    def __repr__(self):
        return f"Plan({len(self.steps)} steps, {len(self.tests)} tests)"


# --- assembling ---------------------------------------------------------------------------------

def _test_parts(source, where):
    """Split a test cell into its visible and hidden parts, when they sit at top level."""
    regions = coursework.split_regions(source, where)
    if any(indent for kind, indent, _ in regions if kind):
        return [("visible", coursework.full_source(source, where))]
    parts = [("hidden" if kind else "visible", "\n".join(body)) for kind, _, body in regions]
    return [(part, text) for part, text in parts if text.strip()] or [("visible", "pass")]


def kit_answers(cell):
    """Return the kit functions a solution cell's exercise must not call (its ``metadata``).

    A graded solution cell names, in ``metadata["ivrkit"]["kit_answers"]``, the kit's own
    implementations of its exercise's method (dotted names such as
    ``"ivrkit.vision.intersect_rays"``, or ``"module:qualified.name"``). The student's functions
    defined in that cell score nothing on it when they reach one of them.

    >>> import nbformat
    >>> cell = nbformat.v4.new_code_cell("def f(): pass")
    >>> cell.metadata["ivrkit"] = {"kit_answers": ["ivrkit.vision.intersect_rays"]}
    >>> kit_answers(cell)
    ['ivrkit.vision.intersect_rays']
    >>> kit_answers(nbformat.v4.new_code_cell(""))
    []
    """
    listed = cell.get("metadata", {}).get("ivrkit", {}).get("kit_answers", [])
    if not isinstance(listed, list) or not all(isinstance(n, str) and n for n in listed):
        raise ValueError(f"metadata ivrkit.kit_answers must be a list of dotted names, "
                         f"got {listed!r}")
    return list(listed)


def refused_answers(cell):
    """Return every function a solution cell's exercise must not call: its :func:`kit_answers`,
    then its ``metadata["ivrkit"]["simulator_answers"]``.

    The simulator's answers are the student kit's own ways to the exercise's result, which the
    kit needs to set the work (01's ``Camera.project``, the renderer's projection, for
    ``project_point``); they are refused like the reference's answers, but are not answers the
    kit holds of the exercise's method.

    >>> import nbformat
    >>> cell = nbformat.v4.new_code_cell("def f(): pass")
    >>> cell.metadata["ivrkit"] = {"kit_answers": ["a.f"], "simulator_answers": ["b.g"]}
    >>> refused_answers(cell)
    ['a.f', 'b.g']
    """
    listed = cell.get("metadata", {}).get("ivrkit", {}).get("simulator_answers", [])
    if not isinstance(listed, list) or not all(isinstance(n, str) and n for n in listed):
        raise ValueError(f"metadata ivrkit.simulator_answers must be a list of dotted names, "
                         f"got {listed!r}")
    return kit_answers(cell) + list(listed)


def _classify(submission, solution_roles, instructor_sources):
    """Map the submission's code cells: grade_id -> [sources]; anchor -> [extra sources]."""
    answers, extras, anchor = {}, {}, None
    for cell in submission.cells:
        if cell.get("cell_type") != "code":
            continue
        gid = coursework.grade_id(cell)
        source = cell.get("source", "")
        if gid in solution_roles:
            if solution_roles[gid] == "solution":
                answers.setdefault(gid, []).append(source)
            anchor = gid
        elif source.strip() in instructor_sources:
            anchor = instructor_sources[source.strip()]
        elif source.strip():
            extras.setdefault(anchor, []).append(source)
    return answers, extras


def assemble(solution, submission, notebook_name="notebook", *, world=None):
    """Return the :class:`Plan` that grades ``submission`` against ``solution``.

    Parameters
    ----------
    solution, submission : nbformat.NotebookNode
        The solution notebook (the source of every test) and the student's notebook.
    notebook_name : str
        The solution's name, for messages.
    world : ivrkit.World, optional
        The world to grade in (the grader's choice, from the student's id); the original by
        default. The solution's id cell (``STUDENT_ID = None``) is replaced by the grader's
        id, and before every test the grader checks that the instructor's
        ``world`` is still that world (:func:`world_check`).

    Raises
    ------
    ValueError
        If the solution notebook's markers or metadata are broken.

    >>> import nbformat
    >>> sol = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("assert True")])
    >>> sol.cells[0].metadata["nbgrader"] = {"grade": True, "solution": False, "locked": True,
    ...                                      "points": 1, "grade_id": "t", "schema_version": 3}
    >>> [step.kind for step in assemble(sol, nbformat.v4.new_notebook()).steps]
    ['guard', 'restore', 'test']
    """
    coursework.check_nbgrader_metadata(solution, notebook_name)
    display = set(display_cells(solution, notebook_name))
    roles = {coursework.grade_id(c): coursework.cell_role(c) for c in solution.cells
             if coursework.grade_id(c)}
    released = coursework.release_notebook(solution, notebook_name)
    instructor_sources = {}
    for index, cell in enumerate(released.cells):
        if cell.cell_type == "code" and coursework.cell_role(cell) in ("plain", "locked"):
            key = coursework.grade_id(cell) or f"cell {index}"
            instructor_sources.setdefault(cell.source.strip(), key)
    answers, extras = _classify(submission, roles, instructor_sources)
    student_names, imports, answers_of = set(), set(), {}
    guard = f"_ivrkit_guard_{secrets.token_hex(8)}"
    steps, tests = [], []

    def add_student(key, sources, label):
        steps.extend(Step("student", source, label) for source in sources)
        steps.extend(Step("student", source, f"a cell you added after {label}")
                     for source in extras.get(key, []))

    add_student(None, [], "the top of the notebook")
    for index, (cell, student_cell) in enumerate(zip(solution.cells, released.cells)):
        if cell.cell_type != "code":
            continue
        where = coursework.describe_cell(notebook_name, index, cell)
        gid = coursework.grade_id(cell)
        role = coursework.cell_role(cell)
        label = f"cell {gid!r}" if gid else f"cell {index}"
        if role == "solution":
            names = bound_names(coursework.full_source(cell.source, where))
            student_names |= names
            listed = refused_answers(cell)
            if listed:
                answers_of.update({name: (gid, listed) for name in names})
            add_student(gid, answers.get(gid, [student_cell.source]), label)
        elif role == "test":
            source = coursework.full_source(cell.source, where)
            imports |= imported_modules(source)
            tests.append((gid, coursework.cell_points(cell)))
            steps.append(Step("restore", f"{guard}.restore()", label, test=gid))
            for part, text in _test_parts(cell.source, where):
                steps.append(Step("test", text, label, test=gid, part=part,
                                  names=tuple(sorted(bound_names(text)))))
            add_student(gid, [], label)
        else:
            source = coursework.full_source(cell.source, where)
            steps.append(Step("display" if index in display else "instructor", source, label,
                              names=tuple(sorted(bound_names(source)))))
            add_student(gid or f"cell {index}", [], label)
    steps, skipped = _without_display(steps)
    imports |= set().union(*(imported_modules(s.source) for s in steps if s.kind == "instructor"))
    first = next((i for i, s in enumerate(steps) if s.kind in ("student", "restore")),
                 len(steps))
    steps.insert(first, Step("guard", _guard_source(guard, imports, student_names, answers_of),
                             "the grader's set-up"))
    world = World.original() if world is None else world
    if not any(step.kind == "instructor" and binds_id(step.source) for step in steps):
        world = World.original()  # a notebook without an id cell runs in the original world
    else:
        steps = _in_world(steps, world)
    return Plan(tuple(_finish(steps, first, guard)), tuple(tests), world, skipped)


def _without_display(steps):
    """Drop the display-only cells no running cell needs; return ``(steps, their labels)``.

    A display cell that binds a name a running cell reads (a student's cell, most likely: the
    solution's own cells were checked by :func:`ivrkit.grading.display.display_cells`) runs.
    """
    keyed = [(index if step.kind == "display" else None, step.source)
             for index, step in enumerate(steps)]
    display = {index for index, step in enumerate(steps) if step.kind == "display"}
    run = needed(keyed, display)
    kept = [Step("instructor", step.source, step.label, names=step.names) if index in run
            else step for index, step in enumerate(steps)]
    return ([step for step in kept if step.kind != "display"],
            tuple(step.label for step in kept if step.kind == "display"))


def id_source(world):
    """Return the code the grader runs in place of the solution's id cell, for ``world``.

    A student's world comes with it, already drawn (:func:`ivrkit.coursework.keep_world`): the
    notebook's world cell then takes it instead of drawing it again.

    >>> id_source(World.original())
    'STUDENT_ID = None'
    >>> print(id_source(World.for_student("s1234567", course="ivr"))[:92])
    STUDENT_ID = 's1234567'
    __import__("ivrkit.coursework", fromlist=["keep_world"]).keep_world(
    """
    source = f"{ID_NAME} = {world.student_id!r}"
    if world.student_id is None:
        return source
    return (f'{source}\n__import__("ivrkit.coursework", fromlist=["keep_world"]).keep_world('
            f'{world.to_dict()!r})')


def world_check(world):
    """Return the code, run after each restore, that fails if ``world`` is not the graded one.

    The guard has put the instructor's ``world`` back by then; this catches a world object
    changed in place (``object.__setattr__`` on a frozen dataclass).

    >>> "RuntimeError" in world_check(World.original())
    True
    """
    return (f"if 'world' in dir() and (world.key, world.name) != ({world.key!r}, "
            f"{world.name!r}):\n"
            f"    raise RuntimeError('the world the tests run in was changed: expected "
            f"{world.name} (key {world.key}), got ' + str(world.name) + ' (key ' + "
            f"str(world.key) + '); your code must not change the notebook\\'s world')")


def _in_world(steps, world):
    out = []
    for step in steps:
        if step.kind == "instructor" and binds_id(step.source):
            step = Step("instructor", id_source(world), step.label,
                        names=tuple(sorted({*step.names, ID_NAME})))
        elif step.kind == "restore":
            step = Step("restore", f"{step.source}\n{world_check(world)}", step.label,
                        step.test, step.part, step.nonce, step.names)
        out.append(step)
    return out


def _guard_source(guard, imports, student_names, answers_of):
    runs = "".join(
        f"    exec(compile({kernel.source(name)!r}, "
        f"'<ivrkit {name}>', 'exec'), namespace)\n" for name in kernel.MODULES)
    return (f"def _ivrkit_start_guard():\n"
            # Its own copy of the builtins: student code may replace all() or len() later.
            f"    namespace = {{'__name__': 'ivrkit_grading_guard',\n"
            f"                 '__builtins__': dict(vars(__import__('builtins')))}}\n"
            f"{runs}"
            f"    return namespace['Guard'](get_ipython(), {sorted(imports)!r}, "
            f"{sorted(student_names)!r}, {TRUTH_READERS!r}, {answers_of!r})\n"
            f"{guard} = _ivrkit_start_guard()\n"
            f"del _ivrkit_start_guard")


def _finish(steps, first, guard):
    # After the guard starts, each instructor cell runs in a restored world and what it does
    # is kept; test cells tell the guard the names they bind. Only a cell that reaches its
    # last line publishes its nonce: exceptions, exits and swallowed errors leave it unpublished.
    done = []
    for index, step in enumerate(steps):
        source, nonce = step.source, None
        if index > first and step.kind == "instructor":
            done.append(Step("reset", f"{guard}.restore()", step.label))
            done.append(step)
            done.append(Step("accept", f"{guard}.accept({list(step.names)!r})", step.label))
            continue
        if index > first and step.kind == "test":
            source += f"\n{guard}.record({list(step.names)!r})"
        if step.kind in ("guard", "restore", "test"):
            nonce = secrets.token_hex(16)
            source += f"\n{guard}.verdict({nonce!r})"
        done.append(Step(step.kind, source, step.label, step.test, step.part, nonce,
                         step.names))
    return done
