"""Whose submission it is, and so which world it is graded in, found without running it.

A student's id can come from five places; the grader reads them all, statically (no student
code runs first), and takes the first of, in this order:

1. ``metadata`` — the notebook's ``metadata.ivrkit.student_id`` (written by whoever hands the
   student a notebook of their own, e.g. a class's student kits);
2. ``nbgrader folder`` — ``.../submitted/<id>/<assignment>/<NN_name>.ipynb`` (nbgrader's
   exchange puts each student's files there), or ``.../submitted/<id>/<NN_name>.ipynb``;
3. ``file name`` — the id in the file's name, as learning platforms name downloads
   (:func:`ids_in_name`): ``s1234567_03_angle_estimation.ipynb``, Blackboard's
   ``Coursework_s1234567_attempt_2027-03-01-12-00-00_03_angle_estimation.ipynb``, Moodle's
   ``Ann Lee_4242_assignsubmission_file_s1234567_03_angle_estimation.ipynb``, Canvas's
   ``lee_s1234567_123456_7890_03_angle_estimation.ipynb``, copies ``... (1).ipynb``;
4. ``folder`` — with a class list only, a listed id in the name of the file's folder
   (``class/s1234567/03_angle_estimation.ipynb``);
5. ``id cell`` — the literal the notebook's id cell gives: ``STUDENT_ID = "s1234567"``.

With a class list (:func:`ivrkit.coursework.worlds.read_class_list`), an id is one the list
holds, found wherever it stands in the name, whatever its case; an id that is not on the list
is flagged and ignored, and a submission with no listed id at all is *kept apart*
(``Identity.kept_apart``): flagged and not graded, never graded as someone the file name made
up. Without a class list, a name's id is its one token of letters and digits with at least one
of each (``s1234567``; dates, attempt stamps and platform numbers are digits only, names and
words letters only), or the whole of a one-token prefix (``ann_03_angle_estimation.ipynb``);
a name with two such tokens is ambiguous, flagged, and gives no id. No id at all: the
submission is graded in the original world, and flagged. Ids that disagree: graded under the
first (the metadata's, where there is one), and flagged with all of them.

>>> identify("submitted/s1/03_x/03_x.ipynb", {"metadata": {}, "cells": []}, "03_x").student_id
's1'
"""

import functools
import re
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework.worlds import ID_PATTERN, binds_id, id_in_source

#: The places an id is read from, first first.
SOURCES = ("metadata", "nbgrader folder", "file name", "folder", "id cell")
# What separates the parts of a platform's file name.
_SEPARATOR = re.compile(r"[\s_.,;+@()\[\]{}-]+")
_LETTER, _DIGIT = re.compile(r"[A-Za-z]"), re.compile(r"[0-9]")


@dataclass(frozen=True)
class Identity:
    """The student a submission is graded as.

    Attributes
    ----------
    student_id : str or None
        None when no id was found (the original world).
    source : str
        Where it came from (one of :data:`SOURCES`), or ``"none"``.
    found : tuple of (str, str)
        Every ``(source, id)`` found, in :data:`SOURCES` order.
    flags : tuple of str
        What the instructor should know: no id, ids that disagree, ids that are not ids or
        not on the class list.
    kept_apart : bool
        True when a class list was given and the submission names none of its ids: it is not
        graded (as no one, it cannot be credited to anyone).
    """

    student_id: str | None
    source: str
    found: tuple = ()
    flags: tuple = ()
    kept_apart: bool = False


def _from_metadata(notebook):
    value = notebook.get("metadata", {}).get("ivrkit", {})
    return value.get("student_id") if isinstance(value, dict) else None


def _from_folder(path):
    """``submitted/<id>/<assignment>/<file>`` (nbgrader's exchange), or ``submitted/<id>/<file>``
    (a class's folders laid out by hand)."""
    parts = Path(path).parts
    for depth in (4, 3):
        if len(parts) >= depth and parts[-depth] == "submitted":
            return parts[-depth + 1]
    return None


def _without_notebook(stem, notebook_name):
    """The file name's stem with the notebook's name cut out: what the platform added."""
    match = re.search(rf"(^|[_\-. ]){re.escape(notebook_name)}($|[_\-. ])", stem)
    if not notebook_name or match is None:
        return stem, ""
    return stem[:match.start()], stem[match.end():]


