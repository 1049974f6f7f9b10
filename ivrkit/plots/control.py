"""Drawing for kinematics and control: the FK table, tracking plots, clearance, a 3-D sketch.

Display only, like :mod:`ivrkit.plots` (whose rqt_plot style and topic names these reuse):
every function takes ``ax=None`` (or ``axes=None``), draws, and returns the axes (or the
animation, or the HTML text); the numbers come from runs of the closed loop (:mod:`ivrkit.loop`).

>>> import numpy as np
>>> html = fk_table_html([("0.5", "-0.5", "0.5", "-0.5")], np.zeros((1, 3)), np.ones((1, 3)))
>>> html.startswith("<table")
True
"""

import html as _html

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import animation

from ivrkit import geometry
from ivrkit.clearance import part_clearances
from ivrkit.plots.series import plot_xyz, rqt_plot
from ivrkit.workspace import workspace_distance

_UNREACHABLE = {"color": "#f0c0c0", "alpha": 0.5, "lw": 0}
# What vision saw, dotted over the truth: colours that stand out on the true lines' blue and red.
_OBSERVED = {"endpos": "#20a020", "target": "#202020"}


def angle_label(angle):
    """Return how the FK table shows a joint angle: ``"π/2"`` for multiples of π/2, else 3 digits.

    Parameters
    ----------
    angle : float, radians

    Returns
    -------
    str

    >>> [angle_label(a) for a in (np.pi / 2, -np.pi, 0.5, 1.0, 0.123456)]
    ['π/2', '-π', '0.5', '1', '0.123']
    """
    n = round(angle / (np.pi / 2))
    if n and abs(angle - n * np.pi / 2) < 1e-9:
        return ("-" if n < 0 else "") + {1: "π/2", 2: "π"}.get(abs(n), f"{abs(n)}π/2")
    return f"{angle:.3g}"


