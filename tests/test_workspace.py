"""Tests of ivrkit.workspace: the reachable workspace against a cloud of FK points."""

import numpy as np
import pytest

from ivrkit import geometry, kinematics, workspace

LIMITS = np.asarray(geometry.JOINT_LIMITS)


def random_q(rng, n, margin=0.0):
    return rng.uniform(LIMITS[:, 0] + margin, LIMITS[:, 1] - margin, size=(n, 4))


def fk_cloud(n=200_000, seed=5):
    return kinematics.forward_kinematics(random_q(np.random.default_rng(seed), n))


def test_every_reachable_point_is_at_distance_zero():
    assert workspace.workspace_distance(fk_cloud(20_000)).max() < 1e-9


def test_workspace_distance_never_exceeds_the_distance_to_a_reached_point():
    rng = np.random.default_rng(6)
    cloud = fk_cloud(100_000)
    points = rng.uniform([-8, -8, -5], [8, 8, 11], size=(40, 3))
    to_cloud = np.linalg.norm(points[:, None] - cloud[None], axis=2).min(axis=1)
    distance = workspace.workspace_distance(points)
    assert np.all(distance <= to_cloud + 1e-9), (
        f"workspace distance {distance} exceeds distance to reached points {to_cloud}")


def _solve_ik(x, q, steps=200):
    """Damped least squares with clipping: an independent check that x is reachable."""
    for _ in range(steps):
        error = x - kinematics.forward_kinematics(q)
        j = kinematics.jacobian(q)
        q = np.clip(q + j.T @ np.linalg.solve(j @ j.T + 1e-4 * np.eye(3), error),
                    LIMITS[:, 0], LIMITS[:, 1])
    return np.linalg.norm(x - kinematics.forward_kinematics(q))


def test_nearest_reachable_points_are_reachable_and_at_the_workspace_distance():
    rng = np.random.default_rng(7)
    points = np.vstack([rng.uniform([-8, -8, -5], [8, 8, 11], size=(12, 3)),
                        [[0, 0, 2.5], [0.5, -2.5, 5.5], [-2.0, 0.0, 6.5], [0, 0, 12]]])
    nearest = workspace.nearest_reachable(points)
    np.testing.assert_allclose(np.linalg.norm(points - nearest, axis=1),
                               workspace.workspace_distance(points), atol=1e-12)
    cloud_q = random_q(np.random.default_rng(8), 20_000)
    cloud = kinematics.forward_kinematics(cloud_q)
    for x in nearest:
        # Clipped least squares can stall at a limit: start from the five nearest samples.
        starts = cloud_q[np.argsort(np.linalg.norm(cloud - x, axis=1))[:5]]
        residual = min(_solve_ik(x, start) for start in starts)
        assert residual < 1e-3, f"nearest point {x} not reached: residual {residual} > 1e-3"


def test_the_shell_radii_come_from_the_links():
    np.testing.assert_allclose(workspace.SHELL_RADII, [np.hypot(3.5, 3.0), 6.5])


def test_bad_points_are_refused():
    with pytest.raises(ValueError, match=r"points must have shape \(n, 3\), got \(2, 2\)"):
        workspace.workspace_distance([[0, 0], [1, 1]])
    with pytest.raises(ValueError, match=r"points must be finite"):
        workspace.workspace_distance([0, np.nan, 0])
