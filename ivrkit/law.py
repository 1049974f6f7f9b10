"""The control law's arithmetic, kept apart from the loop that runs it.

.. math::

    \\dot q = J^*(q)\\,(K_d\\,\\dot x_d + K_p\\,\\Delta x) + (I - J^* J)\\,\\dot q_0

The closed loop (:mod:`ivrkit.control`, which drives the simulated arm from vision's estimates)
uses these pieces; they are the instructors' side (the student kit draws its worlds with the
simulator's own kinematics, :mod:`ivrkit.world.arm`), unchecked, for the loop's ticks:

- :func:`task_joint_velocity` — the damped pseudo-inverse step (:func:`damped_inverse`), with
  joints at a limit locked;
- :func:`avoidance_gradient` — the null-space task's :math:`\\dot q_0`, from points along links 2
  and 3 (:func:`link_samples`);
- :func:`fitted_velocity` — the target's velocity :math:`\\dot x_d`, the slope of its last
  positions.

These are the *unchecked* cores, for inner loops: inputs must already be float arrays of the
shapes given (the kit's callers have checked them). Students and notebooks use the checked forms
in :mod:`ivrkit.control` (:func:`~ivrkit.control.damped_pinv`,
:func:`~ivrkit.control.joint_velocity`, :func:`~ivrkit.control.link_points`,
:func:`~ivrkit.control.avoidance_velocity`, :func:`~ivrkit.control.slope`), whose docstrings
explain the maths. Positions in metres (world frame), angles in radians, times in seconds.

>>> q = np.array([0.0, 0.3, 0.0, 0.0])
>>> qdot = task_joint_velocity(q, np.array([0.0, 0.1, 0.0]), 0.3)
>>> qdot.shape
(4,)
"""

import numpy as np

from ivrkit import geometry, kinematics
from ivrkit.clearance import box_offset

_LIMITS = np.asarray(geometry.JOINT_LIMITS, dtype=float)


def damped_inverse(J, damping):
    """Return :math:`J^T (J J^T + k^2 I)^{-1}`, or the pseudo-inverse for ``damping=0``.

    The unchecked core of :func:`ivrkit.control.damped_pinv`.

    Parameters
    ----------
    J : (m, n) float
    damping : float, >= 0, in the units of ``J``

    Returns
    -------
    (n, m) float

    >>> damped_inverse(np.array([[2.0, 0.0]]), 0.0)
    array([[0.5],
           [0. ]])
    """
    if damping == 0:
        return np.linalg.pinv(J)
    return J.T @ np.linalg.inv(J @ J.T + damping**2 * np.eye(J.shape[0]))


def task_joint_velocity(q, task_velocity, damping, qdot0=None):
    """Return the joint velocity for an end-effector velocity, joints at a limit locked.

    .. math::

        \\dot q = J^*\\,\\dot x + (I - J^* J)\\,\\dot q_0

    Joints at a limit (within 1e-6 rad) that :math:`\\dot q` would push further are locked
    (their Jacobian columns zeroed, their velocity set to 0) and the step is solved again for
    the others, at most four times. The unchecked core of :func:`ivrkit.control.joint_velocity`,
    which forms :math:`\\dot x = K_d\\,\\dot x_d + K_p\\,(x_t - x_e)`.

    Parameters
    ----------
    q : (4,) float, radians
        Within the joint limits.
    task_velocity : (3,) float, m/s
        :math:`\\dot x`, the end effector's wanted velocity.
    damping : float, >= 0, m/rad
    qdot0 : (4,) float, rad/s, optional
        A secondary joint velocity to project into the null space.

    Returns
    -------
    (4,) float, rad/s

    >>> q = np.array([0.0, 0.0, 0.5, 0.5])
    >>> qdot = task_joint_velocity(q, np.array([0.0, 0.1, 0.0]), 0.0)
    >>> bool(np.allclose(kinematics.jacobian(q) @ qdot, [0.0, 0.1, 0.0]))
    True
    """
    J_full = kinematics.jacobian(q, check=False)
    locked = np.zeros(4, dtype=bool)
    for _ in range(4):
        J = np.where(locked, 0.0, J_full)
        pinv = damped_inverse(J, damping)
        qdot = pinv @ task_velocity
        if qdot0 is not None:
            qdot = qdot + (np.eye(4) - pinv @ J) @ np.where(locked, 0.0, qdot0)
        qdot[locked] = 0.0
        pushing = ((q <= _LIMITS[:, 0] + 1e-6) & (qdot < 0)) | ((q >= _LIMITS[:, 1] - 1e-6)
                                                              & (qdot > 0))
        if not np.any(pushing & ~locked):
            return qdot
        locked |= pushing
    return qdot


