"""Plots of the student's stages: masks, centres and the joint angles against the report's bar."""

from types import SimpleNamespace

import numpy as np
import pytest

from ivrkit import plots


def test_show_masks_draws_each_colour_and_marks_pixels_claimed_twice():
    image = np.full((10, 10, 3), 255, np.uint8)
    red, orange = np.zeros((10, 10), bool), np.zeros((10, 10), bool)
    red[2:4, 2:4] = True
    orange[3:6, 3:6] = True
    axes = plots.show_masks(image, {"red": red, "orange": orange})
    labels = axes[1].images[0].get_array()
    assert labels[2, 2] == 1 and labels[5, 5] == 2 and labels[3, 3] == 3 and labels[9, 9] == 0
    with pytest.raises(ValueError, match=r"masks\['red'\] must have the image's shape \(10, 10\)"):
        plots.show_masks(image, {"red": np.zeros((4, 4), bool)})


def test_show_centres_leaves_out_what_was_not_found():
    image = np.full((60, 60, 3), 255, np.uint8)
    ax = plots.show_centres(image, {"yours": (30.0, 31.0), "centroid": (28.0, 30.0), "none": None},
                            truth=(30.0, 30.0), colour="blue", margin=10)
    assert [line.get_label() for line in ax.lines] == ["yours", "centroid", "truth"]
    assert ax.get_xlim() == (20.0, 40.0) and ax.get_ylim() == (40.0, 20.0)


def test_the_bar_is_shaded_around_the_command():
    t = np.linspace(0.2, 6.0, 30)
    command = np.zeros((30, 4))
    command[:, 1] = np.sin(t)
    recording = SimpleNamespace(t=t, command=command, joints=command)
    axes = plots.plot_joints_against_bar(recording, {"yours": command[:, 1:] + 0.01}, bar=0.15,
                                         title="mine")
    band = axes[0].collections[0].get_paths()[0].vertices
    assert np.isclose(band[:, 1].max(), 1.15, atol=0.01) and np.isclose(band[:, 1].min(), -1.15,
                                                                         atol=0.01)
    assert axes[0].get_title() == "mine"
    assert [line.get_label() for line in axes[0].lines][-1] == "/observed/joint2"


def test_four_joint_estimates_plot_q1_to_q4_from_their_own_columns():
    t = np.linspace(0.2, 6.0, 30)
    command = np.column_stack([np.pi * np.sin(t), np.sin(t), np.cos(t), 0.5 * np.sin(t)])
    recording = SimpleNamespace(t=t, command=command, joints=command)
    estimates = command + 0.01
    axes = plots.plot_joints_against_bar(recording, {"yours": estimates}, joints=(1, 2, 3, 4))
    for k, ax in enumerate(axes):
        observed = [line for line in ax.lines if line.get_label() == f"/observed/joint{k + 1}"]
        assert len(observed) == 1 and np.allclose(observed[0].get_ydata(), estimates[:, k])
