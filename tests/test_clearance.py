"""Tests of ivrkit.clearance: distances between the arm and the box, against dense sampling."""

import numpy as np
import pytest

from ivrkit import clearance, geometry, kinematics

LIMITS = np.asarray(geometry.JOINT_LIMITS)


def random_q(rng, n=1, margin=0.05):
    return rng.uniform(LIMITS[:, 0] + margin, LIMITS[:, 1] - margin, size=(n, 4))


def test_part_clearances_match_dense_sampling():
    rng = np.random.default_rng(7)
    q = random_q(rng, 30)
    spheres = kinematics.joint_positions(q)
    box = rng.uniform([-3, -3, 3], [3, 3, 8], size=(30, 3))
    gaps = clearance.part_clearances(spheres, box)
    s = np.linspace(0, 1, 2001)[:, None, None]
    for i, (a, b) in enumerate((("yellow", "blue"), ("blue", "green"), ("green", "red"))):
        samples = spheres[a] + s * (spheres[b] - spheres[a])
        dense = np.min([clearance.box_distance(p, box) for p in samples], axis=0)
        np.testing.assert_allclose(gaps[f"link{i + 1}"], dense - geometry.LINK_RADII[i], atol=1e-5)
    for name in geometry.SPHERE_COLOURS:
        np.testing.assert_allclose(
            gaps[name], clearance.box_distance(spheres[name], box) - geometry.SPHERE_RADII[name])
    np.testing.assert_allclose(clearance.arm_clearance(spheres, box),
                               np.min(list(gaps.values()), axis=0))




def test_geometry_refuses_bad_input():
    with pytest.raises(ValueError, match=r"box must hold 1 or 2 centres, got 3"):
        clearance.box_distance(np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match=r"spheres must have .* missing \['red'\]"):
        clearance.arm_clearance({"yellow": np.zeros(3), "blue": np.zeros(3),
                                 "green": np.zeros(3)}, np.zeros(3))
