"""Tests of ivrkit.control and ivrkit.control.nullspace: the algebra on seeded random inputs, then the
closed loop on the real simulator (short runs at a small image size)."""

import numpy as np
import pytest

import ivrkit
from ivrkit import clearance, control, geometry, kinematics
from ivrkit.control import estimates

LIMITS = np.asarray(geometry.JOINT_LIMITS)


def random_q(rng, n=1, margin=0.05):
    return rng.uniform(LIMITS[:, 0] + margin, LIMITS[:, 1] - margin, size=(n, 4))


# --- the damped pseudo-inverse -----------------------------------------------------------------

def test_damped_pinv_is_the_formula():
    J = np.random.default_rng(0).normal(size=(3, 4))
    k = 0.7
    expected = J.T @ np.linalg.inv(J @ J.T + k**2 * np.eye(3))
    np.testing.assert_allclose(control.damped_pinv(J, k), expected, atol=1e-12)


def test_damped_pinv_tends_to_the_pseudo_inverse():
    rng = np.random.default_rng(1)
    for q in random_q(rng, 10):
        J = kinematics.jacobian(q)
        exact = np.linalg.pinv(J)
        errors = [np.abs(control.damped_pinv(J, k) - exact).max() for k in (1e-1, 1e-2, 1e-3)]
        assert errors[0] > errors[1] > errors[2], f"not converging as damping -> 0: {errors}"
        assert errors[2] < 1e-3 * max(1.0, np.abs(exact).max()), (
            f"damping 1e-3: expected pinv within 1e-3, got error {errors[2]}")
        np.testing.assert_allclose(control.damped_pinv(J, 0.0), exact, atol=1e-12)


def test_damped_pinv_stays_bounded_at_a_singularity():
    J = kinematics.jacobian(np.zeros(4))  # straight up: rank 2
    pinv = control.damped_pinv(J, 0.3)
    assert np.isfinite(pinv).all() and np.abs(pinv).max() < 1 / (2 * 0.3) + 1e-9, (
        f"expected |J*| <= 1/(2k) = {1 / 0.6:.3f}, got {np.abs(pinv).max():.3f}")


@pytest.mark.parametrize("J, damping, error, match", [
    (np.zeros(4), 0.1, ValueError, r"J must have shape \(n, n\), got \(4,\)"),
    (np.full((3, 4), np.nan), 0.1, ValueError, r"J must be finite"),
    (np.zeros((3, 4)), -0.1, ValueError, r"damping must be >= 0, got -0.1"),
    (np.zeros((3, 4)), "big", TypeError, r"damping must be a real number, got str"),
])
def test_damped_pinv_refuses_bad_input(J, damping, error, match):
    with pytest.raises(error, match=match):
        control.damped_pinv(J, damping)


# --- the null space ----------------------------------------------------------------------------

def test_null_space_motion_leaves_the_end_effector_still():
    rng = np.random.default_rng(2)
    for q in random_q(rng, 20):
        J = kinematics.jacobian(q)
        qdot0 = rng.normal(size=4)
        moved = J @ control.nullspace_projector(J, 0.0) @ qdot0
        assert np.abs(moved).max() < 1e-9, f"expected J N qdot0 = 0, got {moved}, tol 1e-9"
        # With damping the leak is k^2 (J J^T + k^2 I)^-1 J qdot0: small when k << sigma_min.
        k = 0.05
        leak = J @ control.nullspace_projector(J, k) @ qdot0
        bound = k**2 / np.linalg.svd(J, compute_uv=False).min() ** 2 * np.linalg.norm(J @ qdot0)
        assert np.linalg.norm(leak) <= bound + 1e-12, f"leak {leak} above bound {bound}"


def test_end_effector_distance_cannot_change_in_the_null_space():
    # The report's w(q) = |FK(q) - b|: its gradient J^T (x - b) / w lies in J's row space.
    rng = np.random.default_rng(3)
    box = np.array([2.0, 2.2, 7.0])
    for q in random_q(rng, 10):
        J = kinematics.jacobian(q)
        x = kinematics.forward_kinematics(q)
        gradient = J.T @ (x - box) / np.linalg.norm(x - box)
        projected = control.nullspace_projector(J, 0.0) @ gradient
        assert np.abs(projected).max() < 1e-9, f"expected N grad w = 0, got {projected}"