def fk_table_html(q_labels, vision, fk, *, caption=None):
    """Return the report's figure 5 as an HTML table: vision vs FK end effector.

    Parameters
    ----------
    q_labels : sequence of 4 str
        How to show each configuration's joint angles (e.g. ``"π/2"``).
    vision : (n, 3) float, m
        End effector located by vision (NaN rows: not located).
    fk : (n, 3) float, m
        End effector by forward kinematics.
    caption : str, optional

    Returns
    -------
    str
        An HTML ``<table>``; show it with ``IPython.display.HTML``.

    >>> fk_table_html([("π/2", "π/2", "0.1", "0.1")], [[np.nan] * 3], [[6.453, 0.647, 2.2]])[-61:]
    '<td>[6.453, 0.647, 2.200]</td><td>—</td></tr></tbody></table>'
    """
    vision, fk = np.asarray(vision, dtype=float), np.asarray(fk, dtype=float)
    distance = np.linalg.norm(vision - fk, axis=1)

    def vector(v):
        return "—" if np.isnan(v).any() else "[" + ", ".join(f"{x:.3f}" for x in v) + "]"

    head = "".join(f"<th>{h}</th>" for h in ("q1 (rad)", "q2 (rad)", "q3 (rad)", "q4 (rad)",
                                              "vision end effector (m)", "FK end effector (m)",
                                              "distance (m)"))
    rows = []
    for labels, v, f, d in zip(q_labels, vision, fk, distance):
        cells = [_html.escape(str(x)) for x in labels] + [vector(v), vector(f),
                                                          "—" if np.isnan(d) else f"{d:.3f}"]
        rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    caption = f"<caption>{_html.escape(caption)}</caption>" if caption else ""
    return (f'<table style="font-family: monospace">{caption}<thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")


def shade_unreachable(ax, t, target):
    """Shade the times at which the target lies outside the reachable workspace.

    Parameters
    ----------
    ax : matplotlib Axes
    t : (n,) float, seconds
    target : (n, 3) float, m

    Returns
    -------
    ax : matplotlib Axes

    >>> from ivrkit import trajectories
    >>> t = np.linspace(0, 30, 31)
    >>> ax = shade_unreachable(plt.figure().add_subplot(), t, trajectories.target_position(t))
    >>> patch = ax.patches[0]
    >>> round(patch.get_x()), round(patch.get_x() + patch.get_width())
    (15, 28)
    """
    t = np.asarray(t, dtype=float)
    outside = workspace_distance(np.asarray(target, dtype=float)) > 1e-6
    edges = np.flatnonzero(np.diff(np.concatenate([[0], outside.astype(int), [0]])))
    for k, (start, stop) in enumerate(zip(edges[::2], edges[1::2])):
        ax.axvspan(t[start], t[min(stop, len(t) - 1)],
                   label="target out of reach" if k == 0 else None, **_UNREACHABLE)
    return ax


def plot_tracking(run, axes=None, *, estimates=False, box=False):
    """End effector vs target in x, y, z over a run (the report's figures 6–8, or 9–11).

    Parameters
    ----------
    run : ivrkit.loop.Run
    axes : three matplotlib Axes, optional
    estimates : bool
        Also draw what vision saw of the end effector and the target.
    box : bool
        Also draw the box (``/target2/...``), as in figures 9–11.

    Returns
    -------
    axes : list of three matplotlib Axes

    >>> from ivrkit.loop import example_run   # made up: no simulator runs
    >>> [ax.get_ylabel() for ax in plot_tracking(example_run(), box=True)]
    ['x (m)', 'y (m)', 'z (m)']
    """
    series = {"end_effector": run.end_effector, "target": run.target}
    if box:
        series["box"] = run.box
    if estimates:
        series["end_effector_observed"] = run.end_effector_estimate
        series["target_observed"] = run.target_estimate
    axes = plot_xyz(run.t, series, axes)
    for ax in axes:
        for line in ax.get_lines():
            name = line.get_label()
            if name.startswith("/observed"):
                # on top of everything, in a colour of its own: they show where vision saw
                # what the truth says, and where it saw something else
                line.set(ls=(0, (1, 1.2)), lw=1.8, zorder=4,
                         color=_OBSERVED.get(name.split("/")[2].split("_")[0], "k"))
            elif name.startswith("/endpos"):
                line.set(lw=1.3, zorder=3)  # the result, on the target it follows
            else:
                line.set(lw=2.6, zorder=2, alpha=0.8)  # wide, so it shows round the end effector
        shade_unreachable(ax, run.t, run.target)
        ax.get_legend().remove()
    legend_outside(axes[0])
    return axes


def legend_outside(ax, **options):
    """Put the legend of ``ax`` to the right of its data, where it covers nothing.

    Parameters
    ----------
    ax : matplotlib Axes
    **options
        More options for :meth:`matplotlib.axes.Axes.legend` (``fontsize``, ``ncol``, ...).

    Returns
    -------
    ax : matplotlib Axes

    >>> ax = plt.figure().add_subplot()
    >>> _ = ax.plot([0, 1], label="a")
    >>> legend = legend_outside(ax).get_legend()
    >>> ax.figure.canvas.draw()
    >>> bool(legend.get_window_extent().x0 > ax.get_window_extent().x1)
    True
    """
    settings = {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0), "borderaxespad": 0.0,
                "fontsize": 7, "frameon": False}
    settings.update(options)
    ax.legend(**settings)
    return ax


def plot_tracking_error(run, ax=None, *, after=3.0):
    """Distance from the end effector to the target, above the floor the workspace sets.

    Parameters
    ----------
    run : ivrkit.loop.Run
    ax : matplotlib Axes, optional
    after : float, seconds
        Start of the window the RMS in the title covers.

    Returns
    -------
    ax : matplotlib Axes

    >>> from ivrkit.loop import example_run
    >>> plot_tracking_error(example_run()).get_ylabel()
    'distance (m)'
    """
    distance = np.linalg.norm(run.end_effector - run.target, axis=1)
    floor = workspace_distance(run.target)
    whole = "‖x_e − p‖ (end effector to target)"
    # the distance is the sum of the other two, so it lies on one of them: wide and pale
    # underneath, it shows round whichever it follows
    ax = rqt_plot(run.t, {whole: distance,
                          "w(p): target's distance from the reachable workspace": floor,
                          "‖x_e − p‖ − w(p): the tracking error that counts": distance - floor},
                  ax, ylabel="distance (m)", styles={whole: {"lw": 4.0, "alpha": 0.4}})
    ax.fill_between(run.t, 0, floor, color="#c0c0c0", alpha=0.6, lw=0,
                    label="no controller can get closer")
    shade_unreachable(ax, run.t, run.target)
    ax.axvline(after, color="k", lw=0.8, ls="--")
    ax.set_title(f"RMS of ‖x_e − p‖ − w(p) over t ≥ {after:g} s: "
                 f"{run.rms_tracking_error(after=after):.3f} m", fontsize=10)
    return legend_outside(ax, fontsize=8)


