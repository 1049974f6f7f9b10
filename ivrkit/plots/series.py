"""Drawing: camera frames with detections marked, and time series that look like rqt_plot.

Display only: every function takes ``ax=None`` (or ``axes=None``), draws, and returns the axes;
nothing here computes results. matplotlib is imported here and nowhere in the compute modules.

Series are labelled with the topic names of the original ROS assignment, so the figures read
like the report's, for example :func:`topic` ``("joint_command", 2)`` is
``/robot/joint2_position_controller/command``.

>>> topic("joint_command", 2)
'/robot/joint2_position_controller/command'
>>> topic("target", "x")
'/target/x_position_controller/command'
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib import patheffects

_TOPICS = {
    "joint_command": "/robot/joint{}_position_controller/command",
    "joint_state": "/robot/joint_states/joint{}",
    "joint_observed": "/observed/joint{}",
    "target": "/target/{}_position_controller/command",
    "target_observed": "/observed/target_{}",
    "box": "/target2/{0}2_position_controller/command",
    "box_observed": "/observed/box_{}",
    "end_effector": "/endpos/{}",
    "end_effector_observed": "/observed/endpos_{}",
}

# rqt_plot's palette: its first series are blue, red, green, ...
#: How the two camera views are titled.
CAMERA_TITLES = ("camera 1: yz plane (looking along -x)", "camera 2: xz plane (looking along +y)")

_RQT_COLOURS = ["#1f3fbf", "#d62020", "#20a020", "#e0a000", "#8020c0", "#20a0c0"]


def topic(kind, index):
    """The original assignment's topic name for a series.

    Parameters
    ----------
    kind : str
        One of ``"joint_command"``, ``"joint_state"``, ``"joint_observed"`` (index: joint number
        1–4), ``"target"``, ``"target_observed"``, ``"box"``, ``"box_observed"``,
        ``"end_effector"``, ``"end_effector_observed"`` (index: axis ``"x"``, ``"y"``, ``"z"``).
    index : int or str

    Raises
    ------
    ValueError
        If ``kind`` is not one of those.
    """
    if kind not in _TOPICS:
        raise ValueError(f"kind must be one of {tuple(_TOPICS)!r}, got {kind!r}")
    return _TOPICS[kind].format(index)


#: Where :func:`place_legend` puts a legend: over the axes' upper left corner, or right of them
#: (over no data).
LEGEND_PLACES = {"inside": {"loc": "upper left", "framealpha": 0.85},
                 "outside": {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0),
                             "borderaxespad": 0.0, "framealpha": 0.85}}


def place_legend(ax, where="inside"):
    """Draw ``ax``'s legend in one of :data:`LEGEND_PLACES`.

    Parameters
    ----------
    ax : matplotlib Axes
    where : {"inside", "outside"}

    Returns
    -------
    matplotlib.legend.Legend

    Raises
    ------
    ValueError
        For another ``where``.

    >>> _, ax = plt.subplots()
    >>> _ = ax.plot([0, 1], label="a")
    >>> bool(place_legend(ax, "outside").get_bbox_to_anchor().x0 > ax.get_window_extent().x1)
    True
    """
    if where not in LEGEND_PLACES:
        raise ValueError(f"where must be one of {tuple(LEGEND_PLACES)}, got {where!r}")
    return ax.legend(fontsize=8, **LEGEND_PLACES[where])


def rqt_plot(t, series, ax=None, *, ylabel="", title=None, styles=None, legend="inside"):
    """Plot time series the way rqt_plot does: time on x, one labelled line per topic.

    Parameters
    ----------
    t : (n,) float, seconds
    series : dict str -> (n,) float
        Topic name -> values; NaN values (nothing observed) leave gaps.
    ax : matplotlib Axes, optional
    ylabel : str
        Quantity and unit, e.g. ``"angle (rad)"``.
    title : str, optional
    styles : dict str -> dict, optional
        Extra line properties per topic (e.g. ``{"/observed/joint2": {"ls": "--"}}``).
    legend : {"inside", "outside"}
        Where the legend goes (:func:`place_legend`): "outside" keeps it off the data.

    Returns
    -------
    ax : matplotlib Axes

    >>> ax = rqt_plot([0, 1, 2], {"/robot/joint2_position_controller/command": [0, .5, 1]},
    ...               ylabel="angle (rad)")
    >>> ax.get_xlabel()
    'time (s)'
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(9, 3.2))
    styles = styles or {}
    for i, (name, values) in enumerate(series.items()):
        props = {"color": _RQT_COLOURS[i % len(_RQT_COLOURS)], "lw": 1.4}
        props.update(styles.get(name, {}))
        ax.plot(t, values, label=name, **props)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title)
    ax.grid(True, color="#d0d0d0", lw=0.6)
    ax.set_facecolor("white")
    place_legend(ax, legend)
    ax.margins(x=0)
    return ax


