"""Tests of ivrkit.plots.target: template responses drawn where the window is in the image."""

import matplotlib
import matplotlib.pyplot

matplotlib.use("Agg")

import numpy as np  # noqa: E402

from ivrkit import plots  # noqa: E402


def test_show_responses_draws_one_panel_per_response_in_image_pixels():
    image = np.full((100, 120, 3), 255, np.uint8)
    mask = np.zeros((30, 40), bool)
    responses = {"sphere": np.zeros((30, 40)), "box": np.ones((30, 40))}
    axes = plots.show_responses(image, mask, responses, offset=(50, 20),
                                marks={"truth": (60.0, 30.0), "target": None})
    assert [ax.get_title() for ax in axes] == ["image", "orange mask", "sphere template score",
                                              "box template score"]
    left, right, bottom, top = axes[2].images[0].get_extent()
    assert (left, right, top, bottom) == (49.5, 89.5, 19.5, 49.5)
    assert [line.get_label() for line in axes[0].lines] == ["truth"]
    matplotlib.pyplot.close(axes[0].figure)
