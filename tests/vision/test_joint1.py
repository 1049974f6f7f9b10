"""Option 4.1, joint 1 moving: q1..q4 from the spheres, the two branches, continuity (real renders).

The accuracy asked of it, on 800 px images under both lightings, from a known start: every joint
within 0.15 rad of the truth at every tick (the original's bar), RMSE <= 0.03 rad per joint.
The bench (``python -m ivrkit bench --only options``) runs the same over 30 s at 10 Hz.
"""

import subprocess
import sys

import numpy as np
import pytest

import ivrkit
from ivrkit import geometry, kinematics, trajectories, vision
from ivrkit.vision import joint1

from conftest import random_joints

MAX_ERROR = 0.15
MAX_RMSE = 0.03


def _bent(rng, n):
    """Random joint angles away from where the spheres stop telling q apart."""
    q = random_joints(rng, n)
    q[:, 1] = np.clip(q[:, 1], -1.3, 1.3)
    q[:, 3] = np.sign(q[:, 3]) * np.clip(np.abs(q[:, 3]), 0.3, 1.5)
    return q


# -- the geometry ----------------------------------------------------------------------------------


def test_the_mirror_branch_puts_every_sphere_in_the_same_place(rng):
    for q in random_joints(rng, 50):
        mirror = vision.mirror_branch(q)
        assert geometry.JOINT_LIMITS[0, 0] <= mirror[0] <= geometry.JOINT_LIMITS[0, 1]
        for colour, position in kinematics.joint_positions(mirror).items():
            expected = kinematics.joint_positions(q)[colour]
            assert np.allclose(position, expected, atol=1e-9), (
                f"{colour} of the mirror of {q}: expected {expected}, got {position} "
                f"(tolerance 1e-9 m)")


def test_the_closed_form_finds_both_branches(rng):
    for q in _bent(rng, 50):
        spheres = kinematics.joint_positions(q)
        branches = vision.closed_form_branches(spheres["blue"], spheres["green"], spheres["red"])
        wrapped = [np.r_[np.angle(np.exp(1j * (b[0] - q[0]))), b[1:] - q[1:]] for b in branches]
        mirrored = [np.r_[np.angle(np.exp(1j * (b[0] - vision.mirror_branch(q)[0]))),
                          b[1:] - vision.mirror_branch(q)[1:]] for b in branches]
        found = min(np.abs(w).max() for w in wrapped)
        found_mirror = min(np.abs(m).max() for m in mirrored)
        assert max(found, found_mirror) < 1e-6, (
            f"expected {q} and its mirror among {branches}, off by {found:.2e} and "
            f"{found_mirror:.2e} rad (tolerance 1e-6)")


def test_exact_spheres_give_the_angles_back_on_the_branch_of_previous(rng):
    for q in _bent(rng, 40):
        spheres = kinematics.joint_positions(q)
        for expected in (q, vision.mirror_branch(q)):
            previous = np.clip(expected + rng.normal(0, 0.1, 4), geometry.JOINT_LIMITS[:, 0],
                               geometry.JOINT_LIMITS[:, 1])
            got = vision.all_joint_angles(spheres, previous=previous)
            # The pull towards `previous` leaves at most lambda / (s^2 + lambda) of its error,
            # with s the spheres' weakest hold on the angles.
            pull = joint1.PRIOR_WEIGHT / (vision.observability(expected) ** 2
                                          + joint1.PRIOR_WEIGHT)
            tolerance = pull * np.linalg.norm(previous - expected) + 1e-4
            error = np.linalg.norm(got - expected)
            assert error < tolerance, (f"expected {expected} from previous {previous}, got "
                                       f"{got} ({error:.4f} rad off, tolerance {tolerance:.4f})")


