"""The student's stages joined into the loop: images -> 3-D positions -> joint angles or control.

Notebook 03 draws figures 1–3 from the student's whole pipeline: their ``locate_spheres``
(notebook 02, loaded with :func:`ivrkit.coursework.student_stage`, or the simulator's in its
place) and their ``joint_angles``. :func:`joint_angle_observer` makes the two one ``observe=``
for :func:`ivrkit.recorder.record_motion`, passing each tick's estimate to the next as
``previous``, and :func:`located_spheres` gives the recorded sphere positions back tick by tick
in the form the stages take (``dict colour -> (3,) or None``). Notebooks 06 and 07 close the
loop on the student's vision: :func:`vision_stage` is the ``observe=`` of
:func:`ivrkit.loop.follow_target` made of their ``locate_spheres`` (02) and ``locate_target``
(04).

>>> import ivrkit
>>> from ivrkit import standins
>>> from ivrkit.recorder import record_motion
>>> with ivrkit.Sim(image_size=32) as sim:
...     observe = joint_angle_observer(standins.sphere_positions(sim), standins.joint_angles(sim))
...     recording = record_motion(sim, 0.3, observe=observe, progress=False)
>>> sorted(recording.observed)
['blue', 'green', 'joints', 'red', 'yellow']
>>> recording.observed["joints"].shape
(3, 3)
"""

import numpy as np

from ivrkit import geometry, loop, standins
from ivrkit.coursework.stages import student_stage


def joint_angle_observer(locate_spheres, joint_angles):
    """One ``observe=`` for :func:`ivrkit.recorder.record_motion` from two pipeline stages.

    Every tick: ``spheres = locate_spheres(images, cameras)``, then
    ``q = joint_angles(spheres, previous=...)`` with the previous tick's estimate (None on the
    first tick, and after a tick whose estimate was not finite).

    Parameters
    ----------
    locate_spheres : callable (images, cameras) -> dict str -> (3,) float or None
        As notebook 02's ``locate_spheres`` (the student's :class:`ivrkit.coursework.Stage`,
        or a stand-in of :mod:`ivrkit.standins`).
    joint_angles : callable (spheres, *, previous) -> (3,) float, radians
        As notebook 03's ``joint_angles``.

    Returns
    -------
    callable (images, cameras) -> dict str -> array or None
        ``"joints"``: the ``(3,)`` estimate of q2, q3, q4 (None if it is not three numbers);
        ``"yellow"``, ``"blue"``, ``"green"``, ``"red"``: the located centres (None where
        ``locate_spheres`` gave none), which the recording stores as NaN rows.

    Raises
    ------
    TypeError
        If a stage is not callable. What a stage raises while the loop runs is not caught:
        the traceback points at the student's code.

    >>> observe = joint_angle_observer(lambda images, cameras: {}, lambda spheres, previous: None)
    >>> observe(None, None)["joints"] is None
    True
    """
    for name, stage in (("locate_spheres", locate_spheres), ("joint_angles", joint_angles)):
        if not callable(stage):
            raise TypeError(f"{name} must be callable, got {type(stage).__name__}")
    previous = None

    def observe(images, cameras):
        nonlocal previous
        spheres = locate_spheres(images, cameras)
        estimate = _three_numbers(joint_angles(spheres, previous=previous))
        previous = estimate if estimate is not None and np.all(np.isfinite(estimate)) else None
        located = {colour: _position(spheres, colour) for colour in geometry.SPHERE_COLOURS}
        return {"joints": estimate, **located}

    return observe


def _three_numbers(value):
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return array if array.shape == (3,) else None


def _position(spheres, colour):
    value = spheres.get(colour) if isinstance(spheres, dict) else None
    if value is None:
        return None
    try:
        array = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        return None
    return array if array.shape == (3,) else None


def located_spheres(recording):
    """The sphere positions an observer recorded, one ``dict colour -> (3,) or None`` per tick.

    Parameters
    ----------
    recording : ivrkit.recorder.Recording
        Made with an observer from :func:`joint_angle_observer` (its ``observed`` holds
        ``"yellow"``, ``"blue"``, ``"green"`` and ``"red"``).

    Returns
    -------
    list of dict str -> (3,) float or None
        NaN rows (nothing located) become None.

    Raises
    ------
    ValueError
        If the recording holds no sphere positions.

    >>> from types import SimpleNamespace
    >>> recording = SimpleNamespace(observed={c: np.zeros((2, 3)) for c in geometry.SPHERE_COLOURS})
    >>> recording.observed["red"][1] = np.nan
    >>> [spheres["red"] for spheres in located_spheres(recording)]
    [array([0., 0., 0.]), None]
    """
    missing = [c for c in geometry.SPHERE_COLOURS if c not in recording.observed]
    if missing:
        raise ValueError(f"recording.observed must hold the sphere positions "
                         f"{geometry.SPHERE_COLOURS}, got no {missing}")
    ticks = len(recording.observed[geometry.SPHERE_COLOURS[0]])
    return [{colour: None if np.isnan(recording.observed[colour][tick]).any()
             else recording.observed[colour][tick].copy() for colour in geometry.SPHERE_COLOURS}
            for tick in range(ticks)]



def vision_stage(sim, *, folder=None):
    """The ``observe=`` of :func:`ivrkit.loop.follow_target` made of the student's vision.

    The end effector (the red sphere) from their ``locate_spheres`` of notebook 02, the target
    from their ``locate_target`` of notebook 04 (with their ``closest_point`` of 02 inside it),
    each loaded with :func:`ivrkit.coursework.student_stage` in ``sim``'s world, or the
    simulator's where theirs is missing or unfinished; the box's position is the simulator's
    (no notebook locates it). The stage's ``label`` says whose each one is.

    Parameters
    ----------
    sim : ivrkit.Sim
        The simulator the loop runs in: the stand-ins read its truth, and the student's
        notebooks run in its world.
    folder : str or pathlib.Path, optional
        Where to look for the notebooks (:func:`ivrkit.coursework.student_stage`'s).

    Returns
    -------
    ivrkit.loop.Observer

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     observe = vision_stage(sim, folder="/")
    >>> observe.label.split(", ")   # no notebooks in "/": the simulator's stand in for each
    ["the simulator's sphere positions", "the simulator's target position", "the simulator's box position"]
    """
    world = sim.world
    closest_point = student_stage("02_reconstruction", "closest_point", folder=folder,
                                  reference=standins.ray_target(sim), world=world)
    return loop.observe_with(
        student_stage("02_reconstruction", "locate_spheres", folder=folder,
                      reference=standins.sphere_positions(sim), world=world),
        student_stage("04_target_detection", "locate_target", folder=folder,
                      reference=standins.target_position(sim), world=world,
                      uses={"closest_point": closest_point}),
        standins.box_position(sim))
