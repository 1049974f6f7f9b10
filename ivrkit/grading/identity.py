"""Whose submission it is, and so which world it is graded in, found without running it.

A student's id can come from four places; the grader reads them all, statically (no student
code runs first), and takes the first of, in this order:

1. ``metadata`` — the notebook's ``metadata.ivrkit.student_id`` (written by whoever hands the
   student a notebook of their own, e.g. a class's student kits);
2. ``nbgrader folder`` — ``.../submitted/<id>/<assignment>/<NN_name>.ipynb`` (nbgrader's
   exchange puts each student's files there), or ``.../submitted/<id>/<NN_name>.ipynb``;
3. ``file name`` — ``<id>_<NN_name>.ipynb`` (how a learning platform names downloads);
4. ``id cell`` — the literal the notebook's id cell gives: ``STUDENT_ID = "s1234567"``.

No id at all: the submission is graded in the original world, and flagged. Ids that disagree:
graded under the first (the metadata's, where there is one), and flagged with all of them.

>>> identify("submitted/s1/03_x/03_x.ipynb", {"metadata": {}, "cells": []}, "03_x").student_id
's1'
"""

import re
from dataclasses import dataclass
from pathlib import Path

from ivrkit.coursework.worlds import ID_PATTERN, binds_id, id_in_source

#: The places an id is read from, first first.
SOURCES = ("metadata", "nbgrader folder", "file name", "id cell")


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
        What the instructor should know: no id, ids that disagree, ids that are not ids.
    """

    student_id: str | None
    source: str
    found: tuple = ()
    flags: tuple = ()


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


def _from_name(path, notebook_name):
    stem = Path(path).stem
    if notebook_name and stem != notebook_name and stem.endswith(notebook_name):
        prefix = stem[:-len(notebook_name)]
        if prefix[-1:] in "_-. " and prefix.rstrip("_-. "):
            return prefix.rstrip("_-. ")
    return None


def _from_cell(notebook):
    for cell in notebook.get("cells", []):
        if cell.get("cell_type") == "code" and binds_id(cell.get("source", "")):
            return id_in_source(cell.get("source", ""))
    return None


def identify(path, notebook, notebook_name):
    """Return the :class:`Identity` of a submission, read from its path and cells.

    Parameters
    ----------
    path : str or Path
        The submission's file.
    notebook : dict or nbformat.NotebookNode
        Its contents (only read).
    notebook_name : str
        The solution notebook it matches, e.g. ``"05_forward_kinematics"``.

    Returns
    -------
    Identity

    >>> nb = {"metadata": {"ivrkit": {"student_id": "s1"}}, "cells": []}
    >>> identity = identify("s2_05_fk.ipynb", nb, "05_fk")
    >>> identity.student_id, identity.flags
    ('s1', ("the submission names different student ids: metadata 's1', file name 's2'; graded as 's1' (the metadata's)",))
    >>> identify("05_fk.ipynb", {"cells": []}, "05_fk").flags
    ('no student id found (metadata ivrkit.student_id, submitted/<id>/ folder, <id>_05_fk.ipynb or the STUDENT_ID cell): graded in the original world',)
    """
    readers = (lambda: _from_metadata(notebook), lambda: _from_folder(path),
               lambda: _from_name(path, notebook_name), lambda: _from_cell(notebook))
    found, flags = [], []
    for source, read in zip(SOURCES, readers):
        value = read()
        if value is None or value == "":
            continue
        if isinstance(value, str) and ID_PATTERN.fullmatch(value.strip()):
            found.append((source, value.strip()))
        else:
            flags.append(f"the {source} gives {value!r}, which is not a student id; ignored")
    if not found:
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
