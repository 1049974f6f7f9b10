"""Figures of the student's own stages: their colour masks, their sphere centres, and their
joint angles judged by the report's bar.

Display only, like the rest of :mod:`ivrkit.plots`: every function takes ``ax=None`` (or
``axes=None``), draws what it is given, and returns the axes. The numbers come from the
student's functions (or the kit's stand-ins), never from here.

>>> import numpy as np
>>> image = np.full((20, 20, 3), 255, np.uint8)
>>> masks = {"red": np.zeros((20, 20), bool)}
>>> axes = show_masks(image, masks)
>>> axes[1].get_title()
'your masks'
"""

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.colors import ListedColormap

from ivrkit.plots.series import HALO, place_legend, plot_joints
from ivrkit.plots.vision import PART_COLOURS, _pixel_axes

#: Colours that masks are drawn in, by the colour's name; others are drawn in grey.
_MASK_COLOURS = {"yellow": "gold", "blue": "royalblue", "green": "limegreen", "red": "crimson",
                 "orange": "darkorange"}

#: Colours of :func:`plot_joints_against_bar`'s estimates and their errors, one per estimate.
_ESTIMATE_COLOURS = ("#8020c0", "#e07000", "#20a0c0")

#: Markers of :func:`show_centres`, in the order labels come.
_MARKERS = ("o", "s", "D", "^", "v")


def show_masks(image, masks, *, axes=None, zoom=None, title=None):
    """The image next to the pixels each mask claims, in the mask's colour.

    Pixels that two masks claim are drawn black: a labelling should give a pixel one colour.

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB
    masks : dict str -> (H, W) bool
        Colour name (``"red"``, ``"orange"``, ...) -> its pixels.
    axes : pair of matplotlib Axes, optional
    zoom : (u_min, u_max, v_min, v_max), optional
    title : str, optional
        Title of the image panel.

    Returns
    -------
    axes : pair of matplotlib Axes

    Raises
    ------
    ValueError
        If a mask's shape is not the image's ``(H, W)``.
    """
    height, width = np.shape(image)[:2]
    labels = np.zeros((height, width), np.uint8)
    count = np.zeros((height, width), np.uint8)
    names = list(masks)
    for index, name in enumerate(names, start=1):
        mask = np.asarray(masks[name], dtype=bool)
        if mask.shape != (height, width):
            raise ValueError(f"masks[{name!r}] must have the image's shape {(height, width)}, "
                             f"got {mask.shape}")
        labels[mask] = index
        count += mask
    labels[count > 1] = len(names) + 1
    palette = ListedColormap(["white"] + [_MASK_COLOURS.get(n, "grey") for n in names] + ["black"])
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 5))
    axes[0].imshow(image)
    axes[1].imshow(labels, cmap=palette, vmin=-0.5, vmax=len(names) + 1.5,
                   interpolation="nearest")
    axes[0].set_title(title or "image", fontsize=10)
    axes[1].set_title("your masks", fontsize=10)
    return _pixel_axes(axes, zoom)


