"""The parts of a world: joint signals, closed paths and the light's sweep, each callable in time.

Each is a frozen dataclass of numbers, called like the function of :mod:`ivrkit.trajectories`
it generalises: a :class:`JointSignals` gives joint targets, an :class:`Orbit` positions, a
:class:`LightSweep` the ambient coefficient. Times are simulated seconds, angles radians,
positions metres in the world frame.

>>> Orbit((0.5, 0, 6.5), (2.5, 0, 0), (0, 2.5, 1), 30.0)(0.0)
array([3. , 0. , 6.5])
"""

from dataclasses import dataclass

import numpy as np

from ivrkit import trajectories
from ivrkit.checks import check_array, check_number, check_q, check_times


def _floats(name, value, shape):
    return tuple(float(x) for x in check_array(name, value, shape).reshape(-1))


@dataclass(frozen=True)
class JointSignals:
    """One sinusoid per joint: :math:`q_j(t) = a_j \\sin(2\\pi t / T_j + \\varphi_j)`.

    Parameters
    ----------
    amplitudes : (4,) float, radians
        Within each joint's limits.
    periods : (4,) float, seconds
        Positive.
    phases : (4,) float, radians

    >>> half_pi = np.pi / 2
    >>> signals = JointSignals((0, half_pi, half_pi, half_pi), (30, 30, 36, 40))
    >>> signals(7.5).round(4)
    array([0.    , 1.5708, 1.5173, 1.4512])
    """

    amplitudes: tuple
    periods: tuple
    phases: tuple = (0.0, 0.0, 0.0, 0.0)

    def __post_init__(self):
        object.__setattr__(self, "amplitudes",
                           tuple(float(a) for a in check_q(self.amplitudes, name="amplitudes")))
        object.__setattr__(self, "periods", _floats("periods", self.periods, (4,)))
        if min(self.periods) <= 0:
            raise ValueError(f"periods must be positive, got {self.periods}")
        object.__setattr__(self, "phases", _floats("phases", self.phases, (4,)))

    def __call__(self, t):
        """Joint targets at ``t``: (4,) for a scalar, (n, 4) for (n,) times, radians."""
        return trajectories.sinusoids(t, amplitudes=self.amplitudes, periods=self.periods,
                                      phases=self.phases)


@dataclass(frozen=True)
class Orbit:
    """A closed path: :math:`p(t) = c + u\\cos\\theta + v\\sin\\theta`, :math:`\\theta = 2\\pi t/T + \\varphi`.

    Parameters
    ----------
    centre, cosine, sine : (3,) float, metres
        :math:`c`, :math:`u` and :math:`v`.
    period : float, seconds
        :math:`T`, positive.
    phase : float, radians
        :math:`\\varphi`.

    >>> Orbit((0.5, 0, 6.5), (2.5, 0, 0), (0, 2.5, 1), 30.0)([0.0, 7.5])
    array([[3. , 0. , 6.5],
           [0.5, 2.5, 7.5]])
    """

    centre: tuple
    cosine: tuple
    sine: tuple
    period: float
    phase: float = 0.0

    def __post_init__(self):
        for name in ("centre", "cosine", "sine"):
            object.__setattr__(self, name, _floats(name, getattr(self, name), (3,)))
        object.__setattr__(self, "period",
                           check_number("period", self.period, low=0, low_open=True))
        object.__setattr__(self, "phase", check_number("phase", self.phase))

    def __call__(self, t):
        """Positions at ``t``: (3,) for a scalar, (n, 3) for (n,) times, metres."""
        t, _ = check_times("t", t)
        theta = (2 * np.pi * t / self.period + self.phase)[..., None]
        return (np.asarray(self.centre) + np.asarray(self.cosine) * np.cos(theta)
                + np.asarray(self.sine) * np.sin(theta))


@dataclass(frozen=True)
class LightSweep:
    """The ``"varying"`` ambient light: a sinusoid about ``mean``.

    .. math:: a(t) = \\bar a + A\\sin(2\\pi t/T + \\varphi)

    Parameters
    ----------
    mean, amplitude : float
        :math:`\\bar a` and :math:`A`; the light stays within [0, 1].
    period : float, seconds
        :math:`T`, positive.
    phase : float, radians

    >>> sweep = LightSweep(0.4, 0.3, 10.0)
    >>> round(sweep(2.5), 3), round(sweep.low, 3), round(sweep.high, 3)
    (0.7, 0.1, 0.7)
    """

    mean: float
    amplitude: float
    period: float
    phase: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "mean", check_number("mean", self.mean, low=0, high=1))
        object.__setattr__(self, "amplitude", check_number(
            "amplitude", self.amplitude, low=0, high=min(self.mean, 1 - self.mean)))
        object.__setattr__(self, "period",
                           check_number("period", self.period, low=0, low_open=True))
        object.__setattr__(self, "phase", check_number("phase", self.phase))

    @property
    def low(self):
        """The darkest ambient coefficient of the sweep."""
        return self.mean - self.amplitude

    @property
    def high(self):
        """The brightest."""
        return self.mean + self.amplitude

    def __call__(self, t):
        """The ambient coefficient at ``t``: a float for a scalar, (n,) for (n,) times."""
        t, scalar = check_times("t", t)
        ambient = self.mean + self.amplitude * np.sin(2 * np.pi * t / self.period + self.phase)
        return float(ambient) if scalar else ambient
