"""The arm's kinematics as the simulator computes them: pybullet's link states, Jacobian and IK.

The student side of the kit (the world's drawing and invariants, the stand-ins of
:mod:`ivrkit.standins`) never uses the kit's own forward kinematics, which answers notebook 05:
it asks pybullet, which computes them from the URDF. One pybullet client in DIRECT mode (no
display) holds the robot alone, made on first use in each process and kept for the next call
(its state is reset on every call, so calls never depend on each other).

Positions in metres in the world frame (the robot's base), angles in radians; the end effector
is the red sphere's centre, as in ``Sim.truth()``.

>>> spheres = sphere_positions([0.0, 0.0, 0.0, 0.0])
>>> [round(float(spheres[c][2]), 3) for c in ("yellow", "blue", "green", "red")]
[0.0, 2.5, 6.0, 9.0]
"""

import os

import numpy as np

from ivrkit import geometry
from ivrkit.data import urdf_path

#: The URDF links whose frames are the blue, green and red spheres' centres.
SPHERE_LINKS = {"blue": 1, "green": 3, "red": 4}
#: The link whose origin is the end effector (the red sphere's centre).
END_EFFECTOR_LINK = SPHERE_LINKS["red"]
_JOINTS = (0, 1, 2, 3)
_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)
_arms = {}


def _arm():
    """``(pybullet, client, robot)`` of this process, made on first use (a fork makes its own)."""
    pid = os.getpid()
    if pid not in _arms:
        import pybullet  # here, not at import: `import ivrkit` leaves pybullet until it is used

        client = pybullet.connect(pybullet.DIRECT)
        robot = pybullet.loadURDF(urdf_path("robot"), useFixedBase=True,
                                  physicsClientId=client)
        _arms.clear()
        _arms[pid] = (pybullet, client, robot)
    return _arms[pid]


def _pose(pybullet, client, robot, q):
    """Put the robot's joints at ``q``, a list of 4 floats (one call: ~13 us a pose with the
    link states, half of four ``resetJointState`` calls)."""
    pybullet.resetJointStatesMultiDof(robot, _JOINTS, [[angle] for angle in q],
                                      physicsClientId=client)


def sphere_positions(q):
    """The four spheres' centres for joint angles ``q``, from pybullet's link states.

    Parameters
    ----------
    q : (4,) or (n, 4) float, radians
        Joint angles (not checked against the limits: pybullet places the links anyway).

    Returns
    -------
    dict of str -> (3,) or (n, 3) float, m
        ``"yellow"`` (the base, fixed), ``"blue"``, ``"green"`` and ``"red"`` (the end
        effector), one row per row of ``q``.

    Raises
    ------
    ValueError
        If ``q`` does not have 4 columns.

    >>> red = sphere_positions([[0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, np.pi / 2]])["red"]
    >>> np.round(red, 3).tolist()
    [[0.0, 0.0, 9.0], [0.0, -3.0, 6.0]]
    """
    rows = np.asarray(q, dtype=float)
    if rows.shape[-1:] != (4,) or rows.ndim > 2:
        raise ValueError(f"q must have shape (4,) or (n, 4), got {rows.shape}")
    single = rows.ndim == 1
    rows = rows.reshape(-1, 4)
    pybullet, client, robot = _arm()
    links = list(SPHERE_LINKS.values())
    out = np.empty((len(rows), len(links), 3))
    for k, row in enumerate(rows.tolist()):
        _pose(pybullet, client, robot, row)
        states = pybullet.getLinkStates(robot, links, computeForwardKinematics=True,
                                        physicsClientId=client)
        out[k] = [state[4] for state in states]
    spheres = {"yellow": np.zeros((len(rows), 3))}
    spheres.update({colour: out[:, i] for i, colour in enumerate(SPHERE_LINKS)})
    return {colour: p[0] for colour, p in spheres.items()} if single else spheres


def end_effector(q):
    """The end effector's position for ``q``, from pybullet's link states.

    >>> np.round(end_effector([0.0, np.pi / 2, 0.0, 0.0]), 3).tolist()
    [0.0, -6.5, 2.5]
    """
    return sphere_positions(q)["red"]