def show_centres(image, centres, *, truth=None, colour="black", ax=None, margin=30,
                 title=None):
    """Zoom on one sphere: several estimates of its centre, and the true one.

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB
    centres : dict str -> (2,) float or None
        Label (e.g. ``"your find_spheres"``, ``"centroid"``) -> pixel ``uv``; None is left out.
    truth : (2,) float, optional
        Where the camera model projects the true centre; drawn as a cross, and the view is
        centred on it.
    colour : str
        The sphere's colour name, for the markers.
    ax : matplotlib Axes, optional
    margin : float, pixels
        Half the width of the view.
    title : str, optional

    Returns
    -------
    ax : matplotlib Axes

    >>> image = np.full((60, 60, 3), 255, np.uint8)
    >>> ax = show_centres(image, {"mine": (30.0, 30.0), "none": None}, truth=(30.2, 29.8))
    >>> [line.get_label() for line in ax.lines]
    ['mine', 'truth']
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(4.8, 4.8))
    ax.imshow(image)
    shown = [np.asarray(uv, float) for uv in centres.values() if uv is not None]
    middle = np.asarray(truth, float) if truth is not None else (
        np.mean(shown, axis=0) if shown else np.array(np.shape(image)[1::-1]) / 2)
    marker_colour = PART_COLOURS.get(colour, colour)
    for i, (label, uv) in enumerate(item for item in centres.items() if item[1] is not None):
        ax.plot(*uv, _MARKERS[i % len(_MARKERS)], ls="none", ms=9, mfc="none", mew=1.8,
                mec=marker_colour if i == 0 else "black", label=label, path_effects=list(HALO))
    if truth is not None:
        ax.plot(*truth, "x", ms=9, mew=1.6, color="black", label="truth", path_effects=list(HALO))
    ax.set_xlim(middle[0] - margin, middle[0] + margin)
    ax.set_ylim(middle[1] + margin, middle[1] - margin)
    ax.set_xlabel("u (px)")
    ax.set_ylabel("v (px)")
    if title:
        ax.set_title(title, fontsize=10)
    ax.legend(loc="upper left", fontsize=8, framealpha=0.85)
    return ax


def plot_joints_against_bar(recording, estimates, *, bar=0.15, axes=None, error_axes=None,
                            joints=(2, 3, 4), title=None, moments=()):
    """Figures 1–3 (or option 4.1's four): each joint's estimate over its command and its true
    angle, with the command ± ``bar`` shaded, and under it a panel of the estimate's error.

    The report's requirement was an estimate within ``bar`` of the command at every frame: an
    estimate that leaves the shaded band, or has a gap (NaN), misses it there. The estimate is
    drawn as dots, so that it shows where it lies on the command and the true angle; the panel
    under each joint draws it minus the true angle (vision's own error) and minus the command
    (what the bar judges). Legends sit right of the axes, over no data.

    Parameters
    ----------
    recording : ivrkit.recorder.Recording
    estimates : dict str -> (n, 3) or (n, 4) float, radians
        Label -> estimated q2, q3, q4 per tick, or q1..q4 (see :func:`ivrkit.plots.plot_joints`).
    bar : float, radians
        Half-width of the band around the command.
    axes, error_axes : sequences of matplotlib Axes, optional
        One per joint each: where the angles and their errors go. Without ``axes``, a figure
        with both is made; with ``axes`` but no ``error_axes``, no error panels are drawn.
    joints : sequence of int
        Which joints to plot: of 2, 3, 4 with ``(n, 3)`` estimates, of 1–4 with ``(n, 4)``.
    title : str, optional
        Drawn over the first axes (e.g. which stages made the estimates).
    moments : sequence of float, seconds
        Times to mark with dotted lines on every axes (e.g. when q3 reaches ±π/2).

    Returns
    -------
    axes : list of matplotlib Axes
        The angles' axes, one per joint (the error panels are ``ax.error_panel``).

    >>> from types import SimpleNamespace
    >>> t = np.linspace(0.1, 3, 30)
    >>> recording = SimpleNamespace(t=t, command=np.zeros((30, 4)), joints=np.zeros((30, 4)))
    >>> axes = plot_joints_against_bar(recording, {"yours": np.zeros((30, 3))}, title="mine")
    >>> axes[0].get_title(), len(axes[0].collections), axes[0].error_panel.get_ylabel()
    ('mine', 1, 'error (rad)')
    >>> four = plot_joints_against_bar(recording, {"yours": np.zeros((30, 4))}, joints=(1, 2, 3, 4))
    >>> [ax.get_ylabel() for ax in four]
    ['q1 (rad)', 'q2 (rad)', 'q3 (rad)', 'q4 (rad)']
    """
    if axes is None:
        axes, error_axes = _joint_and_error_axes(len(joints))
    axes = plot_joints(recording, joints, axes, estimates=estimates)
    for k, (ax, joint) in enumerate(zip(axes, joints)):
        command = recording.command[:, joint - 1]
        ax.fill_between(recording.t, command - bar, command + bar, color="#c0e0c0", alpha=0.5,
                        lw=0, zorder=0, label=f"command ± {bar:g} rad")
        observed = [line for line in ax.lines if line.get_label().startswith("/observed/")]
        for i, line in enumerate(observed):             # the estimates: dots on the lines
            line.set(marker="o", ms=3.0, lw=0.6, mec="white", mew=0.3, zorder=3,
                     color=_ESTIMATE_COLOURS[i % len(_ESTIMATE_COLOURS)])
        for line in ax.lines:
            if line.get_label().endswith("/command"):          # the command: broad and pale
                line.set(lw=3.2, alpha=0.45)
        ax.error_panel = None if error_axes is None else _plot_joint_errors(
            error_axes[k], recording, estimates, joint, bar)
        for panel in (ax, ax.error_panel):
            if panel is not None:
                for moment in moments:
                    panel.axvline(moment, color="grey", ls=":", lw=1.2, zorder=1)
                place_legend(panel, "outside")
    if title:
        axes[0].set_title(title, fontsize=10)
    return axes


def _joint_and_error_axes(n):
    """A figure of ``n`` joints, each an angle axes over a short error axes, all sharing t."""
    figure = plt.figure(figsize=(11, 3.6 * n), layout="constrained")
    outer = figure.add_gridspec(n, 1)
    axes, error_axes = [], []
    for k in range(n):
        inner = outer[k].subgridspec(2, 1, height_ratios=(2.6, 1.0), hspace=0.0)
        share = axes[0] if axes else None
        axes.append(figure.add_subplot(inner[0], sharex=share))
        error_axes.append(figure.add_subplot(inner[1], sharex=axes[0]))
        axes[-1].tick_params(labelbottom=False)
    return axes, error_axes


def _plot_joint_errors(ax, recording, estimates, joint, bar):
    """One joint's estimates minus its true angle (solid) and minus its command (dashed), on
    ``ax``, with ± ``bar`` shaded."""
    worst = 0.0
    for i, (label, values) in enumerate(estimates.items()):
        values = np.asarray(values)
        estimate = values[:, joint - (1 if values.shape[1] == 4 else 2)]
        name = "" if len(estimates) == 1 else f" ({label})"
        colour = _ESTIMATE_COLOURS[i % len(_ESTIMATE_COLOURS)]
        errors = (estimate - recording.joints[:, joint - 1],
                  estimate - recording.command[:, joint - 1])
        ax.plot(recording.t, errors[0], color=colour, lw=1.2, label=f"estimate - true q{joint}{name}")
        ax.plot(recording.t, errors[1], color=colour, lw=0.7, ls="--", alpha=0.7,
                label=f"estimate - command{name}")
        if np.isfinite(errors).any():
            worst = max(worst, float(np.nanmax(np.abs(errors))))
    ax.axhspan(-bar, bar, color="#c0e0c0", alpha=0.5, lw=0, zorder=0, label=f"± {bar:g} rad")
    ax.axhline(0, color="black", lw=0.6)
    # Scaled to the errors, so that small ones show (the band then fills the panel), but never
    # finer than a fifth of the bar.
    limit = max(1.25 * worst, bar / 5)
    ax.set_ylim(-limit, limit)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("error (rad)")
    ax.grid(True, color="#d0d0d0", lw=0.6)
    ax.margins(x=0)
    return ax
