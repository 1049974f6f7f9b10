"""The recorder: truth tick by tick, observations stacked with gaps for None."""

import numpy as np
import pytest

import ivrkit
from ivrkit import trajectories
from ivrkit.recorder import record_motion


def test_records_commands_and_truth_every_tick():
    with ivrkit.Sim(image_size=64) as sim:
        recording = record_motion(sim, 3.0, rate=10, progress=False)
    assert recording.t.shape == (30,)
    np.testing.assert_allclose(recording.t, np.arange(1, 31) / 10)
    # the command in force during a tick is the signal at the tick's start
    np.testing.assert_allclose(recording.command, trajectories.sinusoidal_joints(recording.t - 0.1))
    np.testing.assert_allclose(recording.target, trajectories.target_position(recording.t))
    lag = np.abs(recording.joints - recording.command).max()
    assert lag < 0.05, f"joints lag their commands by {lag:.3f} rad (tol 0.05)"
    np.testing.assert_array_equal(recording.end_effector, recording.spheres["red"])


def test_observations_are_stacked_and_none_becomes_nan():
    calls = []

    def observe(images, cameras):
        calls.append(images[0].shape)
        seen = len(calls) % 2 == 0
        return {"brightness": float(images[0].mean()), "point": np.ones(3) if seen else None}

    with ivrkit.Sim(image_size=32) as sim:
        recording = record_motion(sim, 1.0, observe=observe, keep_frames=[0, 9], progress=False)
    assert calls == [(32, 32, 3)] * 10
    assert recording.observed["brightness"].shape == (10,)
    point = recording.observed["point"]
    assert point.shape == (10, 3)
    assert np.isnan(point[0::2]).all() and (point[1::2] == 1).all()
    assert [round(t, 3) for t, _ in recording.frames] == [0.1, 1.0]
    assert "2 frames" in repr(recording)


def test_no_joint_trajectory_leaves_the_command_alone():
    with ivrkit.Sim(image_size=32) as sim:
        sim.set_joints([0.2, 0.1, 0.0, -0.1])
        recording = record_motion(sim, 0.5, joints=None, progress=False)
    np.testing.assert_allclose(recording.command, [[0.2, 0.1, 0.0, -0.1]] * 5)


@pytest.mark.parametrize("kwargs, message", [
    ({"seconds": 0}, r"seconds must be > 0, got 0"),
    ({"seconds": 1, "rate": -1}, r"rate must be > 0, got -1"),
])
def test_bad_durations_are_refused(small_sim, kwargs, message):
    with pytest.raises(ValueError, match=message):
        record_motion(small_sim, progress=False, **kwargs)
