"""Where things should be at simulated time ``t``: the joint signals and the two targets' paths.

All functions accept a scalar time (returning one row) or an ``(n,)`` array of times (returning
``n`` rows). Times are simulated seconds, angles radians, positions metres in the world frame.

.. math::

    q_2 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{15},\\quad
    q_3 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{18},\\quad
    q_4 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{20}

(task 2.1, :func:`sinusoidal_joints`); option 4.1 turns joint 1 too, :math:`q_1 = \\pi
\\sin\\tfrac{\\pi t}{15}` (:func:`joint1_moving`); :func:`sinusoids` and
:func:`random_sinusoids` give other motions of the same kind, for testing on motions that are
not the notebooks'.

>>> from ivrkit import trajectories
>>> trajectories.target_position(0.0)
array([3. , 0. , 6.5])
"""

import functools

import numpy as np

from ivrkit.checks import check_array, check_int, check_q, check_times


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
    t, scalar = check_times("t", t)
    half_pi = np.pi / 2
    return _rows([np.zeros_like(t), half_pi * np.sin(np.pi * t / 15),
                  half_pi * np.sin(np.pi * t / 18), half_pi * np.sin(np.pi * t / 20)], scalar)


def joint1_moving(t):
    """Joint targets of option 4.1: the motion of task 2.1 with joint 1 turning as well.

    .. math::

        q_1 = \\pi\\sin\\tfrac{\\pi t}{15}, \\quad
        q_2 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{15}, \\quad
        q_3 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{18}, \\quad
        q_4 = \\tfrac{\\pi}{2}\\sin\\tfrac{\\pi t}{20}

    Joint 1 sweeps its whole range, ±π, and reaches it at t = 7.5 s and 22.5 s.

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

    >>> joint1_moving([0.0, 7.5]).round(4)
    array([[0.    , 0.    , 0.    , 0.    ],
           [3.1416, 1.5708, 1.5173, 1.4512]])
    """
    q = sinusoidal_joints(t)
    t = np.asarray(t, dtype=float)
    q[..., 0] = np.pi * np.sin(np.pi * t / 15)
    return q


def sinusoids(t, *, amplitudes, periods, phases=(0.0, 0.0, 0.0, 0.0)):
    """Joint targets that follow one sinusoid per joint.

    .. math:: q_j(t) = a_j \\sin\\left(\\frac{2\\pi t}{T_j} + \\varphi_j\\right)

    Task 2.1's motion is ``amplitudes=(0, π/2, π/2, π/2), periods=(1, 30, 36, 40)``.

    Parameters
    ----------
    t : float or (n,) float, seconds
    amplitudes : (4,) float, radians
        :math:`a_j`, each within joint j's limits (``ivrkit.geometry.JOINT_LIMITS``): |a_1| <= π,
        |a_j| <= π/2 for joints 2–4.
    periods : (4,) float, seconds
        :math:`T_j > 0`.
    phases : (4,) float, radians
        :math:`\\varphi_j`; all 0 (the default) starts the arm upright at q = 0.

    Returns
    -------
    q : (4,) or (n, 4) float, radians

    Raises
    ------
    ValueError
        If an amplitude leaves its joint's limits, a period is not positive, or an array has
        the wrong shape or is not finite.

    >>> sinusoids(7.5, amplitudes=(0, np.pi / 2, np.pi / 2, np.pi / 2),
    ...           periods=(1, 30, 36, 40)).round(4)
    array([0.    , 1.5708, 1.5173, 1.4512])
    """
    amplitudes = check_q(amplitudes, name="amplitudes")
    periods = check_array("periods", periods, (4,))
    if np.any(periods <= 0):
        raise ValueError(f"periods must be positive, got {tuple(periods.tolist())}")
    phases = check_array("phases", phases, (4,))
    t, scalar = check_times("t", t)
    return _rows([a * np.sin(2 * np.pi * t / period + phase)
                  for a, period, phase in zip(amplitudes, periods, phases)], scalar)


#: The ranges :func:`random_sinusoids` draws from: amplitudes as fractions of each joint's
#: limit, periods in seconds.
RANDOM_AMPLITUDES = (0.5, 1.0)
RANDOM_PERIODS = (12.0, 40.0)


def random_sinusoids(seed, *, joint1=True):
    """A seeded random motion of the kind of :func:`sinusoids`, starting upright at q = 0.

    Each joint gets an amplitude of 50–100 % of its limit (:data:`RANDOM_AMPLITUDES`), a random
    sign, and a period of 12–40 s (:data:`RANDOM_PERIODS`); the phases are 0, so the motion
    starts from the known pose q = 0 where the Sim starts.

    Parameters
    ----------
    seed : int
        Seed of ``numpy.random.default_rng``: the same seed gives the same motion.
    joint1 : bool
        Whether joint 1 moves too (option 4.1); if False it stays at 0 as in task 2.1.

    Returns
    -------
    callable t -> (4,) or (n, 4) float, radians
        :func:`sinusoids` with the drawn parameters (a ``functools.partial``, whose
        ``keywords`` hold them), ready for :func:`ivrkit.recorder.record_motion`'s ``joints``.

    Raises
    ------
    TypeError
        If ``seed`` is not an integer.

    >>> motion = random_sinusoids(7)
    >>> motion.keywords["periods"].round(1)                     # seconds
    array([12.1, 35. , 34.3, 25.1])
    >>> bool(np.all(motion(0.0) == 0))
    True
    >>> bool(np.all(np.abs(motion(np.linspace(0, 60, 601))) <= np.pi + 1e-12))
    True
    >>> float(random_sinusoids(7, joint1=False)(12.3)[0])
    0.0
    """
    seed = check_int("seed", seed)
    rng = np.random.default_rng(seed)
    limits = np.pi * np.array([1.0, 0.5, 0.5, 0.5])
    amplitudes = limits * rng.uniform(*RANDOM_AMPLITUDES, 4) * rng.choice([-1.0, 1.0], 4)
    periods = rng.uniform(*RANDOM_PERIODS, 4)
    if not joint1:
        amplitudes[0] = 0.0
    return functools.partial(sinusoids, amplitudes=amplitudes, periods=periods)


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
    t, scalar = check_times("t", t)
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
    t, scalar = check_times("t", t)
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
    t, scalar = check_times("t", t)
    ambient = 0.4 + 0.3 * np.sin(2 * np.pi * t / 10)
    return float(ambient) if scalar else ambient