@functools.lru_cache(maxsize=8)
def _listed_pattern(class_list):
    ids = sorted(class_list, key=len, reverse=True)
    return re.compile(r"(?<![A-Za-z0-9])(" + "|".join(map(re.escape, ids)) + r")(?![A-Za-z0-9])",
                      re.IGNORECASE)


def _listed(text, class_list):
    """The class list's ids that ``text`` contains, as the list spells them, in list order."""
    if not class_list:
        return []
    by_case = {student.casefold(): student for student in class_list}
    seen = {by_case[match.group(1).casefold()]
            for match in _listed_pattern(tuple(class_list)).finditer(text)}
    return [student for student in class_list if student in seen]


def ids_in_name(path, notebook_name, class_list=None):
    """Return the student ids a submission's file name holds (more than one: ambiguous).

    Parameters
    ----------
    path : str or Path
        The submission's file.
    notebook_name : str
        The solution notebook it matches, cut out of the name first.
    class_list : sequence of str, optional
        The class's ids; then only those count, wherever they stand and whatever their case.

    Returns
    -------
    list of str

    >>> ids_in_name("Coursework_s1000001_attempt_2027-03-01-12-00-00_01_motion.ipynb",
    ...             "01_motion")
    ['s1000001']
    >>> ids_in_name("lee_S1000001_123456_7890_01_motion (1).ipynb", "01_motion", ["s1000001"])
    ['s1000001']
    >>> ids_in_name("ann_01_motion.ipynb", "01_motion"), ids_in_name("01_motion (1).ipynb",
    ...                                                              "01_motion")
    (['ann'], [])
    """
    before, after = _without_notebook(Path(path).stem, notebook_name)
    if class_list is not None:
        return _listed(f"{before} {after}", class_list)
    tokens = [token for token in _SEPARATOR.split(f"{before} {after}") if token]
    mixed = list(dict.fromkeys(token for token in tokens if ID_PATTERN.fullmatch(token)
                               and _LETTER.search(token) and _DIGIT.search(token)))
    if mixed:
        return mixed
    whole = before.rstrip("_-. ")
    if whole and not _SEPARATOR.search(whole) and ID_PATTERN.fullmatch(whole):
        return [whole]
    return []


def _from_cell(notebook):
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "code" and binds_id(cell.get("source", "")):
            return id_in_source(cell.get("source", ""))
    return None


def _one(source, values, class_list, flags):
    """The id a source gives, or None; what is wrong with it goes into ``flags``."""
    values = [value for value in values if value not in (None, "")]
    if len(values) > 1:
        flags.append(f"the {source} holds several possible ids {values}; none is taken from it"
                     + ("" if class_list is not None else " (give --class-list ids.txt)"))
        return None
    if not values:
        return None
    value = values[0]
    if not isinstance(value, str) or not ID_PATTERN.fullmatch(value.strip()):
        flags.append(f"the {source} gives {value!r}, which is not a student id; ignored")
        return None
    value = value.strip()
    if class_list is not None:
        listed = _listed(value, class_list)
        if [student.casefold() for student in listed] != [value.casefold()]:
            flags.append(f"the {source} gives {value!r}, which is not on the class list; "
                         f"ignored")
            return None
        return listed[0]
    return value