def link_samples(q, per_link):
    """Return points spread along links 2 and 3 and their Jacobians.

    A point a fraction :math:`s` along the link from :math:`a` to :math:`b` is
    :math:`(1 - s)\\,a + s\\,b`, with Jacobian :math:`(1 - s)\\,J_a + s\\,J_b`. The unchecked
    core of :func:`ivrkit.control.link_points`.

    Parameters
    ----------
    q : (4,) float, radians
    per_link : int, >= 1
        Points per link, from its start (exclusive) to its end (inclusive).

    Returns
    -------
    points : (2 * per_link, 3) float, m
        The last one is the end effector.
    jacobians : (2 * per_link, 3, 4) float, m/rad

    >>> points, jacobians = link_samples(np.zeros(4), 1)
    >>> points[:, 2], jacobians.shape
    (array([6., 9.]), (2, 3, 4))
    """
    positions = kinematics.joint_positions(q, check=False)
    derivatives = kinematics.joint_jacobians(q, check=False)
    points = [positions[name] for name in kinematics.POINT_NAMES]
    jacobians = [derivatives[name] for name in kinematics.POINT_NAMES]
    s = np.arange(1, per_link + 1) / per_link
    out_points, out_jacobians = [], []
    for start, end in ((1, 2), (2, 3)):  # blue -> green, green -> red
        out_points.append((1 - s)[:, None] * points[start] + s[:, None] * points[end])
        out_jacobians.append((1 - s)[:, None, None] * jacobians[start]
                             + s[:, None, None] * jacobians[end])
    return np.concatenate(out_points), np.concatenate(out_jacobians)


def avoidance_gradient(q, box, gain, softness, per_link=4):
    """Return :math:`k_0 \\nabla w`, the smooth minimum distance of links 2 and 3 to the box.

    .. math::

        w(q) = -\\sigma \\log \\sum_i e^{-d_i(q)/\\sigma}, \\qquad
        k_0 \\nabla w = k_0 \\sum_i \\pi_i\\, J_i^T\\, \\frac{p_i - c_i}{d_i}

    over the points :math:`p_i` of :func:`link_samples` but the end effector, :math:`c_i` the
    point of the box nearest :math:`p_i`. A point inside the box is pushed away from its centre.
    The unchecked core of :func:`ivrkit.control.avoidance_velocity`, which explains the choice.

    Parameters
    ----------
    q, box : (4,) and (3,) float ndarrays, radians and m
        The joint angles (within their limits) and the box's centre.
    gain, softness : float, rad/s per m and m
        :math:`k_0 \\ge 0` and :math:`\\sigma > 0`.
    per_link : int, >= 1

    Returns
    -------
    (4,) float, rad/s

    >>> qdot0 = avoidance_gradient(np.array([0.0, 0.3, 0.0, 0.0]), np.array([0.0, -3.0, 6.0]),
    ...                            1.0, 0.3)
    >>> bool(qdot0[1] < 0)  # the box is towards -y: tilt joint 2 back towards +y
    True
    """
    points, jacobians = link_samples(q, per_link)
    points, jacobians = points[:-1], jacobians[:-1]  # the end effector is the primary task's
    offset = box_offset(points, box)
    distance = np.linalg.norm(offset, axis=1)
    weights = np.exp(-(distance - distance.min()) / softness)
    weights /= weights.sum()
    # Inside the box the direction is undefined; push away from its centre instead.
    inside = distance < 1e-9
    offset[inside] = points[inside] - box
    unit = offset / np.linalg.norm(offset, axis=1, keepdims=True).clip(1e-12)
    return gain * np.einsum("i,ijk,ij->k", weights, jacobians, unit)


def fitted_velocity(times, points):
    """Return the least-squares velocity of ``points`` over ``times`` (0 for one distinct time).

    .. math::

        v = \\frac{\\sum_i (t_i - \\bar t)(x_i - \\bar x)}{\\sum_i (t_i - \\bar t)^2}

    The unchecked core of :func:`ivrkit.control.slope`.

    Parameters
    ----------
    times, points : (k,) and (k, 3) float ndarrays, s and m
        When each point was seen, and the points.

    Returns
    -------
    (3,) float, m/s

    >>> fitted_velocity(np.array([0.0, 0.5]), np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.5]]))
    array([2., 0., 1.])
    """
    centred = times - times.mean()
    spread = float(centred @ centred)
    if spread < 1e-12:
        return np.zeros(3)
    return centred @ (points - points.mean(axis=0)) / spread
