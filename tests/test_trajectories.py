"""Joint signals and target paths: formulas, vector/scalar agreement, bad input."""

import numpy as np
import pytest

from ivrkit import geometry, trajectories


@pytest.mark.parametrize("function, width", [
    (trajectories.sinusoidal_joints, 4), (trajectories.joint1_moving, 4),
    (trajectories.random_sinusoids(3), 4), (trajectories.target_position, 3),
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


def test_option_4_1_turns_joint_1_over_its_whole_range(rng):
    t = rng.uniform(0, 100, size=50)
    q = trajectories.joint1_moving(t)
    np.testing.assert_allclose(q[:, 0], np.pi * np.sin(np.pi * t / 15))
    np.testing.assert_array_equal(q[:, 1:], trajectories.sinusoidal_joints(t)[:, 1:])
    np.testing.assert_allclose(trajectories.joint1_moving(7.5)[0], np.pi)


def test_sinusoids_give_task_2_1_with_its_parameters(rng):
    t = rng.uniform(0, 100, size=50)
    q = trajectories.sinusoids(t, amplitudes=(0, np.pi / 2, np.pi / 2, np.pi / 2),
                               periods=(1, 30, 36, 40))
    np.testing.assert_allclose(q, trajectories.sinusoidal_joints(t), atol=1e-12)


def test_random_sinusoids_are_seeded_start_at_rest_and_stay_within_the_limits():
    t = np.linspace(0, 120, 1201)
    for seed in range(20):
        q = trajectories.random_sinusoids(seed)(t)
        np.testing.assert_array_equal(q, trajectories.random_sinusoids(seed)(t))
        np.testing.assert_array_equal(q[0], 0)
        assert np.all(np.abs(q) <= geometry.JOINT_LIMITS[:, 1] + 1e-12)
        reach = np.abs(q).max(axis=0) / geometry.JOINT_LIMITS[:, 1]
        assert reach.min() > 0.45, f"seed {seed}: expected every joint to move, got {reach}"
        assert not trajectories.random_sinusoids(seed, joint1=False)(t)[:, 0].any()
    one, two = trajectories.random_sinusoids(1)(t), trajectories.random_sinusoids(2)(t)
    assert not np.array_equal(one, two), "two seeds gave the same motion"


@pytest.mark.parametrize("kwargs, error, message", [
    ({"amplitudes": (0, 2, 0, 0), "periods": (1, 1, 1, 1)}, ValueError,
     r"amplitudes\[1\]=2.0 is outside joint 2's limits"),
    ({"amplitudes": (0, 0, 0), "periods": (1, 1, 1, 1)}, ValueError,
     r"amplitudes must have shape \(4,\), got \(3,\)"),
    ({"amplitudes": (0, 0, 0, 0), "periods": (1, 0, 1, 1)}, ValueError,
     r"periods must be positive, got \(1.0, 0.0, 1.0, 1.0\)"),
])
def test_bad_sinusoids_are_refused(kwargs, error, message):
    with pytest.raises(error, match=message):
        trajectories.sinusoids(1.0, **kwargs)
    with pytest.raises(TypeError, match="seed must be an integer, got float"):
        trajectories.random_sinusoids(1.5)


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
