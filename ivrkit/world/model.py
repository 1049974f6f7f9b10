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

import functools
import hashlib
import json
import math
from dataclasses import asdict, dataclass

import numpy as np

from ivrkit.checks import check_array, check_choice, check_q
from ivrkit.world.parts import JointSignals, LightSweep, Orbit

#: What :meth:`World.for_student` hashes: the kit's name for this generator, the course and the
#: student's id. Changing it changes every student's world.
SEED_TEXT = "ivrkit.World.for_student/1\0{course}\0{student_id}"

#: The seed of :meth:`World.original`'s ``box="near"`` variant.
NEAR_BOX_SEED = 15

#: The ten configurations of the report's table (figure 5), radians.
REPORT_CONFIGURATIONS = (
    (0.5, -0.5, 0.5, -0.5), (-0.5, 0.5, -0.5, 0.5), (0.5, 0.5, 0.5, 0.5),
    (-0.5, -0.5, -0.5, -0.5), (1.0, 0.5, -1.0, 0.5), (0.5, 1.0, -1.0, 0.5),
    (math.pi / 2, math.pi / 2, 0.1, 0.1), (math.pi, math.pi / 2, 0.1, 0.1),
    (-math.pi / 2, math.pi / 2, 1.0, 0.5), (-math.pi, math.pi / 2, 0.1, 0.1),
)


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
    def original(cls, *, box="report"):
        """The report's world: the assignment's signals, paths, light and table.

        Parameters
        ----------
        box : {"report", "near"}
            ``"report"`` (the default) is the report's box, which never comes within 1.2 m of
            the arm; ``"near"`` puts the box on a path drawn like a student's
            (:func:`ivrkit.world.draw.draw_box`, seed :data:`NEAR_BOX_SEED`), where links 2 and
            3 pass close and the null space matters. Everything else is the report's.

        Returns
        -------
        World

        Raises
        ------
        ValueError
            If ``box`` is not one of the two.

        >>> world = World.original()
        >>> world.box_position(0.0), round(world.ambient_light(7.5), 3)
        (array([4. , 2.2, 7. ]), 0.1)
        >>> World.original(box="near").box_position == world.box_position
        False
        """
        check_choice("box", box, ("report", "near"))
        half_pi = math.pi / 2
        target = Orbit((0.5, 0.0, 6.5), (2.5, 0.0, 0.0), (0.0, 2.5, 1.0), 30.0)
        if box == "report":
            box_path = Orbit((2.0, 2.2, 7.0), (2.0, 0.0, 0.0), (0.0, 1.5, 0.0), 30.0)
        else:
            box_path = _near_box(target)
        return cls(
            sinusoidal_joints=JointSignals((0.0, half_pi, half_pi, half_pi), (30, 30, 36, 40)),
            joint1_moving=JointSignals((math.pi, half_pi, half_pi, half_pi), (30, 30, 36, 40)),
            target_position=target, box_position=box_path,
            ambient_light=LightSweep(0.4, 0.3, 10.0),
            configurations=REPORT_CONFIGURATIONS)

    @classmethod
    def for_student(cls, student_id, *, course):
        """A student's own world: seeded from the course and the id, the same on every machine.

        The seed is the first 16 bytes of the SHA-256 of :data:`SEED_TEXT` (never Python's
        ``hash``, which changes between runs). One ``numpy.random.Generator`` draws, in order,
        task 2.1's joint signals, the target's path, the box's path, option 4.1's joint 1, the
        light and the ten configurations, each from the ranges of :mod:`ivrkit.world.draw`
        (chosen to keep the assignment's character: joints swinging 60–100 % of their limits
        in 12–40 s from q = 0, q3 through ±π/2 and option 4.1's q1 through ±π in the first
        30 s, a sphere hidden behind the arm at some moment, a target circling about 4 m
        above the shoulder and leaving the workspace for part of its 20–40 s period, a box
        that links 2/3 pass through without avoidance and clear with it, a light sweeping
        within 0.05–0.8 every 6–20 s, a table like the report's). A part that breaks
        one of :func:`ivrkit.world.invariants.world_invariants` is drawn again from the same
        generator (a box that no draw fits, with a new target; a target the arm's motion always
        covers, with new signals), so every world returned
        passes :meth:`check`.

        Parameters
        ----------
        student_id : str
            The student's id, e.g. ``"s1234567"``; non-empty, without surrounding spaces.
        course : str
            The course (and year), e.g. ``"ivr-2027"``: the same id gets another world in
            another course.

        Returns
        -------
        World
            With ``student_id`` and ``course`` set, so ``name`` is ``"<id>@<course>"``.

        Raises
        ------
        TypeError
            If ``student_id`` or ``course`` is not a string.
        ValueError
            If either is empty or has spaces at its ends.

        >>> world = World.for_student("s1234567", course="ivr-2027")
        >>> world.name, world.key == World.for_student("s1234567", course="ivr-2027").key
        ('s1234567@ivr-2027', True)
        >>> world.key == World.for_student("s7654321", course="ivr-2027").key
        False
        >>> all(i.holds for i in world.check())
        True
        >>> World.for_student(" s1", course="ivr-2027")
        Traceback (most recent call last):
        ...
        ValueError: student_id must be a non-empty string without spaces at its ends, got ' s1'
        """
        from ivrkit.world import draw  # on first use: it starts a pybullet client, import ivrkit does not

        student_id, course = _label("student_id", student_id), _label("course", course)
        text = SEED_TEXT.format(course=course, student_id=student_id)
        seed = int.from_bytes(hashlib.sha256(text.encode("utf-8")).digest()[:16], "big")
        rng = np.random.default_rng(seed)
        for _ in range(draw.MAX_DRAWS):
            signals = draw.draw_signals(rng)
            target = draw.draw_target(rng, signals)
            box = None if target is None else draw.draw_box(rng, target)
            if box is not None:
                break
        else:
            raise RuntimeError(f"no target and box passed their invariants in "
                               f"{draw.MAX_DRAWS} draws")
        joint1 = draw.draw_joint1(rng, signals)
        light = draw.draw_light(rng)
        configurations = draw.draw_configurations(rng, target)
        return cls(sinusoidal_joints=signals, joint1_moving=joint1, target_position=target,
                   box_position=box, ambient_light=light, configurations=configurations,
                   student_id=student_id, course=course)

    def to_dict(self):
        """The world as plain numbers (dicts, lists, floats and strings), JSON's types.

        >>> import json
        >>> world = World.original()
        >>> World.from_dict(json.loads(json.dumps(world.to_dict()))) == world
        True
        """
        return json.loads(json.dumps(asdict(self)))

    @classmethod
    def from_dict(cls, numbers):
        """The world that :meth:`to_dict` gave ``numbers``: equal, with the same :attr:`key`.

        Raises
        ------
        TypeError, ValueError
            If ``numbers`` lacks a part, has one too many, or a part is not a world's.
        """
        if not isinstance(numbers, dict):
            raise TypeError(f"numbers must be a dict (World.to_dict), got "
                            f"{type(numbers).__name__}")
        parts = {"sinusoidal_joints": JointSignals, "joint1_moving": JointSignals,
                 "target_position": Orbit, "box_position": Orbit, "ambient_light": LightSweep}
        try:
            return cls(**{name: parts[name](**value) if name in parts else value
                          for name, value in numbers.items()})
        except TypeError as error:
            raise TypeError(f"numbers must be a World.to_dict(): {error}") from None

    def check(self):
        """Every invariant of this world (:func:`ivrkit.world.invariants.world_invariants`).

        Returns
        -------
        list of ivrkit.world.invariants.Invariant
            Each with ``name``, ``value``, ``bound``, ``margin`` and ``holds``.

        >>> [i.name for i in World.original().check() if not i.holds][0]
        'sinusoidal_joints: lowest sphere above the floor'
        """
        from ivrkit.world import invariants  # on first use, as in for_student

        return invariants.world_invariants(self)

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


def _label(name, value):
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, got {type(value).__name__}")
    if not value or value != value.strip():
        raise ValueError(f"{name} must be a non-empty string without spaces at its ends, "
                         f"got {value!r}")
    return value


@functools.lru_cache(maxsize=None)
def _near_box(target):
    from ivrkit.world import draw  # on first use, as in for_student

    box = draw.draw_box(np.random.default_rng(NEAR_BOX_SEED), target)
    if box is None:
        raise RuntimeError(f"no box path near the arm for the report's target (seed "
                           f"{NEAR_BOX_SEED})")
    return box