def identify(path, notebook, notebook_name, *, class_list=None):
    """Return the :class:`Identity` of a submission, read from its path and cells.

    Parameters
    ----------
    path : str or Path
        The submission's file.
    notebook : dict or nbformat.NotebookNode
        Its contents (only read).
    notebook_name : str
        The solution notebook it matches, e.g. ``"05_forward_kinematics"``.
    class_list : sequence of str, optional
        The class's ids (``--class-list``): only those are ids, and a submission that names
        none is kept apart.

    Returns
    -------
    Identity

    >>> nb = {"metadata": {"ivrkit": {"student_id": "s1"}}, "cells": []}
    >>> identity = identify("s2_05_fk.ipynb", nb, "05_fk")
    >>> identity.student_id, identity.flags
    ('s1', ("the submission names different student ids: metadata 's1', file name 's2'; graded as 's1' (the metadata's)",))
    >>> identify("05_fk.ipynb", {"cells": []}, "05_fk").flags
    ('no student id found (metadata ivrkit.student_id, submitted/<id>/ folder, <id>_05_fk.ipynb or the STUDENT_ID cell): graded in the original world',)
    >>> identify("odd/05_fk (1).ipynb", {"cells": []}, "05_fk", class_list=["s1"]).kept_apart
    True
    """
    if class_list is not None:
        class_list = tuple(class_list)
    folder = Path(path).parent.name
    readers = {
        "metadata": lambda: [_from_metadata(notebook)],
        "nbgrader folder": lambda: [_from_folder(path)],
        "file name": lambda: ids_in_name(path, notebook_name, class_list),
        "folder": lambda: _listed(folder, class_list) if class_list is not None else [],
        "id cell": lambda: [_from_cell(notebook)],
    }
    found, flags = [], []
    for source in SOURCES:
        value = _one(source, readers[source](), class_list, flags)
        if value is not None:
            found.append((source, value))
        elif source == "file name" and class_list is not None:  # what would have been taken
            unlisted = ids_in_name(path, notebook_name)
            if unlisted and len(unlisted) <= 3:
                flags.append(f"the file name gives {', '.join(map(repr, unlisted))}, which is "
                             f"not on the class list; ignored")
    if not found:
        if class_list is not None:
            flags.append(f"no student id of the class list found (metadata ivrkit.student_id, "
                         f"submitted/<id>/ folder, the file or folder name, the STUDENT_ID "
                         f"cell): kept apart, not graded; name the file "
                         f"<id>_{notebook_name}.ipynb and grade it again")
            return Identity(None, "none", (), tuple(flags), kept_apart=True)
        flags.append(f"no student id found (metadata ivrkit.student_id, submitted/<id>/ folder, "
                     f"<id>_{notebook_name}.ipynb or the STUDENT_ID cell): graded in the "
                     f"original world")
        return Identity(None, "none", (), tuple(flags))
    source, student_id = found[0]
    if len({value for _, value in found}) > 1:
        named = ", ".join(f"{where} {value!r}" for where, value in found)
        flags.append(f"the submission names different student ids: {named}; graded as "
                     f"{student_id!r} (the {source}'s)")
    return Identity(student_id, source, tuple(found), tuple(flags))


# --- outputs saved from another world --------------------------------------------------------

# How a world shows in text: its repr "World(s1@ivr, key=0123456789ab)", and "world s1@ivr"
# / "world original" in figure captions and table captions.
_WORLD_REPR = re.compile(r"World\((?P<name>[^,()\s]+), key=(?P<key>[0-9a-f]{12})\)")
_WORLD_NAME = re.compile(r"\bworld:? (?P<name>original|[A-Za-z0-9][A-Za-z0-9._-]*@"
                         r"[A-Za-z0-9][A-Za-z0-9._-]*)")


def _output_texts(output):
    if output.get("output_type") == "stream":
        yield _text(output.get("text", ""))
    for mime in ("text/plain", "text/html", "text/markdown", "text/latex"):
        value = output.get("data", {}).get(mime)
        if value is not None:
            yield _text(value)


def _text(value):
    return "".join(value) if isinstance(value, list) else str(value)


def foreign_outputs(notebook, world):
    """Return flags for outputs saved in ``notebook`` that show a world other than ``world``.

    A world shows in saved text outputs by its repr (``World(name, key=...)``) or by a caption's
    ``world NAME``: a submission whose outputs were made in another student's world (or in the
    original one) was run, at least in part, as someone else.

    >>> from ivrkit.world import World
    >>> cell = {"cell_type": "code", "source": "world", "outputs": [{"output_type":
    ...         "execute_result", "data": {"text/plain": "World(s2@ivr, key=0123456789ab)"}}]}
    >>> foreign_outputs({"cells": [cell]}, World.original())  # doctest: +ELLIPSIS
    ('outputs saved in the submission show another world: cell 0 shows s2@ivr (key 0123456789ab); ...',)
    """
    seen = {}
    for index, cell in enumerate(notebook.get("cells", [])):
        for output in cell.get("outputs", []) if cell.get("cell_type") == "code" else []:
            for text in _output_texts(output):
                for match in _WORLD_REPR.finditer(text):
                    if (match["name"], match["key"]) != (world.name, world.key):
                        seen.setdefault((match["name"], match["key"]), index)
                for match in _WORLD_NAME.finditer(text):
                    if match["name"] != world.name:
                        seen.setdefault((match["name"], None), index)
    if not seen:
        return ()
    shown = "; ".join(f"cell {index} shows {name}" + (f" (key {key})" if key else "")
                      for (name, key), index in sorted(seen.items(), key=lambda item: item[1]))
    return (f"outputs saved in the submission show another world: {shown}; it was graded in "
            f"{world.name} (key {world.key})",)
