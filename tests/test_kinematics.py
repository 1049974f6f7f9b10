"""Tests of ivrkit.kinematics: the derivation, the numbers, the checks."""

import numpy as np
import pytest
import sympy

from ivrkit import geometry, kinematics

LIMITS = np.asarray(geometry.JOINT_LIMITS)


def random_q(rng, n, margin=0.0):
    return rng.uniform(LIMITS[:, 0] + margin, LIMITS[:, 1] - margin, size=(n, 4))


def report_fk():
    """The report's FK formula (section 3.1), transcribed independently of ivrkit."""
    q1, q2, q3, q4 = kinematics.JOINT_SYMBOLS
    s1, s2, s3, s4 = (sympy.sin(q) for q in (q1, q2, q3, q4))
    c1, c2, c3, c4 = (sympy.cos(q) for q in (q1, q2, q3, q4))
    r = sympy.Rational(7, 2)  # the report's 3.5
    return sympy.Matrix([
        3 * (s1 * s2 * c3 + s3 * c1) * c4 + r * s1 * s2 * c3 + 3 * s1 * s4 * c2 + r * s3 * c1,
        3 * (s1 * s3 - s2 * c1 * c3) * c4 + r * s1 * s3 - r * s2 * c1 * c3 - 3 * s4 * c1 * c2,
        -3 * s2 * s4 + 3 * c2 * c3 * c4 + r * c2 * c3 + sympy.Rational(5, 2),
    ])


def test_symbolic_fk_is_the_reports_formula():
    difference = sympy.simplify(kinematics.symbolic_fk() - report_fk())
    assert difference == sympy.zeros(3, 1), f"expected 0, got {difference.T}"


def test_symbolic_fk_is_a_fresh_sympy_matrix_in_q1_to_q4():
    fk = kinematics.symbolic_fk()
    assert isinstance(fk, sympy.Matrix) and fk.shape == (3, 1)
    assert fk.free_symbols == set(kinematics.JOINT_SYMBOLS)
    fk[0] = 0  # a caller editing its copy must not change the cached derivation
    assert kinematics.symbolic_fk()[0] != 0


def test_end_effector_at_zero_is_straight_up():
    np.testing.assert_allclose(kinematics.forward_kinematics(np.zeros(4)), [0, 0, 9], atol=1e-12)


def test_numeric_fk_matches_the_symbolic_expression():
    rng = np.random.default_rng(0)
    fk = kinematics.symbolic_fk()
    for q in random_q(rng, 5):
        expected = np.array(fk.subs(dict(zip(kinematics.JOINT_SYMBOLS, q))), dtype=float)[:, 0]
        np.testing.assert_allclose(kinematics.forward_kinematics(q), expected, atol=1e-12)


def test_batches_give_the_same_numbers_as_single_calls():
    # One configuration takes its own, faster path (scalars): bit for bit the batch's numbers.
    q = random_q(np.random.default_rng(1), 200)
    for function in (kinematics.forward_kinematics, kinematics.jacobian):
        np.testing.assert_array_equal(function(q), [function(row) for row in q],
                                      err_msg=function.__name__)
    for function in (kinematics.joint_positions, kinematics.joint_jacobians):
        batch = function(q)
        for i, row in enumerate(q):
            for name, value in function(row).items():
                np.testing.assert_array_equal(value, batch[name][i],
                                              err_msg=f"{function.__name__} {name}")


def test_jacobian_matches_central_finite_differences():
    rng = np.random.default_rng(2)
    h = 1e-6
    for q in random_q(rng, 20, margin=2 * h):
        numeric = np.column_stack([
            (kinematics.forward_kinematics(q + h * e) - kinematics.forward_kinematics(q - h * e))
            / (2 * h) for e in np.eye(4)])
        got = kinematics.jacobian(q)
        assert np.allclose(got, numeric, atol=1e-6), (
            f"at q={q}: expected {numeric}, got {got}, tolerance 1e-6")


def test_symbolic_jacobian_is_the_derivative_of_symbolic_fk():
    expected = kinematics.symbolic_fk().jacobian(sympy.Matrix(kinematics.JOINT_SYMBOLS))
    assert sympy.simplify(kinematics.symbolic_jacobian() - expected) == sympy.zeros(3, 4)


def test_joint_jacobians_match_finite_differences_of_joint_positions():
    rng = np.random.default_rng(9)
    h = 1e-6
    for q in random_q(rng, 5, margin=2 * h):
        jacobians = kinematics.joint_jacobians(q)
        for name in geometry.SPHERE_COLOURS:
            numeric = np.column_stack([(kinematics.joint_positions(q + h * e)[name]
                                        - kinematics.joint_positions(q - h * e)[name]) / (2 * h)
                                       for e in np.eye(4)])
            np.testing.assert_allclose(jacobians[name], numeric, atol=1e-6)
    np.testing.assert_allclose(kinematics.joint_jacobians(q)["red"], kinematics.jacobian(q))


def test_joint_positions_keep_the_link_lengths():
    q = random_q(np.random.default_rng(3), 50)
    points = kinematics.joint_positions(q)
    np.testing.assert_allclose(points["yellow"], 0, atol=1e-12)
    np.testing.assert_allclose(points["blue"], np.tile([0, 0, 2.5], (50, 1)), atol=1e-12)
    for (a, b), length in zip((("yellow", "blue"), ("blue", "green"), ("green", "red")),
                              geometry.LINK_LENGTHS):
        np.testing.assert_allclose(np.linalg.norm(points[b] - points[a], axis=1), length)
    np.testing.assert_allclose(points["red"], kinematics.forward_kinematics(q))


@pytest.mark.parametrize("q, match", [
    ([0, 0, 0], r"q must have shape \(4,\), got \(3,\)"),
    ([[0, 0, 0]], r"q must have shape \(n, 4\), got \(1, 3\)"),
    ([0, np.nan, 0, 0], r"q must be finite, got q\[1\]=nan"),
    ([0, 0, np.inf, 0], r"q must be finite, got q\[2\]=inf"),
    ([0, 2.0, 0, 0], r"q\[1\]=2.0 is outside joint 2's limits \[-1.571, 1.571\]"),
    ([4.0, 0, 0, 0], r"q\[0\]=4.0 is outside joint 1's limits \[-3.142, 3.142\]"),
])
@pytest.mark.parametrize("function", [kinematics.forward_kinematics, kinematics.jacobian,
                                      kinematics.joint_positions])
def test_bad_joint_angles_are_refused(function, q, match):
    with pytest.raises(ValueError, match=match):
        function(q)


def test_limits_themselves_are_accepted():
    q = [np.pi, np.pi / 2, -np.pi / 2, np.pi / 2]
    assert kinematics.forward_kinematics(q).shape == (3,)


def test_text_is_refused_with_a_type_error():
    with pytest.raises(TypeError, match="q must be an array of numbers"):
        kinematics.forward_kinematics("0000")