def plot_clearance(runs, ax=None, *, parts=("green", "red", "link3")):
    """Arm-to-box clearance over time, one line per run (and per part of the arm).

    Parameters
    ----------
    runs : dict str -> ivrkit.loop.Run
        Label -> run.
    ax : matplotlib Axes, optional
    parts : sequence of str
        Parts of :func:`ivrkit.clearance.part_clearances` to draw dotted next to the whole
        arm's clearance (``()`` for none).

    Returns
    -------
    ax : matplotlib Axes

    >>> from ivrkit.loop import example_run
    >>> plot_clearance({"example": example_run()}).get_ylabel()
    'clearance to the box (m)'
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.2))
    colours = ["#1f3fbf", "#d62020", "#20a020", "#e0a000"]
    # each run's lines thinner than the last one's, so that where runs agree the earlier ones
    # still show round the later ones
    widths = np.linspace(3.2, 1.4, max(len(runs), 2))
    for colour, width, (label, run) in zip(colours, widths, runs.items()):
        ax.plot(run.t, run.clearance, color=colour, lw=width,
                label=f"{label}: whole arm (min {run.clearance.min():.2f} m)")
        spheres = dict(zip(geometry.SPHERE_COLOURS, run.spheres.transpose(1, 0, 2)))
        gaps = part_clearances(spheres, run.box)
        for style, part in zip((":", "-.", "--"), parts):
            ax.plot(run.t, gaps[part], color=colour, lw=max(width / 2, 1.0), ls=style,
                    label=f"{label}: {part}")
    ax.axhline(0, color="k", lw=0.8)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("clearance to the box (m)")
    ax.grid(True, color="#d0d0d0", lw=0.6)
    ax.margins(x=0)
    return legend_outside(ax)


def _box_edges(centre):
    half = np.asarray(geometry.BOX_SIZE) / 2
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
    pairs = [(i, j) for i in range(8) for j in range(i + 1, 8)
             if np.sum(corners[i] != corners[j]) == 1]
    points = centre + corners * half
    return [points[[i, j]] for i, j in pairs]


def animate_run(runs, *, frames=40, size=(4.8, 4.0), dpi=60):
    """A small 3-D sketch of runs overlaid: the arms, the target and the box, over time.

    Parameters
    ----------
    runs : dict str -> ivrkit.loop.Run
        Label -> run; all with the same ticks (the same target and box), one arm colour each.
    frames : int
        Number of frames, spread evenly over the run.
    size : (2,) float, inches
    dpi : float
        Resolution of the frames (the size of the GIF grows with its square).

    Returns
    -------
    matplotlib.animation.FuncAnimation
        Show it with :func:`ivrkit.plots.as_gif` (it plays offline).

    >>> from ivrkit.loop import example_run
    >>> anim = animate_run({"example": example_run()}, frames=3)
    >>> "<script" in anim.to_jshtml()
    True
    """
    fig = plt.figure(figsize=size, dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    ax.set(xlim=(-4, 5), ylim=(-4, 5), zlim=(0, 9), xlabel="x (m)", ylabel="y (m)",
           zlabel="z (m)")
    ax.view_init(elev=18, azim=-50)
    first = next(iter(runs.values()))
    ticks = np.linspace(0, len(first.t) - 1, frames).round().astype(int)
    colours = ["#808080", "#1f3fbf", "#20a020", "#d62020"]
    arms = []
    for colour, (label, run) in zip(colours, runs.items()):
        arm, = ax.plot([], [], [], "-o", color=colour, lw=3, ms=4, label=label)
        trail, = ax.plot([], [], [], color=colour, lw=0.8)
        arms.append((run, arm, trail))
    target, = ax.plot([], [], [], "o", color="#ff9919", ms=9, label="target sphere")
    box = [ax.plot([], [], [], color="#ff9919", lw=1.2)[0] for _ in range(12)]
    ax.legend(loc="upper left", fontsize=7)
    title = ax.set_title("", fontsize=9)
    fig.tight_layout()

    def draw(i):
        tick = ticks[i]
        for run, arm, trail in arms:
            points = run.spheres[tick]
            arm.set_data_3d(points[:, 0], points[:, 1], points[:, 2])
            path = run.end_effector[: tick + 1]
            trail.set_data_3d(path[:, 0], path[:, 1], path[:, 2])
        target.set_data_3d(*first.target[tick][:, None])
        for line, edge in zip(box, _box_edges(first.box[tick])):
            line.set_data_3d(edge[:, 0], edge[:, 1], edge[:, 2])
        title.set_text(f"t = {first.t[tick]:.1f} s")
        return []

    anim = animation.FuncAnimation(fig, draw, frames=len(ticks), interval=150, blit=False)
    plt.close(fig)
    return anim