#: A white edge round a marker's strokes: it keeps the marker visible on a part of its own
#: colour (a red ring on the red sphere) and on a dark link.
HALO = (patheffects.withStroke(linewidth=3.2, foreground="white"),)

#: The shapes of :func:`mark_style`, in the order labels come: a ring round the part, then
#: crosses and hollow shapes.
_MARK_SHAPES = ("o", "x", "+", "s", "D")


def mark_style(i, colour, *, size=14):
    """How the ``i``-th label's points are marked on an image: a shape of its own
    (:data:`_MARK_SHAPES`), in ``colour``, with a white edge that keeps it visible on anything,
    a part of its own colour included.

    Parameters
    ----------
    i : int
        Which label (0 first).
    colour : colour
    size : float, points

    Returns
    -------
    dict
        Keyword arguments for ``ax.plot``.

    >>> [mark_style(i, "red")["marker"] for i in range(3)]
    ['o', 'x', '+']
    """
    shape = _MARK_SHAPES[i % len(_MARK_SHAPES)]
    hollow = shape not in "+x"
    return {"marker": shape, "ms": size * (1.3 if shape == "o" else 0.8), "mew": 1.6,
            "mec": colour, "mfc": "none" if hollow else colour, "color": colour,
            "path_effects": list(HALO)}


