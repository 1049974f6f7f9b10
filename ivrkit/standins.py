"""Stand-ins from the simulator, for an earlier stage a student has not finished.

Later notebooks reuse a student's earlier functions (:func:`ivrkit.coursework.student_stage`).
Where one is missing or unfinished, what stands in for it comes from the simulator, never from
an answer: the spheres', target's and box's positions from ``sim.truth()``, the joint angles
from its joint states, the end effector and the Jacobian from pybullet's link states and
``pybullet.calculateJacobian``, a follower from pybullet's inverse kinematics
(:mod:`ivrkit.world.arm`). Each is a :class:`StandIn`: it is called like the student's function
and says what it is (:attr:`StandIn.label`, for figure titles: "the simulator's ...").

Those that read the simulator's truth are made for one open :class:`ivrkit.Sim`
(``sphere_positions(sim)``); the others need none (``end_effector``, ``jacobian``,
``follower()``).

>>> import ivrkit
>>> with ivrkit.Sim(image_size=32) as sim:
...     locate = sphere_positions(sim)
...     found = locate(sim.render(), sim.cameras)
>>> locate.label, [round(float(v), 2) for v in found["red"]]
("the simulator's sphere positions", [0.0, 0.0, 9.0])
"""

from dataclasses import dataclass

import numpy as np

from ivrkit.world import arm


@dataclass(frozen=True)
class StandIn:
    """A function standing in for a student's, with what it is.

    Attributes
    ----------
    function : callable
    label : str
        For figure titles: ``"the simulator's sphere positions"``.

    >>> StandIn(abs, "the simulator's abs")(-2)
    2
    """

    function: object
    label: str

    def __call__(self, *args, **kwargs):
        return self.function(*args, **kwargs)

    @property
    def __name__(self):
        return self.label

    def __repr__(self):
        return f"StandIn({self.label})"


def sphere_positions(sim):
    """For ``locate_spheres(images, cameras)``: the four spheres' centres in ``sim`` now.

    Parameters
    ----------
    sim : ivrkit.Sim

    Returns
    -------
    StandIn
        ``(images, cameras) -> dict of str -> (3,) float, m`` (``sim.truth().spheres``; the
        images and cameras are not looked at).
    """
    return StandIn(lambda images, cameras: sim.truth().spheres,
                   "the simulator's sphere positions")


def target_position(sim):
    """For ``locate_target(images, cameras)``: the orange sphere's centre in ``sim`` now, m.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     print(target_position(sim)(None, None).shape)
    (3,)
    """
    return StandIn(lambda images, cameras: sim.truth().target, "the simulator's target position")


def box_position(sim):
    """For ``locate_box(images, cameras)``: the box's centre in ``sim`` now, m."""
    return StandIn(lambda images, cameras: sim.truth().box, "the simulator's box position")


def joint_angles(sim):
    """For ``joint_angles(spheres, previous=None)``: joints 2-4 of ``sim`` now, from its joint states.

    Returns
    -------
    StandIn
        ``(spheres, previous=None) -> (3,) float, radians`` (neither is looked at).

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     sim.set_joints([0.0, 0.5, -0.25, 0.0])
    ...     print(np.round(joint_angles(sim)({}), 2).tolist())
    [0.5, -0.25, 0.0]
    """
    return StandIn(lambda spheres, previous=None: sim.truth().joints[1:],
                   "the simulator's joint angles")


def ray_target(sim):
    """For ``closest_point(o1, d1, o2, d2)``: the simulator's object that both rays point at.

    Of the four spheres, the target and the box in ``sim`` now, the centre nearest to the two
    rays (the larger of its two distances to them smallest).

    Returns
    -------
    StandIn
        ``(o1, d1, o2, d2) -> (3,) float, m``.

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     eye = np.array([18.0, 0.0, 6.0])
    ...     red = sim.truth().spheres["red"]
    ...     print(ray_target(sim)(eye, red - eye, -eye, red + eye).tolist())
    [0.0, 0.0, 9.0]
    """
    def nearest(o1, d1, o2, d2):
        truth = sim.truth()
        centres = np.array([*truth.spheres.values(), truth.target, truth.box], dtype=float)
        worst = np.max([_ray_distance(o, d, centres) for o, d in ((o1, d1), (o2, d2))], axis=0)
        return centres[int(np.argmin(worst))]
    return StandIn(nearest, "the simulator's object on both rays")


