"""Joint angles from sphere centres (ivrkit.vision.angles), on spheres placed by the kinematics.

The property of issue 14 (item 4): from one tick's spheres alone (no ``previous``),
:func:`vision.joint_angles` gives the within-limits angles that fit the spheres, so it is never
more than 0.15 rad off wherever the spheres determine the angles. Where they do not, no method
can be held to the truth; those configurations are found by a fit of our own from many starts
(:func:`best_fit_elsewhere`) and left out, and counted.
"""

import itertools

import numpy as np
import pytest

from ivrkit import geometry, kinematics, vision
from ivrkit.trajectories import sinusoidal_joints

LOW, HIGH = geometry.JOINT_LIMITS[1:, 0], geometry.JOINT_LIMITS[1:, 1]
HALF_PI = np.pi / 2

#: The bar: no estimate further than this from the truth, radians (any joint).
BAR = 0.15

#: Sphere noise: standard deviation per coordinate, metres (vision's spheres are a few mm off).
NOISE = 0.005


def spheres_of(q):
    """Blue, green and red centres ``(n, 3)`` each for ``(n, 3)`` angles q2..q4 (joint 1 at 0)."""
    points = kinematics.joint_positions(np.column_stack([np.zeros(len(q)), q]), check=False)
    return points["blue"], points["green"], points["red"]


def misfit(q, green, red):
    """Sum of squared distances (m^2) of green and red from where ``q`` (n, 3) puts them."""
    _, g, r = spheres_of(q)
    return np.sum((g - green) ** 2, axis=1) + np.sum((r - red) ** 2, axis=1)


def near_limit(rng, n):
    """``n`` angles within 0.09 rad of +-pi/2, most of them much closer."""
    return rng.choice([-1.0, 1.0], n) * (HALF_PI - rng.uniform(0, 0.3, n) ** 2)


