"""The student's world in the notebooks: whose id, which course, and the :class:`ivrkit.World`.

Every notebook opens with the student's id cell::

    STUDENT_ID = None   # your student id as a string, e.g. "s1234567"

and builds its simulator, signals, table and tests from
``world = student_world(STUDENT_ID, course="ivr")``. ``None`` is the report's own world
(:meth:`ivrkit.World.original`); an id is that student's seeded world
(:meth:`ivrkit.World.for_student`), the same on every machine.

The course seeds the worlds too (a new course name, new worlds for everyone). It is written in
the notebooks' world cell, so that the student's kernel and the grader read the same one: the
grader takes it from the solution notebook's world cell (:func:`course_in_source`), never from
the submission. :data:`DEFAULT_COURSE` where no course is given.

The id is read here statically as well (:func:`id_in_source`): the grader learns it from a
submission's id cell without running any of the student's code.

>>> student_world(None).name
'original'
>>> id_in_source('STUDENT_ID = "s1234567"  # mine')
's1234567'
"""

import ast
import re

from ivrkit.world import World

#: The course name where no ``course=`` is given.
DEFAULT_COURSE = "ivr"
#: The name of the notebooks' id variable.
ID_NAME = "STUDENT_ID"
#: What a student id or a course name may be: letters, digits, ``.``, ``_`` and ``-``.
ID_PATTERN = re.compile(r"[A-Za-z0-9][A-Za-z0-9._-]{0,63}")


def check_student_id(name, value):
    """Return ``value`` if it is None or a student id (:data:`ID_PATTERN`), else raise.

    Raises
    ------
    TypeError
        If it is neither None nor a string.
    ValueError
        If the string is not an id.

    >>> check_student_id("student_id", "s1234567")
    's1234567'
    >>> check_student_id("student_id", "s 1")
    Traceback (most recent call last):
    ...
    ValueError: student_id must be letters, digits, '.', '_' or '-' (at most 64, starting with a letter or digit), got 's 1'
    """
    if value is None:
        return None
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string such as \"s1234567\" or None, got "
                        f"{type(value).__name__} {value!r}")
    if not ID_PATTERN.fullmatch(value):
        raise ValueError(f"{name} must be letters, digits, '.', '_' or '-' (at most 64, starting "
                         f"with a letter or digit), got {value!r}")
    return value


def course_name(course=None):
    """Return the course the worlds are seeded with: ``course``, or :data:`DEFAULT_COURSE`.

    Raises
    ------
    ValueError
        If ``course`` is not a name (:data:`ID_PATTERN`).

    >>> course_name("ivr-2027"), course_name()
    ('ivr-2027', 'ivr')
    """
    return check_student_id("course", DEFAULT_COURSE if course is None else course)


#: The worlds drawn or handed over in this process, by (student id, course).
_KEPT = {}


def student_world(student_id=None, *, course=None):
    """Return the world of the student ``student_id`` in ``course``; None: the report's world.

    Parameters
    ----------
    student_id : str or None
        The student's id, as the notebook's ``STUDENT_ID`` cell gives it.
    course : str, optional
        The course (:func:`course_name`); :data:`DEFAULT_COURSE` by default.

    Returns
    -------
    ivrkit.World

    Raises
    ------
    TypeError, ValueError
        If ``student_id`` or ``course`` is not an id (:func:`check_student_id`).

    >>> student_world() == World.original()
    True
    """
    student_id = check_student_id("student_id", student_id)
    if student_id is None:
        return World.original()
    course = course_name(course)
    if (student_id, course) not in _KEPT:
        _KEPT[student_id, course] = World.for_student(student_id, course=course)
    return _KEPT[student_id, course]


def keep_world(world):
    """Hand over a world already drawn: :func:`student_world` returns it from now on, in this
    process, for its student and course, without drawing it again.

    Drawing a world takes about half a second; the grader draws each student's once and hands
    it to every notebook's kernel this way. Each test still checks that the notebook's
    ``world`` is the grader's (its :attr:`ivrkit.World.key`).

    Parameters
    ----------
    world : ivrkit.World or dict
        A student's world, or its :meth:`ivrkit.World.to_dict`.

    Raises
    ------
    TypeError, ValueError
        If ``world`` is not a world, or is the original (it has no student).

    >>> world = World.for_student("s1234567", course="ivr")
    >>> keep_world(world.to_dict())
    >>> student_world("s1234567", course="ivr") is student_world("s1234567", course="ivr")
    True
    """
    if isinstance(world, dict):
        world = World.from_dict(world)
    if not isinstance(world, World):
        raise TypeError(f"world must be an ivrkit.World or its to_dict(), got "
                        f"{type(world).__name__}")
    if world.student_id is None:
        raise ValueError("world must be a student's world, got the original")
    _KEPT[world.student_id, world.course] = world


