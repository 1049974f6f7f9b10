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


def test_each_joint_has_an_error_panel_of_its_estimate_against_the_truth_and_the_command():
    t = np.linspace(0.2, 6.0, 30)
    command = np.zeros((30, 4))
    command[:, 1:] = np.sin(t)[:, None]
    truth = command - 0.004                                   # the motors' lag
    recording = SimpleNamespace(t=t, command=command, joints=truth)
    estimates = truth[:, 1:] + 0.002
    axes = plots.plot_joints_against_bar(recording, {"yours": estimates}, moments=[3.0])
    panel = axes[1].error_panel
    against_truth, against_command = panel.lines[:2]
    assert against_truth.get_label() == "estimate - true q3"
    np.testing.assert_allclose(against_truth.get_ydata(), 0.002)
    np.testing.assert_allclose(against_command.get_ydata(), -0.002)
    assert panel.get_ylim() == (-0.03, 0.03)                  # a fifth of the bar: small errors show
    assert any(np.allclose(line.get_xdata(), 3.0) for line in axes[1].lines + panel.lines[2:])
    estimate = next(line for line in axes[1].lines if line.get_label() == "/observed/joint3")
    assert estimate.get_marker() == "o"
    for ax in (axes[1], panel):                                # legends right of the data
        assert ax.get_legend().get_bbox_to_anchor().x0 > ax.get_window_extent().x1
    without = plots.plot_joints_against_bar(recording, {"yours": estimates},
                                            axes=plots.plot_joints(recording))
    assert without[0].error_panel is None


def test_marks_on_camera_images_differ_in_shape_and_keep_a_white_edge():
    image = np.full((20, 20, 3), (255, 0, 0), np.uint8)      # all red, like the red sphere
    axes = plots.show_cameras([image, image], marks={"FK": [(10.0, 10.0)] * 2,
                                                     "vision": [(10.0, 10.0), None]})
    fk, vision = axes[0].lines
    assert fk.get_marker() != vision.get_marker() and len(axes[1].lines) == 1
    assert all(line.get_path_effects() for line in (fk, vision))