def test_link_points_lie_on_the_links_and_their_jacobians_match_finite_differences():
    rng = np.random.default_rng(4)
    h = 1e-6
    q = random_q(rng, 1, margin=2 * h)[0]
    points, jacobians = control.link_points(q, per_link=3)
    assert points.shape == (6, 3) and jacobians.shape == (6, 3, 4)
    np.testing.assert_allclose(points[-1], kinematics.forward_kinematics(q))
    np.testing.assert_allclose(points[2], kinematics.joint_positions(q)["green"])
    numeric = np.stack([(control.link_points(q + h * e, per_link=3)[0]
                         - control.link_points(q - h * e, per_link=3)[0]) / (2 * h)
                        for e in np.eye(4)], axis=-1)
    np.testing.assert_allclose(jacobians, numeric, atol=1e-6)


def test_bad_per_link_is_refused():
    with pytest.raises(ValueError, match="per_link must be a positive integer, got 0"):
        control.link_points(np.zeros(4), per_link=0)


def test_avoidance_velocity_is_the_gradient_of_the_smooth_minimum():
    rng = np.random.default_rng(4)
    box = np.array([2.0, 2.2, 7.0])
    softness = 0.3

    def w(q):
        points, _ = control.link_points(q, per_link=4)
        d = clearance.box_distance(points[:-1], box)
        return -softness * np.log(np.sum(np.exp(-d / softness)))

    h = 1e-6
    for q in random_q(rng, 5):
        numeric = np.array([(w(q + h * e) - w(q - h * e)) / (2 * h) for e in np.eye(4)])
        got = control.avoidance_velocity(q, box, gain=1.0, softness=softness)
        np.testing.assert_allclose(got, numeric, atol=1e-5)


def test_joint_velocity_reaches_the_task_velocity_without_damping():
    rng = np.random.default_rng(5)
    for q in random_q(rng, 10, margin=0.2):
        x_e, x_t, v = rng.normal(size=(3, 3))
        qdot = control.joint_velocity(q, x_e, x_t, v, kp=2.0, kd=1.0, damping=0.0)
        np.testing.assert_allclose(kinematics.jacobian(q) @ qdot, v + 2.0 * (x_t - x_e),
                                   atol=1e-9)


def test_joint_velocity_with_a_null_space_term_keeps_the_task():
    rng = np.random.default_rng(6)
    q = random_q(rng, 1, margin=0.2)[0]
    x_e, x_t, v, = rng.normal(size=(3, 3))
    qdot0 = rng.normal(size=4)
    plain = control.joint_velocity(q, x_e, x_t, v, kp=1.0, kd=1.0, damping=0.0)
    both = control.joint_velocity(q, x_e, x_t, v, kp=1.0, kd=1.0, damping=0.0, qdot0=qdot0)
    J = kinematics.jacobian(q)
    np.testing.assert_allclose(J @ both, J @ plain, atol=1e-9)
    assert np.linalg.norm(both - plain) > 1e-3, "the null-space term did nothing"


def test_a_joint_at_its_limit_is_not_pushed_past_it():
    q = np.array([0.3, 0.4, -0.2, np.pi / 2])
    x_e = kinematics.forward_kinematics(q)
    centre = np.array([0.0, 0.0, 2.5])
    target = centre + 0.8 * (x_e - centre)  # in the hollow: only more bend would get closer
    qdot = control.joint_velocity(q, x_e, target, np.zeros(3), kp=1.0, kd=1.0, damping=0.1)
    assert qdot[3] == 0.0, f"expected joint 4 locked at its limit, got qdot[3]={qdot[3]}"


def test_joint_velocity_refuses_bad_input():
    with pytest.raises(ValueError, match=r"q must have shape \(4,\), got \(3,\)"):
        control.joint_velocity([0, 0, 0], np.zeros(3), np.zeros(3), np.zeros(3),
                               kp=1, kd=1, damping=0.1)
    with pytest.raises(ValueError, match=r"target must be finite"):
        control.joint_velocity(np.zeros(4), np.zeros(3), [0, np.nan, 0], np.zeros(3),
                               kp=1, kd=1, damping=0.1)
    with pytest.raises(ValueError, match=r"kp must be >= 0, got -1"):
        control.joint_velocity(np.zeros(4), np.zeros(3), np.zeros(3), np.zeros(3),
                               kp=-1, kd=1, damping=0.1)


def test_keep_out_pushes_a_near_target_out_and_leaves_a_far_one():
    rng = np.random.default_rng(8)
    box = np.array([2.0, 2.2, 7.0])
    for target in box + rng.normal(scale=1.5, size=(20, 3)):
        moved = control.keep_out(target, box, 1.7)
        gap = clearance.box_distance(target, box)
        if gap >= 1.7:
            np.testing.assert_array_equal(moved, target)
        else:
            assert abs(clearance.box_distance(moved, box) - 1.7) < 1e-9


