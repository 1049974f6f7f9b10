"""The damped pseudo-inverse and the control law built on it.

.. math::

    J^* = J^T (J J^T + k^2 I)^{-1}, \\qquad
    \\dot q = J^*(q)\\,(K_d\\,\\dot x_d + K_p\\,\\Delta x) + (I - J^* J)\\,\\dot q_0

Pure maths on numpy arrays (and the Jacobian of :mod:`ivrkit.kinematics`): it imports nothing
else of :mod:`ivrkit.control`, so the loop, the null-space task and the notebooks all share it.
The functions here check their inputs; their unchecked cores are in :mod:`ivrkit.law`,
which the world's predictor (:mod:`ivrkit.world.predict`) shares.

>>> J = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 2.0, 0.0, 0.0], [0.0, 0.0, 4.0, 0.0]])
>>> damped_pinv(J, 0.0)
array([[1.  , 0.  , 0.  ],
       [0.  , 0.5 , 0.  ],
       [0.  , 0.  , 0.25],
       [0.  , 0.  , 0.  ]])
"""

import numpy as np

from ivrkit import kinematics
from ivrkit.checks import check_array, check_number, check_q
from ivrkit.law import damped_inverse, task_joint_velocity


def damped_pinv(J, damping):
    """Return the damped pseudo-inverse of a Jacobian.

    .. math::

        J^* = J^T \\left(J J^T + k^2 I\\right)^{-1}

    As :math:`k \\to 0` this tends to the Moore–Penrose pseudo-inverse, which ``damping=0``
    returns (also for a singular :math:`J`).

    Parameters
    ----------
    J : (m, n) float
        A Jacobian, usually ``(3, 4)`` (m/rad).
    damping : float, >= 0
        :math:`k`, in the units of :math:`J` (m/rad): the larger, the smaller and smoother the
        steps near singular configurations.

    Returns
    -------
    (n, m) float

    Raises
    ------
    ValueError
        If ``J`` is not a finite 2-D array or ``damping`` is negative or not finite.

    >>> J = np.array([[0.0, 0.0, 6.5, 0.0], [0.0, -6.5, 0.0, -3.0], [0.0, 0.0, 0.0, 0.0]])
    >>> (damped_pinv(J, 0.1) @ [0.0, 0.0, 1.0]).round(6) + 0.0  # straight up: z is unreachable
    array([0., 0., 0., 0.])
    """
    J = check_array("J", J, (None, None))
    damping = check_number("damping", damping, low=0)
    return damped_inverse(J, damping)


def nullspace_projector(jacobian, damping):
    """Return :math:`N = I - J^* J`, which maps joint velocities into the task's null space.

    .. math::

        N = I - J^T (J J^T + k^2 I)^{-1} J

    Parameters
    ----------
    jacobian : (3, 4) float
    damping : float, >= 0
        :math:`k`, as in :func:`ivrkit.control.damped_pinv`.

    Returns
    -------
    (4, 4) float

    Raises
    ------
    ValueError
        On a wrong shape, non-finite entries or negative damping.

    >>> J = kinematics.jacobian([0.2, 0.3, -0.4, 0.5])
    >>> bool(np.allclose(J @ nullspace_projector(J, 0.0), 0, atol=1e-12))
    True
    """
    pinv = damped_pinv(jacobian, damping)
    return np.eye(pinv.shape[0]) - pinv @ np.asarray(jacobian, dtype=float)


def joint_velocity(q, end_effector, target, target_velocity, *, kp, kd, damping, qdot0=None):
    """Return the control law's joint velocity for one tick.

    .. math::

        \\dot q = J^*(q)\\,(K_d\\,\\dot x_d + K_p\\,(x_t - x_e)) + (I - J^* J)\\,\\dot q_0

    Joints at a limit that the step would push further are locked (their Jacobian columns
    zeroed) and the step is solved again for the others.

    Parameters
    ----------
    q : (4,) float, radians
        Current joint angles (the commanded ones).
    end_effector, target : (3,) float, m
        Where the end effector and the target are (estimates).
    target_velocity : (3,) float, m/s
        :math:`\\dot x_d`.
    kp : float, 1/s
    kd : float
        Feed-forward gain on the target's velocity (1 follows it exactly).
    damping : float, m/rad
    qdot0 : (4,) float, rad/s, optional
        A secondary joint velocity to project into the null space.

    Returns
    -------
    (4,) float, rad/s

    Raises
    ------
    ValueError
        On bad shapes, non-finite values, joints outside their limits or negative gains.

    >>> qdot = joint_velocity([0.0, 0.0, 0.5, 0.5], [0.0, 0.0, 8.0], [0.0, 0.1, 8.0],
    ...                       [0.0, 0.0, 0.0], kp=1.0, kd=1.0, damping=0.0)
    >>> bool(np.allclose(kinematics.jacobian([0.0, 0.0, 0.5, 0.5]) @ qdot, [0.0, 0.1, 0.0]))
    True
    """
    q = check_q(q)
    x_e = check_array("end_effector", end_effector, (3,))
    x_t = check_array("target", target, (3,))
    v = check_array("target_velocity", target_velocity, (3,))
    kp, kd, damping = (check_number(n, x, low=0) for n, x in
                       (("kp", kp), ("kd", kd), ("damping", damping)))
    q0 = None if qdot0 is None else check_array("qdot0", qdot0, (4,))
    return task_joint_velocity(q, kd * v + kp * (x_t - x_e), damping, q0)