def id_in_source(source):
    """Return the id a cell assigns to ``STUDENT_ID`` as a literal, read without running it.

    Returns None when the cell assigns None, assigns no literal string, or does not parse.

    >>> id_in_source("STUDENT_ID = None"), id_in_source("STUDENT_ID = input()")
    (None, None)
    """
    try:
        tree = ast.parse(_plain(source))
    except SyntaxError:
        return None
    found = None
    for node in tree.body:
        if (isinstance(node, ast.Assign) and len(node.targets) == 1
                and isinstance(node.targets[0], ast.Name) and node.targets[0].id == ID_NAME):
            value = node.value
            found = (value.value.strip() if isinstance(value, ast.Constant)
                     and isinstance(value.value, str) else None)
    return found or None


def course_in_source(source):
    """Return the course a cell's ``student_world(..., course="...")`` call names, or None.

    >>> course_in_source('world = student_world(STUDENT_ID, course="ivr-2027")')
    'ivr-2027'
    """
    try:
        tree = ast.parse(_plain(source))
    except SyntaxError:
        return None
    for node in ast.walk(tree):
        if isinstance(node, ast.Call) and getattr(node.func, "id", getattr(
                node.func, "attr", None)) == "student_world":
            for keyword in node.keywords:
                if (keyword.arg == "course" and isinstance(keyword.value, ast.Constant)
                        and isinstance(keyword.value.value, str)):
                    return keyword.value.value
    return None


def binds_id(source):
    """Whether a cell assigns ``STUDENT_ID`` at top level (the notebook's id cell).

    >>> binds_id("STUDENT_ID = None"), binds_id("x = STUDENT_ID")
    (True, False)
    """
    try:
        tree = ast.parse(_plain(source))
    except SyntaxError:
        return False
    return any(isinstance(node, ast.Assign) and any(
        isinstance(target, ast.Name) and target.id == ID_NAME for target in node.targets)
        for node in tree.body)


def _plain(source):
    return "\n".join(line for line in source.splitlines()
                     if not line.lstrip().startswith(("%", "!")))


def notebook_for_student(nb, student_id):
    """Return a copy of a student notebook with ``student_id`` written in: id cell and metadata.

    The id cell's ``STUDENT_ID = None`` becomes ``STUDENT_ID = "<id>"``, and the notebook's
    ``metadata.ivrkit.student_id`` says it too (the grader reads it first). Nothing else changes.

    Parameters
    ----------
    nb : nbformat.NotebookNode
        A released notebook.
    student_id : str

    Returns
    -------
    nbformat.NotebookNode

    Raises
    ------
    ValueError
        If ``student_id`` is not an id, or the notebook has no id cell.

    >>> import nbformat
    >>> nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("STUDENT_ID = None  # id")])
    >>> mine = notebook_for_student(nb, "s1234567")
    >>> mine.cells[0].source, mine.metadata["ivrkit"]["student_id"]
    ('STUDENT_ID = "s1234567"  # id', 's1234567')
    """
    import copy

    student_id = check_student_id("student_id", student_id)
    if student_id is None:
        raise ValueError("student_id must be a student id for a notebook of their own, got None")
    nb = copy.deepcopy(nb)
    cells = [cell for cell in nb.cells if cell.cell_type == "code" and binds_id(cell.source)]
    if not cells:
        raise ValueError(f"the notebook must have an id cell ({ID_NAME} = None), got none")
    cells[0].source = re.sub(rf"^{ID_NAME}\s*=\s*None", f'{ID_NAME} = "{student_id}"',
                             cells[0].source, count=1, flags=re.M)
    nb.metadata.setdefault("ivrkit", {})["student_id"] = student_id
    return nb


def read_class_list(path):
    """Read a class list: one student id a line; blank lines and ``#`` comments are skipped.

    Raises
    ------
    ValueError
        If a line is not an id, or an id comes twice; the message names the line.

    >>> import tempfile
    >>> with tempfile.NamedTemporaryFile("w", suffix=".txt", delete=False) as stream:
    ...     _ = stream.write("s1234567\\n# the tutor\\ns7654321  # late\\n")
    >>> read_class_list(stream.name)
    ['s1234567', 's7654321']
    """
    ids, seen = [], {}
    with open(path, encoding="utf-8") as stream:
        for number, line in enumerate(stream, 1):
            text = line.split("#", 1)[0].strip()
            if not text:
                continue
            try:
                check_student_id(f"{path}, line {number}", text)
            except ValueError as error:
                raise ValueError(str(error)) from None
            if text in seen:
                raise ValueError(f"{path}, line {number}: {text!r} is on line {seen[text]} too")
            seen[text] = number
            ids.append(text)
    return ids