def configurations(rng, n):
    """``(n, 3)`` seeded q2..q4 over the whole box of limits, in four equal parts: uniform;
    q2 and/or q4 near a limit; q3 near +-pi/2; and q3 near +-pi/2 with q2 and/or q4 near a
    limit too (where the branch flip of issue 14 was)."""
    parts = []
    for q3_near, others_near in ((False, False), (False, True), (True, False), (True, True)):
        q = rng.uniform(LOW, HIGH, size=(n // 4, 3))
        if q3_near:
            q[:, 1] = near_limit(rng, len(q))
        if others_near:
            which = rng.integers(0, 3, len(q))  # 0: q2 near its limit, 1: q4, 2: both
            for joint, pick in ((0, which != 1), (2, which != 0)):
                q[pick, joint] = near_limit(rng, pick.sum())
        parts.append(q)
    return np.vstack(parts)


def noisy_spheres(rng, q, noise):
    """Blue, green and red as vision would see them: the true centres plus Gaussian noise."""
    return [p + rng.normal(scale=noise, size=p.shape) for p in spheres_of(q)]


def fit_many(starts, free, green, red, iterations=20):
    """Our own fit: Gauss–Newton within the limits from each row of ``starts`` (m, 3), moving
    only the ``free`` (m, 3) joints, to the green and red rows (m, 3). Returns q and misfit."""
    q = starts.copy()
    target = np.hstack([green, red])
    for _ in range(iterations):
        rows = np.column_stack([np.zeros(len(q)), q])
        points = kinematics.joint_positions(rows, check=False)
        jacobians = kinematics.joint_jacobians(rows, check=False)
        residual = np.hstack([points["green"], points["red"]]) - target
        jac = np.concatenate([jacobians["green"], jacobians["red"]], axis=1)[:, :, 1:]

        def step(moving):
            j = jac * moving[:, None, :]
            jt = np.swapaxes(j, 1, 2)
            return np.linalg.solve(jt @ j + 1e-9 * np.eye(3), -(jt @ residual[:, :, None]))[..., 0]

        move = step(free)
        held = ((q <= LOW) & (move < 0)) | ((q >= HIGH) & (move > 0))
        q = np.clip(q + step(free & ~held), LOW, HIGH)
    return q, misfit(q, green, red)


def best_fit_elsewhere(q, green, red):
    """For each row of ``q`` (n, 3): the least misfit (m^2) of the observed green and red by any
    angles within the limits that differ from ``q`` by more than BAR in some joint.

    That region is the box minus a cube around ``q``; its best point is either a local minimum
    of the fit inside it or lies on the cube's faces. So: fits from a 3 x 3 x 3 grid of starts
    (kept if they end more than BAR away), and fits with one joint held on each face
    ``q_j +- BAR`` from a 3 x 3 grid of the other two and from ``q`` itself. (A 4-point grid
    and more steps find the same.)
    """
    grid = np.array([-1.0, 0.0, 1.0])
    box = np.array(list(itertools.product(grid, repeat=3)))
    face = np.array(list(itertools.product(grid, repeat=2)))
    starts, free, owner, valid = [], [], [], []
    for i, qi in enumerate(q):
        starts.append(box)
        free.append(np.ones(box.shape, bool))
        owner += [i] * len(box)
        valid += [True] * len(box)
        for joint, sign in itertools.product(range(3), (-1, 1)):
            others = [k for k in range(3) if k != joint]
            value = qi[joint] + sign * BAR
            rows = np.zeros((len(face) + 1, 3))
            rows[:-1, others], rows[-1, others] = face, qi[others]
            rows[:, joint] = np.clip(value, LOW[joint], HIGH[joint])
            held = np.ones(rows.shape, bool)
            held[:, joint] = False
            starts.append(rows)
            free.append(held)
            owner += [i] * len(rows)
            valid += [bool(LOW[joint] <= value <= HIGH[joint])] * len(rows)
    owner, valid = np.array(owner), np.array(valid)
    fitted, fits = fit_many(np.vstack(starts), np.vstack(free), green[owner], red[owner])
    elsewhere = valid & (np.abs(fitted - q[owner]).max(axis=1) > BAR - 1e-9)
    fits = np.where(elsewhere, fits, np.inf)
    return np.array([fits[owner == i].min() for i in range(len(q))])


def single_tick_estimates(blue, green, red):
    return np.array([vision.joint_angles({"blue": b, "green": g, "red": r})
                     for b, g, r in zip(blue, green, red)])


# -- the property --------------------------------------------------------------------------------


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["exact", "5mm"])
def test_single_ticks_give_the_angles_that_fit_wherever_the_spheres_determine_them(rng, noise):
    q = configurations(rng, 600)
    blue, green, red = noisy_spheres(rng, q, noise)
    estimate = single_tick_estimates(blue, green, red)
    error = np.abs(estimate - q).max(axis=1)
    truth_fit, estimate_fit = misfit(q, green, red), misfit(estimate, green, red)

    # The fit is the best within the limits: never worse than the true angles' own fit.
    worse = estimate_fit - truth_fit
    assert worse.max() <= 1e-9, (
        f"expected every estimate to fit the spheres at least as well as the truth "
        f"(tolerance 1e-9 m^2), got one {worse.max():.2e} m^2 worse at q = {q[np.argmax(worse)]}")

    # Undetermined: other angles, more than BAR away, fit the spheres as well as the truth does,
    # to within the noise's own sum of squares (6 coordinates) and a hair of float error.
    undetermined = best_fit_elsewhere(q, green, red) <= truth_fit + 6 * noise ** 2 + 1e-8
    determined = ~undetermined
    worst = int(np.argmax(np.where(determined, error, -1)))
    assert error[worst] <= BAR, (
        f"expected single-tick estimates within {BAR} rad where the spheres determine the "
        f"angles, got {error[worst]:.3f} rad at q = {q[worst]} (estimate {estimate[worst]})")

    # Why some are undetermined: all lie at q3 ~ +-pi/2 (link 2 along x), where link 2 cannot
    # show q2, and either q4 ~ 0 (link 3 cannot either: q2 is free) or q2 ~ +-pi/2 (the mirror
    # solution (q2 + pi, pi - q3, -q4) lies just beyond the limits).
    odd = q[undetermined]
    assert np.all(np.abs(np.cos(odd[:, 1])) < 0.1), (
        f"expected undetermined configurations only near q3 = +-pi/2, got {odd.round(3)}")
    assert np.all(np.minimum(np.abs(np.sin(odd[:, 2])), HALF_PI - np.abs(odd[:, 0])) < 0.2), (
        f"expected undetermined configurations only with q4 ~ 0 or q2 ~ +-pi/2, got {odd.round(3)}")
    assert undetermined.mean() < 0.1, (
        f"expected fewer than 10 % undetermined, got {undetermined.sum()} of {len(q)}")


@pytest.mark.parametrize("noise", [0.0, NOISE], ids=["exact", "5mm"])
def test_single_ticks_over_the_task_2_1_motion(rng, noise):
    # Every 0.05 s over 40 s, each tick on its own; the spheres determine the angles throughout.
    t = np.arange(0.0, 40.0 + 1e-9, 0.05)
    q = sinusoidal_joints(t)[:, 1:]
    estimate = single_tick_estimates(*noisy_spheres(rng, q, noise))
    error = np.abs(estimate - q).max(axis=1)
    worst = int(np.argmax(error))
    tolerance = 1e-6 if noise == 0 else BAR
    assert error[worst] <= tolerance, (
        f"expected every tick within {tolerance} rad, got {error[worst]:.3g} rad at "
        f"t = {t[worst]:.2f} s: truth {q[worst].round(3)}, estimate {estimate[worst].round(3)}")


# -- the rest ------------------------------------------------------------------------------------


def test_arm_points_are_the_kinematics_with_joint_1_at_0(rng):
    q = rng.uniform(LOW, HIGH, size=(20, 3))
    green, red = vision.arm_points(q)
    points = kinematics.joint_positions(np.column_stack([np.zeros(20), q]))
    assert np.allclose(green, points["green"]) and np.allclose(red, points["red"])
    one = vision.arm_points(q[3])
    assert one[0].shape == (3,) and np.allclose(one[1], red[3])
    with pytest.raises(ValueError, match=r"q must have shape \(3,\) or \(n, 3\), got \(4,\)"):
        vision.arm_points(np.zeros(4))


def test_joint_angles_invert_forward_kinematics(rng):
    for q in rng.uniform(-1.4, 1.4, size=(30, 3)):
        green, red = vision.arm_points(q)
        spheres = {"yellow": np.zeros(3), "blue": np.array([0, 0, 2.5]), "green": green,
                   "red": red}
        got = vision.joint_angles(spheres)
        assert np.allclose(got, q, atol=1e-6), f"expected {q}, got {got} (tolerance 1e-6 rad)"


def test_closed_form_jumps_at_the_singularity_least_squares_does_not():
    # Link 2 along +x (q3 = pi/2): the closed form cannot see q2; link 3 still shows it.
    q = np.array([0.8, np.pi / 2, 1.0])
    green, red = vision.arm_points(q)
    noisy = {"blue": np.array([0, 0, 2.5]), "green": green + [0, 0.002, -0.002], "red": red}
    least_squares = vision.joint_angles(noisy)
    assert np.abs(least_squares - q).max() < 0.01, f"expected about {q}, got {least_squares}"
    closed = vision.joint_angles(noisy, method="closed_form")
    assert np.abs(closed[0] - q[0]) > 0.3, f"expected the closed form's q2 off, got {closed}"


def test_previous_does_not_hold_on_to_a_wrong_branch():
    # Issue 14's t = 9 s: the old answer as ``previous`` must not win over the spheres.
    q = sinusoidal_joints(9.0)[1:]
    green, red = vision.arm_points(q)
    wrong = np.array([-HALF_PI, HALF_PI, -q[2]])
    got = vision.joint_angles({"green": green, "red": red}, previous=wrong)
    assert np.abs(got - q).max() < 1e-6, f"expected {q.round(4)}, got {got.round(4)}"


def test_previous_is_kept_where_the_spheres_cannot_tell():
    # q3 = pi/2 with q4 = 0: link 2 and link 3 both lie along x, and q2 does not move them.
    green, red = vision.arm_points([0.2, HALF_PI, 0.0])
    spheres = {"green": green, "red": red}
    got = vision.joint_angles(spheres, previous=[0.7, 1.5, 0.05])
    assert np.allclose(got, [0.7, HALF_PI, 0.0], atol=0.01), (
        f"expected previous's q2 = 0.7 kept (any q2 fits), got {got}")
    alone = vision.joint_angles(spheres)
    fit = misfit(alone[None, :], green[None, :], red[None, :])[0]
    assert fit < 1e-12, f"expected a q that fits exactly without previous, got misfit {fit:.2e}"


def test_joint_angles_with_missing_spheres_fall_back_on_previous():
    q = np.array([0.3, -0.4, 0.9])
    green, red = vision.arm_points(q)
    previous = q + 0.05
    no_red = vision.joint_angles({"green": green, "red": None}, previous=previous)
    assert np.allclose(no_red[:2], q[:2], atol=1e-6) and no_red[2] == pytest.approx(previous[2])
    no_green = vision.joint_angles({"green": None, "red": red}, previous=previous)
    assert np.abs(no_green - q).max() < 0.05, f"expected about {q}, got {no_green}"
    nothing = vision.joint_angles({"green": None, "red": None}, previous=previous)
    assert np.allclose(nothing, previous)
    assert np.allclose(vision.joint_angles({}), 0.0)
