"""Plots: rqt-style series draw what they are given, labelled with the original topic names."""

import numpy as np
import pytest

import ivrkit
from ivrkit import plots
from ivrkit.recorder import record_motion


def test_rqt_plot_labels_series_with_topic_names():
    t = np.linspace(0, 1, 5)
    ax = plots.rqt_plot(t, {plots.topic("joint_command", 3): t, plots.topic("joint_observed", 3): t},
                        ylabel="q3 (rad)")
    labels = [line.get_label() for line in ax.get_lines()]
    assert labels == ["/robot/joint3_position_controller/command", "/observed/joint3"]
    assert ax.get_xlabel() == "time (s)" and ax.get_ylabel() == "q3 (rad)"


def test_plot_joints_and_plot_xyz_draw_one_axes_per_series():
    with ivrkit.Sim(image_size=32) as sim:
        recording = record_motion(sim, 1.0, progress=False)
    axes = plots.plot_joints(recording, estimates={"vision": recording.joints[:, 1:]})
    assert [ax.get_ylabel() for ax in axes] == ["q2 (rad)", "q3 (rad)", "q4 (rad)"]
    assert len(axes[0].get_lines()) == 3
    axes = plots.plot_xyz(recording.t, {"target": recording.target, "box": recording.box})
    assert axes[2].get_lines()[1].get_label() == "/target2/z2_position_controller/command"
    np.testing.assert_array_equal(axes[0].get_lines()[0].get_ydata(), recording.target[:, 0])


def test_unknown_topic_kind_is_refused():
    with pytest.raises(ValueError, match=r"kind must be one of .* got 'joint'"):
        plots.topic("joint", 2)
