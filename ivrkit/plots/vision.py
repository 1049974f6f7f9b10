"""Drawing for the vision notebooks: detections on camera frames, colour labels, templates,
and error tables and plots.

Display only, like :mod:`ivrkit.plots` (whose rqt_plot style and topic names these reuse):
every function takes ``ax=None`` (or ``axes=None``), draws, and returns the axes (or the HTML
text); the numbers come from the vision being shown (in notebooks 02-04, the student's). matplotlib is imported here and in the other
``plots`` modules only.

>>> html = error_table_html({"naive": {"red": [0.1, 0.5]}, "pinhole": {"red": [0.01, 0.02]}})
>>> html.startswith("<table")
True
"""

import html as _html

import matplotlib.pyplot as plt
import numpy as np

from ivrkit import geometry
from ivrkit.plots.series import CAMERA_TITLES, HALO, plot_joints, rqt_plot

#: Marker colours for the parts, in matplotlib's names.
PART_COLOURS = {"yellow": "gold", "blue": "royalblue", "green": "limegreen", "red": "crimson",
                "target": "darkorange", "box": "saddlebrown"}



def show_detections(images, found, *, truth=None, axes=None, zoom=None, titles=None):
    """Show both camera images with what vision found marked, and optionally the truth.

    Parameters
    ----------
    images : pair of (H, W, 3) uint8 RGB
    found : pair of dict str -> (2,) float or None
        Per camera, part name (``"red"``, ``"target"``, ...) -> the pixel vision found; drawn as
        an open circle in the part's colour, white-edged so that it shows on the part.
    truth : pair of dict str -> (2,) float, optional
        Per camera, the true projections; drawn as small black crosses.
    axes : pair of matplotlib Axes, optional
    zoom : (u_min, u_max, v_min, v_max), optional
        Show only that window of pixels.
    titles : pair of str, optional

    Returns
    -------
    axes : pair of matplotlib Axes

    >>> image = np.full((40, 40, 3), 255, np.uint8)
    >>> axes = show_detections([image, image], [{"red": (10.0, 12.0)}, {"red": None}])
    >>> len(axes[0].lines)
    1
    """
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 5))
    for k, (ax, image) in enumerate(zip(axes, images)):
        ax.imshow(image)
        for part, uv in found[k].items():
            if uv is not None:
                ax.plot(*uv, "o", ms=13, mfc="none", mew=1.8, color=PART_COLOURS.get(part, "k"),
                        label=f"{part} found", path_effects=list(HALO))
        if truth is not None:
            points = [uv for uv in truth[k].values() if uv is not None]
            if points:
                ax.plot(*np.transpose(points), "x", ms=5, mew=1.2, color="black", label="truth",
                        path_effects=list(HALO))
        if zoom is not None:
            ax.set_xlim(zoom[0], zoom[1])
            ax.set_ylim(zoom[3], zoom[2])
        ax.set_title((titles or CAMERA_TITLES)[k], fontsize=10)
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
    labelled = [ax for ax in axes if ax.get_legend_handles_labels()[0]]
    if labelled:
        labelled[-1].legend(loc="upper left", fontsize=7, ncol=2)
    return axes


def show_labels(image, labels, *, axes=None, zoom=None, title=None):
    """The image next to a label for each pixel (as notebook 04's hue bands give them).

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB
    labels : (H, W) int
        0 background, 1-5 the hue bands of ``geometry``'s colours, 6 dark, 7 other.
    axes : pair of matplotlib Axes, optional
    zoom : (u_min, u_max, v_min, v_max), optional
    title : str, optional
        Title of the image panel.

    Returns
    -------
    axes : pair of matplotlib Axes

    >>> axes = show_labels(np.full((20, 20, 3), 255, np.uint8), np.zeros((20, 20), int))
    >>> axes[1].get_title()
    'labels: hue bands, dark, background'
    """
    from matplotlib.colors import ListedColormap

    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(10, 5))
    palette = ListedColormap(["white", "gold", "royalblue", "limegreen", "crimson", "darkorange",
                              "dimgray", "violet"])
    axes[0].imshow(image)
    axes[1].imshow(labels, cmap=palette, vmin=-0.5, vmax=7.5, interpolation="nearest")
    axes[0].set_title(title or "image", fontsize=10)
    axes[1].set_title("labels: hue bands, dark, background", fontsize=10)
    return _pixel_axes(axes, zoom)


def _pixel_axes(axes, zoom):
    """Label image axes in pixels and, given ``zoom = (u0, u1, v0, v1)``, show only that window
    (v down, as the image)."""
    for ax in axes:
        if zoom is not None:
            ax.set_xlim(zoom[0], zoom[1])
            ax.set_ylim(zoom[3], zoom[2])
        ax.set_xlabel("u (px)")
        ax.set_ylabel("v (px)")
    return axes


def show_templates(templates, *, axes=None):
    """The template images, side by side at the same pixel scale.

    Parameters
    ----------
    templates : dict str -> (h, w, 3) uint8 RGB
        For example :func:`ivrkit.data.load_templates`.
    axes : sequence of matplotlib Axes, optional

    Returns
    -------
    axes : list of matplotlib Axes

    >>> axes = show_templates({"sphere": np.full((5, 5, 3), 255, np.uint8)})
    >>> axes[0].get_title()
    'sphere (5 x 5 px)'
    """
    if axes is None:
        widths = [image.shape[1] for image in templates.values()]
        _, axes = plt.subplots(1, len(templates), figsize=(1.2 + 0.12 * sum(widths), 2.6),
                               gridspec_kw={"width_ratios": widths}, squeeze=False)
        axes = list(axes[0])
    for ax, (name, image) in zip(axes, templates.items()):
        ax.imshow(image, interpolation="nearest")
        ax.set_title(f"{name} ({image.shape[1]} x {image.shape[0]} px)", fontsize=10)
        ax.set_xticks([])
        ax.set_yticks([])
    return list(axes)


