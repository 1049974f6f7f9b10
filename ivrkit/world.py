"""The world a student works in: the motions, paths, light and configurations a course may vary.

The physics, the robot and the cameras are the same for everyone (:mod:`ivrkit.geometry`). What a
course may vary from student to student is in one value, a :class:`World`:

- ``sinusoidal_joints`` — task 2.1's joint signals (joint 1 at 0), a :class:`JointSignals`;
- ``joint1_moving`` — option 4.1's, with joint 1 turning too;
- ``target_position`` and ``box_position`` — the orange sphere's and the box's closed paths, each
  an :class:`Orbit`;
- ``ambient_light`` — the ``"varying"`` light's sweep, a :class:`LightSweep`;
- ``configurations`` — the ten joint configurations of notebook 05's table.

Each of the first five is called like the function of :mod:`ivrkit.trajectories` it generalises
(``world.target_position(t)``, ``world.ambient_light(t)``). :meth:`World.original` is the
report's world, the default everywhere; :meth:`World.for_student` a seeded variant, the same for
the same student and course on every machine.

Times are simulated seconds, angles radians, positions metres in the world frame.

>>> world = World.original()
>>> world.target_position(0.0)
array([3. , 0. , 6.5])
>>> world.name
'original'
"""

import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from ivrkit import trajectories
from ivrkit.checks import check_array, check_number, check_q, check_times

#: The ten configurations of the report's table (figure 5), radians.
REPORT_CONFIGURATIONS = (
    (0.5, -0.5, 0.5, -0.5), (-0.5, 0.5, -0.5, 0.5), (0.5, 0.5, 0.5, 0.5),
    (-0.5, -0.5, -0.5, -0.5), (1.0, 0.5, -1.0, 0.5), (0.5, 1.0, -1.0, 0.5),
    (math.pi / 2, math.pi / 2, 0.1, 0.1), (math.pi, math.pi / 2, 0.1, 0.1),
    (-math.pi / 2, math.pi / 2, 1.0, 0.5), (-math.pi, math.pi / 2, 0.1, 0.1),
)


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

    >>> signals = JointSignals((0, math.pi / 2, math.pi / 2, math.pi / 2), (30, 30, 36, 40))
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


@dataclass(frozen=True)
class World:
    """Everything a course may vary between students, in one value.

    Parameters
    ----------
    sinusoidal_joints : JointSignals
        Task 2.1's joint targets; joint 1's amplitude is 0.
    joint1_moving : JointSignals
        Option 4.1's: task 2.1's with joint 1 turning.
    target_position, box_position : Orbit
        The centres of the orange target sphere and of the box.
    ambient_light : LightSweep
        The ``"varying"`` lighting's ambient coefficient.
    configurations : (10, 4) float, radians
        Notebook 05's table of configurations, each within the joint limits.
    student_id, course : str or None
        Whose world it is; both None for :meth:`original`.

    Raises
    ------
    ValueError
        If task 2.1's joint 1 moves, or a configuration leaves the joint limits.

    >>> World.original().sinusoidal_joints(7.5).round(4)
    array([0.    , 1.5708, 1.5173, 1.4512])
    """

    sinusoidal_joints: JointSignals
    joint1_moving: JointSignals
    target_position: Orbit
    box_position: Orbit
    ambient_light: LightSweep
    configurations: tuple
    student_id: str | None = None
    course: str | None = None

    def __post_init__(self):
        for name, kind in (("sinusoidal_joints", JointSignals), ("joint1_moving", JointSignals),
                           ("target_position", Orbit), ("box_position", Orbit),
                           ("ambient_light", LightSweep)):
            if not isinstance(getattr(self, name), kind):
                raise TypeError(f"{name} must be an ivrkit.world.{kind.__name__}, "
                                f"got {type(getattr(self, name)).__name__}")
        if self.sinusoidal_joints.amplitudes[0] != 0:
            raise ValueError("sinusoidal_joints must keep joint 1 at 0 (task 2.1), got "
                             f"amplitude {self.sinusoidal_joints.amplitudes[0]}")
        configurations = check_array("configurations", self.configurations, (None, 4))
        for i, q in enumerate(configurations):
            check_q(q, name=f"configurations[{i}]")
        object.__setattr__(self, "configurations",
                           tuple(tuple(float(x) for x in q) for q in configurations))

    @classmethod
    def original(cls):
        """The report's world: the assignment's signals, paths, light and table.

        Returns
        -------
        World

        >>> world = World.original()
        >>> world.box_position(0.0), round(world.ambient_light(7.5), 3)
        (array([4. , 2.2, 7. ]), 0.1)
        """
        half_pi = math.pi / 2
        return cls(
            sinusoidal_joints=JointSignals((0.0, half_pi, half_pi, half_pi), (30, 30, 36, 40)),
            joint1_moving=JointSignals((math.pi, half_pi, half_pi, half_pi), (30, 30, 36, 40)),
            target_position=Orbit((0.5, 0.0, 6.5), (2.5, 0.0, 0.0), (0.0, 2.5, 1.0), 30.0),
            box_position=Orbit((2.0, 2.2, 7.0), (2.0, 0.0, 0.0), (0.0, 1.5, 0.0), 30.0),
            ambient_light=LightSweep(0.4, 0.3, 10.0),
            configurations=REPORT_CONFIGURATIONS)

    @property
    def name(self):
        """``"original"``, or ``"<student_id>@<course>"`` for a student's world."""
        if self.student_id is None:
            return "original"
        return f"{self.student_id}@{self.course}"

    @property
    def key(self):
        """A short fingerprint of the world's numbers (12 hex digits): equal worlds, equal keys.

        >>> World.original().key == World.original().key
        True
        """
        numbers = {name: value for name, value in asdict(self).items()
                   if name not in ("student_id", "course")}
        text = json.dumps(numbers, sort_keys=True)
        return hashlib.sha256(text.encode()).hexdigest()[:12]

    def __repr__(self):
        return f"World({self.name}, key={self.key})"
