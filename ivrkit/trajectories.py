"""Where things should be at simulated time ``t``: the joint signals and the two targets' paths.

All functions accept a scalar time (returning one row) or an ``(n,)`` array of times (returning
``n`` rows). Times are simulated seconds, angles radians, positions metres in the world frame.

.. math::

    q_2 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{15},\\quad
    q_3 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{18},\\quad
    q_4 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{20}

>>> from ivrkit import trajectories
>>> trajectories.target_position(0.0)
array([3. , 0. , 6.5])
"""

import numpy as np

from ivrkit.checks import check_array


def _times(name, t):
    t = np.asarray(t, dtype=float) if not isinstance(t, (str, bytes)) else t
    if getattr(t, "ndim", None) == 0:
        return check_array(name, t, ()), True
    return check_array(name, t, (None,)), False


def _rows(columns, scalar):
    rows = np.stack(np.broadcast_arrays(*columns), axis=-1)
    return rows if not scalar else rows.reshape(-1)


def sinusoidal_joints(t):
    """Joint targets of task 2.1: joint 1 at 0, joints 2–4 on slow sinusoids.

    Parameters
    ----------
    t : float or (n,) float, seconds

    Returns
    -------
    q : (4,) or (n, 4) float, radians

    Raises
    ------
    ValueError
        If ``t`` is not finite or not a scalar or 1-D array.

    >>> sinusoidal_joints([0.0, 7.5]).round(4)
    array([[0.    , 0.    , 0.    , 0.    ],
           [0.    , 1.5708, 1.5173, 1.4512]])
    """
    t, scalar = _times("t", t)
    half_pi = np.pi / 2
    return _rows([np.zeros_like(t), half_pi * np.sin(np.pi * t / 15),
                  half_pi * np.sin(np.pi * t / 18), half_pi * np.sin(np.pi * t / 20)], scalar)


def target_position(t):
    """Centre of the orange target sphere.

    .. math:: p(t) = (0.5 + 2.5\\cos\\tfrac{\\pi t}{15},\\; 2.5\\sin\\tfrac{\\pi t}{15},\\;
              6.5 + \\sin\\tfrac{\\pi t}{15})

    Parameters
    ----------
    t : float or (n,) float, seconds

    Returns
    -------
    position : (3,) or (n, 3) float, metres

    >>> target_position([0.0, 7.5])
    array([[3. , 0. , 6.5],
           [0.5, 2.5, 7.5]])
    """
    t, scalar = _times("t", t)
    phase = np.pi * t / 15
    return _rows([0.5 + 2.5 * np.cos(phase), 2.5 * np.sin(phase), 6.5 + np.sin(phase)], scalar)


def box_position(t):
    """Centre of the orange box (the obstacle).

    .. math:: b(t) = (2 + 2\\cos\\tfrac{\\pi t}{15},\\; 2.2 + 1.5\\sin\\tfrac{\\pi t}{15},\\; 7)

    Parameters
    ----------
    t : float or (n,) float, seconds

    Returns
    -------
    position : (3,) or (n, 3) float, metres

    >>> box_position(0.0)
    array([4. , 2.2, 7. ])
    """
    t, scalar = _times("t", t)
    phase = np.pi * t / 15
    return _rows([2 + 2 * np.cos(phase), 2.2 + 1.5 * np.sin(phase), np.full_like(t, 7.0)], scalar)


def ambient_light(t):
    """Ambient light coefficient of the ``"varying"`` lighting: swept between 0.1 and 0.7.

    The original Gazebo world swept its ambient light so that fixed colour thresholds break; here
    the sweep is a 10 s sinusoid, a deterministic function of simulated time.

    Parameters
    ----------
    t : float or (n,) float, seconds

    Returns
    -------
    ambient : float or (n,) float, in [0.1, 0.7]

    >>> [round(ambient_light(t), 3) for t in (0.0, 2.5, 7.5)]
    [0.4, 0.7, 0.1]
    """
    t, scalar = _times("t", t)
    ambient = 0.4 + 0.3 * np.sin(2 * np.pi * t / 10)
    return float(ambient) if scalar else ambient
