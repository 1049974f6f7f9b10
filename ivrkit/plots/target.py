"""Drawing for the target notebook: template responses, and where a detector went wrong.

Display only, like the rest of :mod:`ivrkit.plots`: every function takes ``axes=None``, draws,
and returns the axes; the numbers come from the detector being shown (in notebook 04, the
student's).

>>> import numpy as np
>>> mask = np.zeros((30, 30), bool)
>>> axes = show_responses(np.full((30, 30, 3), 255, np.uint8), mask, {"sphere": np.zeros((30, 30))})
>>> [ax.get_title() for ax in axes]
['image', 'orange mask', 'sphere template score']
"""

import matplotlib.pyplot as plt
import numpy as np

from ivrkit.plots.vision import PART_COLOURS


def show_responses(image, mask, responses, *, offset=(0, 0), marks=None, axes=None):
    """A window of an image, its orange mask, and each template's score at every pixel.

    Parameters
    ----------
    image : (H, W, 3) uint8 RGB
        The whole camera image.
    mask : (h, w) bool or 0/1
        The orange mask of the window whose top-left pixel is ``offset``.
    responses : dict str -> (h, w) float
        Template name -> its score (-1 to 1) with the template centred on each pixel of the
        window.
    offset : (int, int)
        ``(u0, v0)``, the image pixel at the window's top-left.
    marks : dict str -> (2,) float or None, optional
        Label -> an image pixel to mark on every panel (``"target"``, ``"box"``, ``"truth"``,
        or any other label).
    axes : sequence of 2 + len(responses) matplotlib Axes, optional

    Returns
    -------
    axes : list of matplotlib Axes
    """
    mask = np.asarray(mask)
    if axes is None:
        _, axes = plt.subplots(1, 2 + len(responses), figsize=(3.8 * (2 + len(responses)), 3.6),
                               layout="constrained")
    axes = list(axes)
    u0, v0 = offset
    height, width = mask.shape
    extent = (u0 - 0.5, u0 + width - 0.5, v0 + height - 0.5, v0 - 0.5)
    axes[0].imshow(image[v0:v0 + height, u0:u0 + width], extent=extent)
    axes[0].set_title("image", fontsize=10)
    axes[1].imshow(mask, cmap="Oranges", vmin=0, vmax=1.3, extent=extent)
    axes[1].set_title("orange mask", fontsize=10)
    for ax, (name, response) in zip(axes[2:], responses.items()):
        shown = ax.imshow(response, cmap="viridis", vmin=-0.2, vmax=1.0, extent=extent)
        ax.set_title(f"{name} template score", fontsize=10)
        plt.colorbar(shown, ax=ax, shrink=0.85)
    for ax in axes:
        for i, (label, uv) in enumerate((marks or {}).items()):
            if uv is not None:
                ax.plot(*uv, "x" if label == "truth" else "+", ms=11, mew=2,
                        color=PART_COLOURS.get(label, "black" if label == "truth" else f"C{i}"),
                        label=label)
        ax.set_xlabel("u (px)")
    axes[0].set_ylabel("v (px)")
    if axes[0].get_legend_handles_labels()[0]:
        axes[0].legend(loc="lower left", fontsize=7)
    return axes
