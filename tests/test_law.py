"""Tests of ivrkit.law: the control law's pieces on seeded random inputs. (The world's predictor
no longer shares them: it uses the simulator's own inverse kinematics, see tests/test_world.py.)"""

import numpy as np
import pytest

from ivrkit import geometry, kinematics, law

LIMITS = np.asarray(geometry.JOINT_LIMITS)


def q_with_joints_at_limits(rng):
    """A random ``(4,)`` q inside the limits, about a third of its joints put at a limit."""
    q = rng.uniform(LIMITS[:, 0], LIMITS[:, 1])
    at = rng.random(4) < 0.35
    q[at] = LIMITS[np.arange(4), rng.integers(0, 2, 4)][at]
    return q


def test_a_joint_at_a_limit_is_never_pushed_past_it(rng):
    for _ in range(200):
        q = q_with_joints_at_limits(rng)
        qdot = law.task_joint_velocity(q, rng.normal(size=3), 0.3, rng.normal(size=4))
        outward = ((q <= LIMITS[:, 0] + 1e-6) & (qdot < 0)) | ((q >= LIMITS[:, 1] - 1e-6)
                                                               & (qdot > 0))
        assert not outward.any(), f"q={q}: expected no joint pushed out, got qdot={qdot}"


def test_without_damping_or_limits_the_step_makes_the_task_velocity(rng):
    for _ in range(50):
        q = rng.uniform(LIMITS[:, 0] + 0.1, LIMITS[:, 1] - 0.1)
        J = kinematics.jacobian(q)
        if np.linalg.svd(J, compute_uv=False)[-1] < 0.5:
            continue  # near a singularity the task is only reached approximately
        task = 0.01 * rng.normal(size=3)  # small: no joint is driven into a limit here
        qdot = law.task_joint_velocity(q, task, 0.0, rng.normal(size=4))
        np.testing.assert_allclose(J @ qdot, task, atol=1e-9,
                                   err_msg=f"q={q}: J qdot should be the task velocity")


def test_the_damped_inverse_is_the_formula_and_the_pseudo_inverse_at_zero(rng):
    J = rng.normal(size=(3, 4))
    np.testing.assert_allclose(law.damped_inverse(J, 0.5),
                               J.T @ np.linalg.inv(J @ J.T + 0.25 * np.eye(3)), atol=1e-12)
    np.testing.assert_allclose(law.damped_inverse(J, 0.0), np.linalg.pinv(J), atol=1e-12)


def test_the_fitted_velocity_recovers_a_constant_velocity(rng):
    times = np.sort(rng.uniform(0, 2, size=5))
    velocity, start = rng.normal(size=3), rng.normal(size=3)
    np.testing.assert_allclose(law.fitted_velocity(times, start + times[:, None] * velocity),
                               velocity, atol=1e-9)
    assert np.array_equal(law.fitted_velocity(np.ones(3), rng.normal(size=(3, 3))), np.zeros(3))


def test_a_link_point_inside_the_box_is_pushed_away_from_its_centre(rng):
    for _ in range(20):
        q = rng.uniform(LIMITS[:, 0] + 0.1, LIMITS[:, 1] - 0.1)
        points, _ = law.link_samples(q, 4)
        i = rng.integers(0, 7)  # any point but the end effector
        centre = points[i] + rng.uniform(-0.1, 0.1, size=3)  # inside the 0.4 x 0.4 x 0.8 m box
        step = 1e-4 * law.avoidance_gradient(q, centre, 1.0, 0.01)
        before = np.linalg.norm(points[i] - centre)
        after = np.linalg.norm(law.link_samples(q + step, 4)[0][i] - centre)
        assert after > before, f"q={q}: point {i} should leave the centre, {before} -> {after}"