def test_nullspace_task_refuses_bad_input():
    with pytest.raises(ValueError, match=r"softness must be > 0, got 0"):
        control.avoidance_velocity(np.zeros(4), np.zeros(3), softness=0)
    with pytest.raises(ValueError, match=r"q must have shape \(4,\), got \(2, 4\)"):
        control.avoidance_velocity(np.zeros((2, 4)), np.zeros(3))


# --- estimates: gating what vision says -------------------------------------------------------

def test_slope_recovers_a_constant_velocity():
    rng = np.random.default_rng(9)
    times = np.sort(rng.uniform(0, 1, 6))
    velocity = rng.normal(size=3)
    points = rng.normal(size=3) + times[:, None] * velocity
    np.testing.assert_allclose(estimates.slope(times, points), velocity, atol=1e-12)
    np.testing.assert_array_equal(estimates.slope([1.0], [[1.0, 2.0, 3.0]]), np.zeros(3))


def test_a_jump_is_set_aside_and_a_lasting_one_accepted_after_patience():
    track = estimates._Track(window=5, gate=0.5, patience=3)
    velocity = np.array([0.5, 0.0, 0.0])
    for k in range(5):
        track.update(0.1 * k, velocity * 0.1 * k)
    jump = np.array([2.0, 2.0, 0.0])  # e.g. the box taken for the sphere
    for k in range(5, 8):
        used = track.update(0.1 * k, jump)
        np.testing.assert_allclose(used, velocity * 0.1 * k, atol=1e-12)
    np.testing.assert_array_equal(track.update(0.8, jump), jump)  # patience used up


def test_the_other_object_is_never_taken_for_this_one():
    track = estimates._Track(window=5, gate=0.5, patience=0)
    for k in range(3):
        track.update(0.1 * k, np.zeros(3))
    box = np.array([0.3, 0.0, 0.0])  # within the gate, but nearer the box's own prediction
    np.testing.assert_array_equal(track.update(0.3, box + 0.05, rival=box), np.zeros(3))


def test_slope_refuses_bad_input():
    with pytest.raises(ValueError, match=r"points must have shape \(2, 3\), got \(3, 3\)"):
        estimates.slope([0.0, 1.0], np.zeros((3, 3)))


# --- the closed loop on the real simulator -----------------------------------------------------

def test_closed_loop_catches_up_with_the_target():
    with ivrkit.Sim(image_size=800) as sim:  # vision's target templates want 800 px
        run = control.follow_target(sim, 4.0, progress=False)
    assert run.t.shape == (40,) and run.q.shape == (40, 4) and run.end_effector.shape == (40, 3)
    distance = np.linalg.norm(run.end_effector - run.target, axis=1)
    assert distance[0] > 3.0, f"expected the arm to start far from the target, got {distance[0]}"
    assert distance[-10:].max() < 0.3, (
        f"expected the end effector within 0.3 m of the target after 3 s, got {distance[-10:]}")
    assert np.all(run.q >= LIMITS[:, 0] - 1e-12) and np.all(run.q <= LIMITS[:, 1] + 1e-12)
    text = repr(run)
    assert text.startswith("Run(40 ticks") and "nullspace=False" in text


def test_closed_loop_is_deterministic():
    runs = []
    for _ in range(2):
        with ivrkit.Sim(image_size=800) as sim:
            runs.append(control.follow_target(sim, 1.0, progress=False))
    np.testing.assert_array_equal(runs[0].q, runs[1].q)
    np.testing.assert_array_equal(runs[0].end_effector_estimate, runs[1].end_effector_estimate)


def test_follow_target_refuses_bad_input():
    with ivrkit.Sim(image_size=64) as sim:
        with pytest.raises(ValueError, match=r"seconds must be > 0, got -1"):
            control.follow_target(sim, -1)
        with pytest.raises(ValueError, match=r"kp must be >= 0, got -2"):
            control.follow_target(sim, 1.0, kp=-2)
        with pytest.raises(TypeError, match=r"nullspace must be True or False, got 'yes'"):
            control.follow_target(sim, 1.0, nullspace="yes")
        with pytest.raises(ValueError, match=r"q_start\[1\]=2.0 is outside joint 2's limits"):
            control.follow_target(sim, 1.0, q_start=[0, 2.0, 0, 0])
    with pytest.raises(ValueError, match="sim is closed"):
        control.follow_target(sim, 1.0, progress=False)