def _ray_distance(origin, direction, points):
    origin, direction = np.asarray(origin, float), np.asarray(direction, float)
    unit = direction / np.linalg.norm(direction)
    offset = points - origin
    return np.linalg.norm(offset - np.outer(offset @ unit, unit), axis=1)


#: For ``forward_kinematics(q)``: the end effector of ``q`` by pybullet's link states, m.
end_effector = StandIn(arm.end_effector, "the simulator's end effector (pybullet's link states)")
#: For ``jacobian(q)``: the end effector's (3, 4) Jacobian by ``pybullet.calculateJacobian``.
jacobian = StandIn(arm.jacobian, "the simulator's Jacobian (pybullet.calculateJacobian)")


def follower(gain=2.5):
    """For a ``controller(tick)``: joint velocities towards pybullet's inverse kinematics.

    .. math:: \\dot q = k\\,(\\mathrm{IK}(p) - q)

    with :math:`p` the tick's target estimate (the arm holds still while there is none).

    Parameters
    ----------
    gain : float, 1/s

    Returns
    -------
    StandIn
        ``tick -> (4,) float, rad/s`` (a tick has ``q`` and ``target``).

    >>> from types import SimpleNamespace
    >>> qdot = follower()(SimpleNamespace(q=np.zeros(4), target=np.array([0.0, -3.0, 8.0])))
    >>> qdot.shape, bool(qdot[1] > 0)   # joint 2 tips the arm towards -y
    ((4,), True)
    """
    def controller(tick):
        q = np.asarray(tick.q, dtype=float)
        target = getattr(tick, "target", None)
        if target is None or not np.all(np.isfinite(target)):
            return np.zeros(4)
        return gain * (arm.inverse_kinematics(target, q) - q)
    return StandIn(controller, "the simulator's inverse kinematics")


#: The label of each part of the world in :func:`segmentation_labels` (the numbering of the
#: colour classes: 1-5 the hue bands, 6 dark).
PART_LABELS = {"yellow": 1, "blue": 2, "green": 3, "red": 4, "target": 5, "box": 5,
               "link1": 6, "link2": 6, "link3": 6}


def segmentation_labels(masks):
    """One camera's ``Sim.segmentation()`` masks as one label per pixel (for ``show_labels``).

    Parameters
    ----------
    masks : dict of str -> (H, W) bool
        One camera's masks.

    Returns
    -------
    (H, W) uint8
        0 background, then :data:`PART_LABELS`: what the simulator says each pixel shows.

    >>> masks = {name: np.zeros((2, 2), bool) for name in PART_LABELS}
    >>> masks["red"][0, 1] = True
    >>> segmentation_labels(masks).tolist()
    [[0, 4], [0, 0]]
    """
    first = next(iter(masks.values()))
    labels = np.zeros(first.shape, np.uint8)
    for name, label in PART_LABELS.items():
        labels[masks[name]] = label
    return labels


def observation(sim):
    """For an ``observe(images, cameras)`` stage: the end effector, target and box in ``sim`` now.

    Returns
    -------
    StandIn
        ``(images, cameras) -> dict`` with ``end_effector``, ``target`` and ``box``, each
        ``(3,)`` m, from ``sim.truth()`` (the images and cameras are not looked at).

    >>> import ivrkit
    >>> with ivrkit.Sim(image_size=32) as sim:
    ...     seen = observation(sim)(None, None)
    >>> sorted(seen), seen["end_effector"].tolist()
    (['box', 'end_effector', 'target'], [0.0, 0.0, 9.0])
    """
    def observe(images, cameras):
        truth = sim.truth()
        return {"end_effector": truth.end_effector, "target": truth.target, "box": truth.box}
    return StandIn(observe, "the simulator's end effector, target and box")


#: For ``joint_positions(q)``: the four spheres' centres of ``q`` by pybullet's link states, m.
sphere_centres = StandIn(arm.sphere_positions,
                         "the simulator's sphere centres (pybullet's link states)")
