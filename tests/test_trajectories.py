"""Joint signals and target paths: formulas, vector/scalar agreement, bad input."""

import numpy as np
import pytest

from ivrkit import trajectories


@pytest.mark.parametrize("function, width", [
    (trajectories.sinusoidal_joints, 4), (trajectories.target_position, 3),
    (trajectories.box_position, 3)])
def test_vector_and_scalar_calls_agree(rng, function, width):
    t = rng.uniform(0, 60, size=20)
    rows = function(t)
    assert rows.shape == (20, width)
    for time, row in zip(t, rows):
        np.testing.assert_array_equal(function(time), row)


def test_joint_signals_are_the_assignments_sinusoids(rng):
    t = rng.uniform(0, 100, size=50)
    q = trajectories.sinusoidal_joints(t)
    np.testing.assert_array_equal(q[:, 0], 0)
    for column, period in ((1, 15), (2, 18), (3, 20)):
        np.testing.assert_allclose(q[:, column], np.pi / 2 * np.sin(np.pi * t / period))


def test_target_circles_its_centre_with_radius_2_5(rng):
    p = trajectories.target_position(rng.uniform(0, 30, size=40))
    np.testing.assert_allclose(np.hypot(p[:, 0] - 0.5, p[:, 1]), 2.5)
    assert 5.5 - 1e-12 <= p[:, 2].min() and p[:, 2].max() <= 7.5 + 1e-12


def test_paths_repeat_every_30_seconds(rng):
    t = rng.uniform(0, 30, size=10)
    for function in (trajectories.target_position, trajectories.box_position):
        np.testing.assert_allclose(function(t + 30), function(t), atol=1e-12)


def test_ambient_light_stays_in_the_original_range():
    ambient = trajectories.ambient_light(np.linspace(0, 20, 401))
    assert ambient.min() == pytest.approx(0.1) and ambient.max() == pytest.approx(0.7)


@pytest.mark.parametrize("value, error, message", [
    ([[0.0]], ValueError, r"t must have shape \(n,\), got \(1, 1\)"),
    (np.nan, ValueError, r"t must be finite"),
    ("now", TypeError, r"t must be an array of numbers"),
])
def test_bad_times_are_refused(value, error, message):
    with pytest.raises(error, match=message):
        trajectories.target_position(value)