def show_cameras(images, *, marks=None, axes=None, titles=None, zoom=None):
    """Show the two camera images side by side, with points marked on them.

    Parameters
    ----------
    images : pair of (H, W, 3) uint8 RGB
    marks : dict str -> pair of ((2,) float or None), optional
        Label -> the pixel to mark in each image (None: nothing found there); each label gets
        a marker of its own shape, white-edged (:func:`mark_style`), so that it shows on a part
        of its own colour and on another label's marker at the same pixel.
    axes : pair of matplotlib Axes, optional
    titles : pair of str, optional
    zoom : (u_min, u_max, v_min, v_max), optional
        Show only that window of pixels.

    Returns
    -------
    axes : pair of matplotlib Axes

    >>> image = np.zeros((8, 8, 3), np.uint8)
    >>> axes = show_cameras([image, image], marks={"red": [(2.0, 3.0), None]})
    >>> len(axes)
    2
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 5))
    titles = titles or CAMERA_TITLES
    for k, (ax, image) in enumerate(zip(axes, images)):
        ax.imshow(image)
        for i, (label, points) in enumerate((marks or {}).items()):
            point = points[k]
            if point is not None:
                ax.plot(*point, ls="none", label=label, **mark_style(i, _RQT_COLOURS[i % 6]))
        if zoom is not None:
            ax.set_xlim(zoom[0], zoom[1])
            ax.set_ylim(zoom[3], zoom[2])
        ax.set_title(titles[k], fontsize=10)
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
        if ax.get_legend_handles_labels()[1]:
            ax.legend(loc="lower right", fontsize=8)
    return axes


def plot_joints(recording, joints=(2, 3, 4), axes=None, *, estimates=None):
    """Commanded and true (and optionally estimated) joint angles over a recording, one axes each.

    Parameters
    ----------
    recording : ivrkit.recorder.Recording
    joints : sequence of int
        Joint numbers 1–4 to plot (with ``(n, 3)`` estimates, 2–4 only).
    axes : sequence of matplotlib Axes, optional
    estimates : dict str -> (n, 3) or (n, 4) float, radians, optional
        Method name -> estimated q2, q3, q4 per tick, or q1..q4 (option 4.1); NaN: none. The
        first is labelled with the original topic ``/observed/jointN``, the others with the
        method's name after it.

    Returns
    -------
    axes : list of matplotlib Axes
    """
    if axes is None:
        _, axes = plt.subplots(len(joints), 1, figsize=(9, 2.8 * len(joints)), sharex=True,
                               squeeze=False)
        axes = list(axes[:, 0])
    for ax, joint in zip(axes, joints):
        series = {topic("joint_command", joint): recording.command[:, joint - 1],
                  topic("joint_state", joint): recording.joints[:, joint - 1]}
        styles = {topic("joint_state", joint): {"ls": "--"}}
        for i, (method, values) in enumerate((estimates or {}).items()):
            name = topic("joint_observed", joint) + ("" if i == 0 else f" ({method})")
            values = np.asarray(values)
            series[name] = values[:, joint - (1 if values.shape[1] == 4 else 2)]
            styles[name] = {"lw": 1.0, "ls": "-" if i == 0 else ":"}
        rqt_plot(recording.t, series, ax, ylabel=f"q{joint} (rad)", styles=styles)
        ax.label_outer()
    return axes


def plot_xyz(t, series_by_axis, axes=None, *, unit="m", legend="inside", styles=None):
    """Three rqt-style plots, one per world axis x, y, z.

    Parameters
    ----------
    t : (n,) float, seconds
    series_by_axis : dict str -> (kind, (n, 3) float)
        Legend kind (see :func:`topic`) -> positions, metres; each column goes to its axis.
    axes : three matplotlib Axes, optional
    unit : str
        Unit of the positions, for the y labels.
    legend : {"inside", "outside"}
        Where each axes' legend goes (see :func:`rqt_plot`).
    styles : dict str -> dict, optional
        Legend kind -> extra line properties on every axis (e.g.
        ``{"target_observed": {"ls": "none", "marker": "o"}}``: dots over the truth's line).

    Returns
    -------
    axes : list of three matplotlib Axes

    >>> axes = plot_xyz(np.arange(3.0), {"target": np.zeros((3, 3))}, legend="outside")
    >>> [ax.get_ylabel() for ax in axes]
    ['x (m)', 'y (m)', 'z (m)']
    """
    if axes is None:
        _, axes = plt.subplots(3, 1, figsize=(9, 7.5), sharex=True)
    for k, (ax, axis) in enumerate(zip(axes, "xyz")):
        series = {topic(kind, axis): np.asarray(values)[:, k] for kind, values in
                  series_by_axis.items()}
        props = {topic(kind, axis): style for kind, style in (styles or {}).items()}
        rqt_plot(t, series, ax, ylabel=f"{axis} ({unit})", legend=legend, styles=props)
        ax.label_outer()
    return list(axes)


def as_gif(anim, *, fps=8):
    """An animation as an inline GIF image: it plays offline, with no JavaScript or web fonts.

    (``to_jshtml`` draws its buttons with icons fetched from the internet, which a closed
    network or an offline laptop cannot load.)

    Parameters
    ----------
    anim : matplotlib.animation.Animation
    fps : float
        Frames per second.

    Returns
    -------
    IPython.display.Image
        Displays as the animation in a notebook; its ``data`` holds the GIF bytes.

    >>> from matplotlib import animation
    >>> fig, ax = plt.subplots(figsize=(1, 1), dpi=20)
    >>> anim = animation.FuncAnimation(fig, lambda i: ax.plot([0, i]), frames=3)
    >>> as_gif(anim).data[:6]
    b'GIF89a'
    """
    import tempfile
    from pathlib import Path

    from IPython.display import Image
    from matplotlib.animation import PillowWriter

    with tempfile.TemporaryDirectory() as folder:
        path = Path(folder) / "animation.gif"
        anim.save(path, writer=PillowWriter(fps=fps))
        return Image(data=path.read_bytes(), format="gif")


def mark_world(world, fig=None):
    """Write which world a figure shows in its bottom right corner: ``world s1234567@ivr``.

    Parameters
    ----------
    world : ivrkit.World
    fig : matplotlib.figure.Figure, optional
        The current figure by default.

    Returns
    -------
    matplotlib.text.Text

    >>> from ivrkit import World
    >>> mark_world(World.original()).get_text()
    'world original'
    """
    fig = plt.gcf() if fig is None else fig
    return fig.text(0.995, 0.005, f"world {world.name}", ha="right", va="bottom", fontsize=8,
                    color="0.4")
