"""The observe stage: what vision saw at one tick, checked (:func:`observed_parts`); an observe
stage made of three vision functions (:func:`observe_with`); who runs a stage, for figure titles
(:func:`describe_stage`).

>>> observed_parts({"end_effector": [0, 0, 9], "target": None, "box": None}, "tick 0")[0]
array([0., 0., 9.])
"""

import functools
import sys
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ivrkit.checks import check_array

#: The parts an observation must name, each a (3,) position or None.
OBSERVED = ("end_effector", "target", "box")


def observe_with(locate_spheres, locate_target, locate_box):
    """Return an ``observe`` stage made of three vision functions (yours, or stand-ins).

    Parameters
    ----------
    locate_spheres : callable ``(images, cameras) -> {colour: (3,) or None}``
        Its ``"red"`` is the end effector.
    locate_target, locate_box : callable ``(images, cameras) -> (3,) or None``

    Returns
    -------
    Observer
        Calling it runs the three on the tick's images and returns a dict with
        ``end_effector``, ``target`` and ``box``; its ``label`` says whose each one is.

    Raises
    ------
    TypeError
        If one of them is not callable.

    >>> import ivrkit
    >>> from ivrkit import standins
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     stage = observe_with(standins.sphere_positions(sim), standins.target_position(sim),
    ...                          standins.box_position(sim))
    ...     seen = stage(sim.render(), sim.cameras)
    >>> stage.label
    "the simulator's sphere positions, the simulator's target position, the simulator's box position"
    >>> seen["end_effector"].tolist()
    [0.0, 0.0, 9.0]
    """
    return Observer(locate_spheres, locate_target, locate_box)


@dataclass(frozen=True)
class Observer:
    """An ``observe`` stage made of three vision functions (see :func:`observe_with`)."""

    locate_spheres: object
    locate_target: object
    locate_box: object

    def __post_init__(self):
        for name in ("locate_spheres", "locate_target", "locate_box"):
            value = getattr(self, name)
            if not callable(value):
                raise TypeError(f"{name} must be callable, got {type(value).__name__}")

    def __call__(self, images, cameras):
        spheres = self.locate_spheres(images, cameras)
        if not isinstance(spheres, Mapping) or "red" not in spheres:
            raise TypeError(f"locate_spheres ({describe_stage(self.locate_spheres)}) must "
                            f"return a dict with a 'red' entry, got {type(spheres).__name__}")
        return {"end_effector": spheres["red"], "target": self.locate_target(images, cameras),
                "box": self.locate_box(images, cameras)}

    @property
    def label(self):
        """Whose each function is, for a figure's title."""
        return ", ".join(describe_stage(f) for f in
                         (self.locate_spheres, self.locate_target, self.locate_box))


def labelled(function, label):
    """Return ``function`` with a ``label`` of its own, which :func:`describe_stage` gives.

    For a stage built from a student's functions, such as 06's FK from 05's
    ``fk_function(derive_fk())``, named in figure titles as the student wrote it.

    Parameters
    ----------
    function : callable
    label : str

    Returns
    -------
    Labelled

    Raises
    ------
    TypeError
        If ``function`` is not callable or ``label`` not a str.

    >>> fk = labelled(lambda q: np.zeros(3), "your forward_kinematics (05)")
    >>> describe_stage(fk), fk([0, 0, 0, 0]).tolist()
    ('your forward_kinematics (05)', [0.0, 0.0, 0.0])
    """
    return Labelled(function, label)


@dataclass(frozen=True)
class Labelled:
    """A callable with a label for figure titles (see :func:`labelled`)."""

    function: object
    label: str

    def __post_init__(self):
        if not callable(self.function):
            raise TypeError(f"function must be callable, got {type(self.function).__name__}")
        if not isinstance(self.label, str):
            raise TypeError(f"label must be a str, got {type(self.label).__name__}")

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)


def describe_stage(stage):
    """Return a short text naming a stage: ``"your controller"`` or ``"the kit's observe"``.

    A :class:`ivrkit.coursework.Stage` is yours or the kit's reference, as it says (its
    ``label`` also gives the reason, for a longer note); a stage with a ``label`` of its own (a
    stand-in, an :class:`Observer`) gives that; a :func:`functools.partial` is named after its
    function; a function of ivrkit is the kit's, any other is yours.

    Parameters
    ----------
    stage : callable

    Returns
    -------
    str

    >>> from ivrkit import standins
    >>> def controller(tick):
    ...     return np.zeros(4)
    >>> describe_stage(controller), describe_stage(functools.partial(standins.follower, 1.0))
    ('your controller', "the kit's follower")
    """
    mine, function = getattr(stage, "mine", None), getattr(stage, "function", None)
    if isinstance(mine, bool) and callable(function):  # a coursework Stage: short, no reason
        return f"your {stage.name}" if mine else describe_stage(function)
    label = getattr(stage, "label", None)
    if isinstance(label, str):
        return label
    while isinstance(stage, functools.partial):
        stage = stage.func
    name = getattr(stage, "__name__", None) or type(stage).__name__
    name = "lambda" if name == "<lambda>" else name
    return f"the kit's {name}" if _in_kit(stage) else f"your {name}"


_KIT_FOLDER = Path(__file__).resolve().parents[1]  # ivrkit/


def _in_kit(stage):
    """Whether ``stage`` is written in ivrkit's own files (a doctest or notebook is not)."""
    code = getattr(stage, "__code__", None)
    if code is not None:
        where = code.co_filename
    else:
        module = sys.modules.get(getattr(type(stage), "__module__", ""), None)
        where = getattr(module, "__file__", None) or ""
    if not where or where.startswith("<"):
        return False
    try:
        return Path(where).resolve().is_relative_to(_KIT_FOLDER)
    except (OSError, ValueError):
        return False


def observed_parts(observation, where):
    """``(end_effector, target, box)`` from what an ``observe`` stage returned, each checked.

    ``where`` names the stage and the tick in error messages.

    >>> observed_parts({"end_effector": [0, 0, 9], "target": None, "box": None}, "tick 0")
    (array([0., 0., 9.]), None, None)
    >>> observed_parts({"target": None}, "observe at tick 3")
    Traceback (most recent call last):
    ...
    TypeError: observe at tick 3 returned no 'end_effector' (got dict); return an object with attributes, or a dict with keys, 'end_effector', 'target' and 'box'
    """
    parts = []
    for name in OBSERVED:
        if isinstance(observation, Mapping):
            value = observation.get(name, _MISSING)
        else:
            value = getattr(observation, name, _MISSING)
        if value is _MISSING:
            raise TypeError(f"{where} returned no {name!r} (got {type(observation).__name__}); "
                            f"return an object with attributes, or a dict with keys, "
                            f"'end_effector', 'target' and 'box'")
        parts.append(None if value is None else check_array(f"{where}: {name}", value, (3,)))
    return tuple(parts)


_MISSING = object()


def check_stages(observe, controller, forward_kinematics=None):
    """Raise TypeError if a stage is given (not None) but not callable.

    >>> check_stages(None, 3)
    Traceback (most recent call last):
    ...
    TypeError: controller must be callable, got int
    """
    for name, stage in (("observe", observe), ("controller", controller),
                        ("forward_kinematics", forward_kinematics)):
        if stage is not None and not callable(stage):
            raise TypeError(f"{name} must be callable, got {type(stage).__name__}")
