"""Run the world for a while and keep what happened, tick by tick, as arrays.

A *tick* is one step of the perception-action loop: command the joints, advance the simulation by
``1 / rate`` seconds, render both cameras (only if something looks at them), and record the truth.
What the vision pipeline (or anything else) makes of the images is recorded next to the truth, so
plots can put the two side by side.

>>> import ivrkit
>>> with ivrkit.Sim(image_size=64) as sim:
...     recording = record_motion(sim, 1.0, progress=False)
>>> recording.t.shape, recording.command.shape
((10,), (10, 4))
"""

from dataclasses import dataclass, field

import numpy as np

from ivrkit.checks import check_choice, check_number
from ivrkit.progress import progress_bar


@dataclass(frozen=True)
class Recording:
    """What happened over a run, one row a tick.

    Attributes
    ----------
    t : (n,) float, seconds
        Simulated time at the end of each tick.
    command : (n, 4) float, radians
        Joint position targets in force during the tick.
    joints : (n, 4) float, radians
        True joint angles at the end of the tick.
    spheres : dict str -> (n, 3) float, metres
        True centres of the four joint spheres.
    target, box : (n, 3) float, metres
        True centres of the orange sphere and the orange box.
    observed : dict str -> (n, ...) float
        What ``observe`` returned each tick, stacked; NaN where it returned None.
    frames : list of (float, (image1, image2))
        The rendered images of the ticks chosen by ``keep_frames``, with their times.
    """

    t: np.ndarray
    command: np.ndarray
    joints: np.ndarray
    spheres: dict
    target: np.ndarray
    box: np.ndarray
    observed: dict = field(default_factory=dict)
    frames: list = field(default_factory=list, repr=False)

    @property
    def end_effector(self):
        """``(n, 3)`` true end-effector positions, metres (the red sphere's centre)."""
        return self.spheres["red"]

    def __repr__(self):
        span = f"{self.t[0]:.2f}..{self.t[-1]:.2f} s" if len(self.t) else "empty"
        return (f"Recording({len(self.t)} ticks, {span}, "
                f"observed={sorted(self.observed)}, {len(self.frames)} frames)")


#: The world's joint signals that :func:`record_motion` can drive by name.
WORLD_SIGNALS = ("sinusoidal_joints", "joint1_moving")


def record_motion(sim, seconds, *, rate=10.0, joints="sinusoidal_joints",
                  observe=None, keep_frames=(), progress=True):
    """Drive the arm along a joint trajectory and record truth (and observations) every tick.

    Parameters
    ----------
    sim : ivrkit.Sim
    seconds : float
        How long to run, simulated seconds.
    rate : float, Hz
        Ticks per simulated second (the original ran its vision at about 10 Hz).
    joints : {"sinusoidal_joints", "joint1_moving"}, callable t -> (4,) radians, or None
        The joint targets commanded at the start of each tick: one of the Sim's world's signals
        by name (task 2.1's, the default, or option 4.1's), a function of time, or None to
        leave the command alone.
    observe : callable (images, cameras) -> dict str -> array or None, optional
        Called every tick with the two rendered images; its values are recorded in
        ``Recording.observed``. Without it no image is rendered except those kept.
    keep_frames : sequence of int
        Indices of the ticks whose images to keep in ``Recording.frames``.
    progress : bool
        Show a progress bar (a widget in notebooks, text elsewhere).

    Returns
    -------
    Recording

    Raises
    ------
    ValueError
        If ``seconds`` or ``rate`` is not positive and finite.
    """
    seconds = check_number("seconds", seconds, low=0, low_open=True)
    rate = check_number("rate", rate, low=0, low_open=True)
    if isinstance(joints, str):
        joints = getattr(sim.world, check_choice("joints", joints, WORLD_SIGNALS))
    ticks = max(1, round(seconds * rate))
    keep = set(int(i) for i in keep_frames)
    rows = {"t": [], "command": [], "joints": [], "target": [], "box": []}
    spheres = {}
    observed = {}
    frames = []
    for tick in progress_bar(range(ticks), enabled=progress, description="simulating"):
        if joints is not None:
            sim.command(joints(sim.t))
        sim.step(1.0 / rate)
        images = sim.render() if observe is not None or tick in keep else None
        truth = sim.truth()
        for name in rows:
            rows[name].append(getattr(truth, name))
        for colour, centre in truth.spheres.items():
            spheres.setdefault(colour, []).append(centre)
        if observe is not None:
            for name, value in observe(images, sim.cameras).items():
                observed.setdefault(name, {})[tick] = value
        if tick in keep:
            frames.append((truth.t, images))
    arrays = {name: np.array(values, dtype=float) for name, values in rows.items()}
    return Recording(spheres={c: np.array(v) for c, v in spheres.items()},
                     observed={name: _stack(values, ticks) for name, values in observed.items()},
                     frames=frames, **arrays)


def _stack(values, ticks):
    """Stack one observed series; ticks where it was None (or missing) become NaN rows."""
    shapes = {np.shape(v) for v in values.values() if v is not None}
    shape = shapes.pop() if len(shapes) == 1 else ()
    stacked = np.full((ticks,) + shape, np.nan)
    for tick, value in values.items():
        if value is not None and np.shape(value) == shape:
            stacked[tick] = value
    return stacked