def jacobian(q, link=END_EFFECTOR_LINK):
    """The linear-velocity Jacobian of a link's origin, from ``pybullet.calculateJacobian``.

    Parameters
    ----------
    q : (4,) float, radians
    link : int
        The URDF link (the end effector by default; :data:`SPHERE_LINKS` names the others).

    Returns
    -------
    (3, 4) float, m/rad
        Column ``j`` is the link origin's velocity for a unit speed of joint ``j + 1``.

    >>> np.round(jacobian([0.0, 0.0, 0.0, 0.0]), 3)[:, 1].tolist()   # joint 2 tips it along -y
    [0.0, -6.5, 0.0]
    """
    q = [float(angle) for angle in np.asarray(q, dtype=float).reshape(4)]
    pybullet, client, robot = _arm()
    _pose(pybullet, client, robot, q)
    zeros = [0.0] * 4
    linear, _ = pybullet.calculateJacobian(robot, link, [0.0, 0.0, 0.0], q, zeros, zeros,
                                           physicsClientId=client)
    return np.array(linear)


def sphere_jacobians(q):
    """Each sphere centre's (3, 4) Jacobian for ``q``, from ``pybullet.calculateJacobian``.

    Parameters
    ----------
    q : (4,) float, radians

    Returns
    -------
    dict of str -> (3, 4) float, m/rad
        ``"yellow"`` (zeros: the base never moves), ``"blue"``, ``"green"``, ``"red"``.

    >>> moves = sphere_jacobians([0.0, 0.0, 0.0, 0.0])
    >>> np.round(moves["green"][:, 1], 3).tolist(), float(np.abs(moves["blue"][:, 1:]).max())
    ([0.0, -3.5, 0.0], 0.0)
    """
    moves = {"yellow": np.zeros((3, 4))}
    moves.update({colour: jacobian(q, link) for colour, link in SPHERE_LINKS.items()})
    return moves


def inverse_kinematics(position, q, *, rest=None, iterations=20, link=END_EFFECTOR_LINK):
    """Joint angles that put a link (the end effector) at ``position``, by pybullet's IK.

    pybullet iterates a damped least-squares step from ``q``; given ``rest``, its null-space
    variant also pulls the joints towards ``rest`` where that leaves the end effector be.

    Parameters
    ----------
    position : (3,) float, m
    q : (4,) float, radians
        Where the iterations start (the arm's present angles).
    rest : (4,) float, radians, optional
        The angles the null space pulls towards.
    iterations : int
        pybullet's ``maxNumIterations``.
    link : int
        The URDF link to place (:data:`SPHERE_LINKS`): the end effector by default; the green
        sphere's (the elbow) moves only joints 1–3.

    Returns
    -------
    (4,) float, radians
        Clipped to the joint limits.

    >>> q = inverse_kinematics([0.0, -3.0, 8.0], [0.0, 0.1, 0.0, 0.0])
    >>> bool(np.linalg.norm(end_effector(q) - [0.0, -3.0, 8.0]) < 0.01)
    True
    >>> elbow = inverse_kinematics([0.0, -2.1, 5.3], [0.0, 0.1, 0.0, 0.0], link=SPHERE_LINKS["green"])
    >>> np.round(sphere_positions(elbow)["green"], 2).tolist()
    [0.0, -2.1, 5.3]
    """
    pybullet, client, robot = _arm()
    _pose(pybullet, client, robot, np.asarray(q, dtype=float).reshape(4).tolist())
    position = [float(x) for x in np.asarray(position, dtype=float).reshape(3)]
    if rest is None:
        found = pybullet.calculateInverseKinematics(
            robot, link, position, maxNumIterations=iterations, physicsClientId=client)
    else:
        found = pybullet.calculateInverseKinematics(
            robot, link, position, lowerLimits=_LIMITS[:, 0].tolist(),
            upperLimits=_LIMITS[:, 1].tolist(), jointRanges=(_LIMITS[:, 1] - _LIMITS[:, 0]).tolist(),
            restPoses=[float(a) for a in np.asarray(rest, dtype=float).reshape(4)],
            maxNumIterations=iterations, physicsClientId=client)
    return np.clip(np.array(found[:4]), _LIMITS[:, 0], _LIMITS[:, 1])