def error_table_html(errors, *, caption=None, colours=geometry.SPHERE_COLOURS):
    """An HTML table of error statistics per method and sphere: median, 95th percentile, max.

    Parameters
    ----------
    errors : dict str -> dict str -> sequence of float
        Method name -> colour -> errors in metres (NaN: not located, counted apart).
    caption : str, optional
    colours : sequence of str
        The rows, in order; colours a method lacks are left out.

    Returns
    -------
    str
        An HTML ``<table>``; show it with ``IPython.display.HTML``.

    >>> error_table_html({"pinhole": {"red": [0.01, np.nan]}})[-85:]
    '<td>red</td><td>0.010</td><td>0.010</td><td>0.010</td><td>1</td></tr></tbody></table>'
    """
    head = "".join(f"<th>{h}</th>" for h in ("method", "sphere", "median (m)", "95th pct (m)",
                                              "max (m)", "not located"))
    rows = []
    for method, by_colour in errors.items():
        for colour in colours:
            if colour not in by_colour:
                continue
            values = np.asarray(by_colour[colour], dtype=float)
            located = values[~np.isnan(values)]
            stats = (np.median(located), np.percentile(located, 95), located.max()) if len(
                located) else (np.nan,) * 3
            numbers = ["—" if np.isnan(s) else f"{s:.3f}" for s in stats]
            cells = ([_html.escape(method), _html.escape(colour)] + numbers
                     + [str(len(values) - len(located))])
            rows.append("<tr>" + "".join(f"<td>{c}</td>" for c in cells) + "</tr>")
    caption = f"<caption>{_html.escape(caption)}</caption>" if caption else ""
    return (f'<table style="font-family: monospace">{caption}<thead><tr>{head}</tr></thead>'
            f"<tbody>{''.join(rows)}</tbody></table>")


def plot_joint_estimates(recording, estimates, axes=None, *, joints=(2, 3, 4)):
    """Figures 1–3: commanded, true and estimated angles of joints 2–4 over a recording.

    Parameters
    ----------
    recording : ivrkit.recorder.Recording
    estimates : dict str -> (n, 3) float, radians
        Method name -> estimated q2, q3, q4 per tick (NaN: none). The first is labelled with
        the original topic ``/observed/jointN``, the others with the method's name after it.
    axes : sequence of matplotlib Axes, optional
    joints : sequence of int
        Which of joints 2, 3, 4 to plot.

    Returns
    -------
    axes : list of matplotlib Axes

    >>> from types import SimpleNamespace
    >>> t = np.linspace(0.1, 3, 30)
    >>> recording = SimpleNamespace(t=t, command=np.zeros((30, 4)), joints=np.zeros((30, 4)))
    >>> axes = plot_joint_estimates(recording, {"least squares": np.zeros((30, 3))})
    >>> [line.get_label() for line in axes[0].lines][-1]
    '/observed/joint2'
    """
    return plot_joints(recording, joints, axes, estimates=estimates)


def plot_errors(t, errors, ax=None, *, ylabel="error", title=None, bound=None,
                legend="outside"):
    """rqt-style error series over time, with an optional ±bound band.

    Parameters
    ----------
    t : (n,) float, seconds
    errors : dict str -> (n,) float
        Series name -> signed errors (NaN: nothing observed).
    ax : matplotlib Axes, optional
    ylabel : str
        Quantity and unit, e.g. ``"error (rad)"``.
    title : str, optional
    bound : float, optional
        Shade ``[-bound, bound]``, for example a target's tolerance.
    legend : {"inside", "outside"}
        Where the legend goes (see :func:`ivrkit.plots.rqt_plot`); by default right of the axes,
        over no data.

    Returns
    -------
    ax : matplotlib Axes

    >>> ax = plot_errors([0, 1, 2], {"q2": [0.0, 0.01, -0.02]}, ylabel="error (rad)", bound=0.03)
    >>> ax.get_ylabel()
    'error (rad)'
    """
    ax = rqt_plot(t, errors, ax, ylabel=ylabel, title=title, legend=legend)
    if bound is not None:
        ax.axhspan(-bound, bound, color="#c0e0c0", alpha=0.4, lw=0, zorder=0)
    ax.axhline(0, color="black", lw=0.6)
    return ax


def plot_error_against(x, errors, ax=None, *, xlabel, ylabel="error (m)", title=None):
    """Scatter of errors against a quantity that may explain them (one colour per series).

    Parameters
    ----------
    x : dict str -> (n,) float, or (n,) float
        The explaining quantity, per series or shared.
    errors : dict str -> (n,) float
        Series name -> errors.
    ax : matplotlib Axes, optional
    xlabel, ylabel : str
        With units.
    title : str, optional

    Returns
    -------
    ax : matplotlib Axes

    >>> ax = plot_error_against([1.0, 2.0], {"red": [0.1, 0.3]}, xlabel="distance (m)")
    >>> ax.get_xlabel()
    'distance (m)'
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    for i, (name, values) in enumerate(errors.items()):
        xs = x[name] if isinstance(x, dict) else x
        ax.plot(xs, values, "o", ms=3.5, alpha=0.75, label=name,
                color=PART_COLOURS.get(name, f"C{i}"))
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title:
        ax.set_title(title, fontsize=10)
    ax.grid(True, color="#d0d0d0", lw=0.6)
    ax.legend(fontsize=8)
    return ax