def test_q1_is_held_where_the_arm_beyond_joint_2_is_straight(rng):
    upright = vision.all_joint_angles(kinematics.joint_positions(np.zeros(4)),
                                      previous=[1.3, 0.0, 0.0, 0.0])
    assert np.allclose(upright, [1.3, 0, 0, 0], atol=1e-6), (
        f"arm upright: expected the previous q1 = 1.3 kept, got {upright} (tolerance 1e-6)")
    for q in random_joints(rng, 20):
        q[3] = 0.0                                  # link 3 in line with link 2
        assert vision.observability(q) < 1e-9
        previous = q.copy()
        previous[0] = np.clip(q[0] + rng.uniform(-0.5, 0.5), -np.pi, np.pi)
        spheres = kinematics.joint_positions(q)
        got = vision.all_joint_angles(spheres, previous=previous)
        # Any q1 fits these spheres: the fit is the one of them nearest previous.
        fitted = kinematics.joint_positions(got)
        for colour in ("green", "red"):
            miss = np.linalg.norm(fitted[colour] - spheres[colour])
            assert miss < 1e-3, f"{colour}: expected fitted within 1 mm, got {miss:.4f} m"
        nearest, truth = np.linalg.norm(got - previous), np.linalg.norm(q - previous)
        assert nearest <= truth + 1e-6, (
            f"expected a fit at most {truth:.4f} rad from previous, got {nearest:.4f} rad")


def test_q1_unwraps_across_pi():
    q = np.array([np.pi - 0.02, 0.4, 0.3, 0.8])
    spheres = kinematics.joint_positions(q)
    got = vision.all_joint_angles(spheres, previous=[np.pi - 0.05, 0.4, 0.3, 0.8])
    assert abs(got[0] - q[0]) < 1e-3, f"q1: expected {q[0]:.4f}, got {got[0]:.4f} (tol 1e-3)"
    beyond = vision.all_joint_angles(spheres, previous=[np.pi, 0.4, 0.3, 0.8])
    assert -np.pi <= beyond[0] <= np.pi


def test_a_sphere_not_located_leaves_what_it_tells_at_previous():
    q = np.array([0.7, 0.5, -0.4, 1.0])
    spheres = kinematics.joint_positions(q)
    previous = np.array([0.7, 0.5, -0.4, 0.6])
    got = vision.all_joint_angles({**spheres, "red": None}, previous=previous)
    assert np.allclose(got, previous, atol=0.01), f"expected {previous}, got {got} (tol 0.01)"
    nothing = vision.all_joint_angles({"yellow": None, "blue": None, "green": None, "red": None},
                                      previous=previous)
    assert np.array_equal(nothing, previous)


def test_observability_vanishes_where_the_spheres_cannot_tell():
    assert vision.observability([1.0, 0.4, 0.3, 0.0]) < 1e-9          # q4 = 0
    assert vision.observability([1.0, np.pi / 2, 0.3, 0.8]) < 1e-9    # q2 = pi/2: q1 + q3
    assert vision.observability([1.0, 0.4, 0.3, 0.8]) > 0.5
    assert vision.observability(np.zeros((3, 4))).shape == (3,)


def test_continuity_is_what_picks_the_branch():
    """Started on either branch, the estimate stays on it: the spheres are the same on both."""
    t = np.arange(1, 151) / 10
    truth = np.column_stack([1.5 + 0.8 * np.sin(t / 4), np.sin(t / 5), 0.8 * np.sin(t / 6),
                             1.2 * np.cos(t / 3)])
    located = [kinematics.joint_positions(q) for q in truth]
    for branch in (truth, np.array([vision.mirror_branch(q) for q in truth])):
        estimates = vision.estimate_motion(located, start=branch[0])
        error = np.abs(estimates - branch).max()
        assert error < 0.05, (f"expected to stay within 0.05 rad of the branch started on, "
                              f"got {error:.3f} rad off")


def test_estimate_motion_follows_exact_spheres_through_a_straight_passage():
    t = np.arange(1, 201) / 10
    truth = trajectories.sinusoids(t, amplitudes=(2.5, 1.0, 0.8, 1.2),
                                   periods=(25.0, 30.0, 35.0, 20.0), phases=(0, 0, 0, 1.0))
    estimates = vision.estimate_motion([kinematics.joint_positions(q) for q in truth],
                                       start=truth[0])
    error = np.abs(estimates - truth).max()
    assert error < 0.05, f"expected within 0.05 rad of the truth, got {error:.3f} rad"


