"""Tests of ivrkit.coursework.poses: the hard arm poses the tests of notebooks 02 and 03 draw, and
the singular moments of a motion."""

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry
from ivrkit.coursework.poses import arm_spheres, hiding_q4, singular_moments
from ivrkit.world import JointSignals
from ivrkit.coursework.scenes import seen_fraction


def test_arm_spheres_are_where_the_simulator_puts_them():
    rng = np.random.default_rng(41)
    with ivrkit.Sim(image_size=32) as sim:
        for q in rng.uniform(-1.5, 1.5, size=(5, 3)):
            sim.set_joints(np.r_[0.0, q])
            truth = sim.truth().spheres
            for colour, centre in arm_spheres(q).items():
                np.testing.assert_allclose(centre, truth[colour], atol=1e-6, err_msg=colour)
    noisy = arm_spheres([0.1, 0.2, 0.3], noise=0.01, rng=rng)
    assert 0 < np.linalg.norm(noisy["red"] - arm_spheres([0.1, 0.2, 0.3])["red"]) < 0.1
    with pytest.raises(ValueError, match="rng must be a numpy Generator when noise > 0"):
        arm_spheres([0.0, 0.0, 0.0], noise=0.01)


def test_hiding_q4_hides_the_red_sphere_from_camera_2_only():
    rng = np.random.default_rng(42)
    radius = geometry.SPHERE_RADII["red"]
    with ivrkit.Sim(image_size=400) as sim:
        for _ in range(3):
            q2, q3 = rng.uniform(-0.9, -0.1), rng.uniform(-0.06, 0.06)
            sim.set_joints([0.0, q2, q3, hiding_q4(q2, q3, sim.cameras[1])])
            masks, red = sim.segmentation(), sim.truth().spheres["red"]
            seen = [seen_fraction(m["red"], red, cam, radius) for cam, m in zip(sim.cameras, masks)]
            assert seen[1] == 0 and seen[0] > 0.5, (q2, q3, seen)


def test_singular_moments_are_the_passes_through_q3_at_pi_over_2():
    half_pi = np.pi / 2
    # q3 = a sin(2 pi t / 20 + phase): its extremes at t where the sine is +-1.
    reaching = JointSignals((0, 0.3, half_pi - 0.01, 0.2), (1, 10, 20, 10), (0, 0, 0.5, 0))
    moments = singular_moments(reaching, duration=30.0)
    expected = (np.array([0.25, 0.75, 1.25]) * 2 * np.pi - 0.5) / (2 * np.pi) * 20
    np.testing.assert_allclose(moments, expected[expected <= 30], atol=0.01)
    q3 = reaching(moments)[:, 2]
    assert np.all(np.abs(np.abs(q3) - half_pi) <= 0.05) and np.all(np.sign(q3[:-1]) != np.sign(q3[1:]))
    short = JointSignals((0, 0.3, half_pi - 0.1, 0.2), (1, 10, 20, 10))
    assert singular_moments(short).shape == (0,)
    assert singular_moments(short, within=0.2).size == 3
    with pytest.raises(ValueError, match="duration"):
        singular_moments(reaching, duration=0)


def test_singular_moments_of_another_joint_and_angle():
    # q1 = pi sin(2 pi t / 30) reaches +pi at 7.5 s and -pi at 22.5 s; q4 = 0.5 sin(2 pi t / 20)
    # passes 0 every 10 s, once per pass (0 has no sides).
    signals = JointSignals((np.pi, 0.3, 0.2, 0.5), (30, 10, 10, 20))
    np.testing.assert_allclose(singular_moments(signals, joint=1, angle=np.pi), [7.5, 22.5])
    np.testing.assert_allclose(singular_moments(signals, joint=4, angle=0.0), [0, 10, 20, 30])
    with pytest.raises(ValueError, match="joint must be 1, 2, 3 or 4, got 5"):
        singular_moments(signals, joint=5)