@pytest.mark.parametrize("call, message", [
    (lambda: vision.all_joint_angles([1, 2, 3]), r"spheres must be a dict"),
    (lambda: vision.all_joint_angles({"purple": np.zeros(3)}),
     r"spheres key must be one of \('yellow', 'blue', 'green', 'red'\), got 'purple'"),
    (lambda: vision.all_joint_angles({"red": [1, 2]}),
     r"spheres\['red'\] must have shape \(3,\), got \(2,\)"),
    (lambda: vision.all_joint_angles({}, previous=[0, 0, 0]),
     r"previous must have shape \(4,\), got \(3,\)"),
    (lambda: vision.all_joint_angles({}, prior_weight=0), r"prior_weight must be > 0, got 0"),
    (lambda: vision.estimate_motion([{}], start=[0, 2, 0, 0]),
     r"start\[1\]=2.0 is outside joint 2's limits"),
    (lambda: vision.estimate_motion([{}, {"red": [np.nan, 0, 0]}]),
     r"spheres\[1\]\['red'\] must be finite"),
    (lambda: vision.estimate_motion([{}], velocity_gain=1.5),
     r"velocity_gain must be <= 1, got 1.5"),
    (lambda: vision.mirror_branch([4.0, 0, 0, 0]), r"q\[0\]=4.0 is outside joint 1's limits"),
    (lambda: vision.closed_form_branches([0, 0, 2.5], [0, 0, 2.5], [0, 0, 5]),
     r"green must differ from blue"),
])
def test_bad_input_is_refused(call, message):
    with pytest.raises((TypeError, ValueError), match=message):
        call()


def test_importing_vision_loads_no_display_or_jupyter():
    """Vision may use kinematics (SymPy, derived once), the stage before it; never display."""
    code = ("import sys, ivrkit.vision; shown = [m for m in ('matplotlib', 'ipywidgets', "
            "'IPython') if m in sys.modules]; assert not shown, shown")
    subprocess.run([sys.executable, "-c", code], check=True)


# -- on real renders -------------------------------------------------------------------------------

#: (motion, lighting, start time s, seconds), each at 5 Hz: joint 1 on its +-pi sinusoid from
#: the start through both hard passages (q2 -> pi/2 with q1 -> pi at t = 7.5 s; q4 = 0 running
#: into q2 -> -pi/2 at t = 19.5-22.5 s), the second under the varying light from a start in
#: mid-motion, and two seeded random motions of other amplitudes and periods.
RUNS = [("joint1_moving", "fixed", 0.0, 24.0), ("joint1_moving", "varying", 14.0, 12.0),
        (31, "fixed", 0.0, 12.0), (32, "varying", 0.0, 12.0)]


RATE = 5.0


def _record(motion, lighting, start, seconds, rate=RATE):
    """Run ``motion`` from the known start ``motion(start)``; spheres by vision and the truth."""
    signal = trajectories.joint1_moving if motion == "joint1_moving" else (
        trajectories.random_sinusoids(motion))
    located, truth = [], []
    with ivrkit.Sim(image_size=800, lighting=lighting) as sim:
        sim.set_joints(signal(start))
        for _ in range(int(round(seconds * rate))):
            sim.command(signal(start + sim.t))
            sim.step(1 / rate)
            located.append(vision.locate_spheres(sim.render(), sim.cameras))
            truth.append(sim.truth().joints)
    return signal(start), located, np.array(truth)


@pytest.fixture(scope="module", params=RUNS, ids=lambda run: f"{run[0]}-{run[1]}-from-{run[2]:g}s")
def recording(request):
    return request.param, _record(*request.param)


def test_all_four_angles_over_a_motion(recording):
    run, (start, located, truth) = recording
    error = vision.estimate_motion(located, start=start) - truth
    worst, rmse = np.abs(error).max(axis=0), np.sqrt((error ** 2).mean(axis=0))
    for j in range(4):
        when = run[2] + (np.argmax(np.abs(error[:, j])) + 1) / RATE
        assert worst[j] <= MAX_ERROR, (
            f"{run}: joint {j + 1} worst error: expected <= {MAX_ERROR} rad, got "
            f"{worst[j]:.3f} rad at t = {when:.1f} s")
        assert rmse[j] <= MAX_RMSE, (
            f"{run}: joint {j + 1} RMSE: expected <= {MAX_RMSE} rad, got {rmse[j]:.4f} rad")


def test_the_signal_of_option_4_1():
    t = np.linspace(0, 60, 121)
    q = trajectories.joint1_moving(t)
    np.testing.assert_allclose(q[:, 0], np.pi * np.sin(np.pi * t / 15))
    np.testing.assert_array_equal(q[:, 1:], trajectories.sinusoidal_joints(t)[:, 1:])
    assert joint1.PRIOR_WEIGHT > 0
