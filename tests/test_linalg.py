"""Pure-Python matrix algebra of controller_fmu.linalg against numpy/scipy."""
import math

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given, settings
from hypothesis import strategies as st

from controller_fmu import linalg as la
from fmu_runtime.errors import InputError

A_NOMINAL = 1.0 / 15.0
TAU_NOMINAL = 0.2
T_NOMINAL = 0.5


def relative_error(actual, expected):
    actual, expected = np.asarray(actual, dtype=complex), np.asarray(expected, dtype=complex)
    return np.linalg.norm(actual - expected, 1) / np.linalg.norm(expected, 1)


def matched(values, reference):
    """``values`` reordered to pair each reference eigenvalue with its nearest."""
    remaining = list(values)
    ordered = []
    for target in reference:
        nearest = min(remaining, key=lambda z: abs(z - target))
        remaining.remove(nearest)
        ordered.append(nearest)
    return np.array(ordered)


def regulator_van_loan_matrix():
    """The 10x10 Van Loan matrix of the nominal regulator cost, times T."""
    F = np.array([[0, 1, 0, 0], [0, 0, 0, A_NOMINAL], [1, 0, 0, 0], [0, 0, 0, -1 / TAU_NOMINAL]])
    G = np.array([[0], [0], [0], [1 / TAU_NOMINAL]])
    Fa = np.block([[F, G], [np.zeros((1, 5))]])
    Qa = scipy.linalg.block_diag(np.diag([100.0, 1.0, 5.0, 1.0]), [[1.0]])
    return np.block([[-Fa.T, Qa], [np.zeros((5, 5)), Fa]]) * T_NOMINAL


def estimator_van_loan_matrix(cm_noise_gain):
    F_e = np.array([[0, 1, 0], [0, 0, -A_NOMINAL], [0, 0, 0]])
    G_d = np.array([[0.0], [1.0], [cm_noise_gain]])
    return np.block([[-F_e, 0.5 * G_d @ G_d.T], [np.zeros((3, 3)), F_e.T]]) * T_NOMINAL


def test_elementary_operations_match_numpy():
    rng = np.random.default_rng(1)
    a, b, c = rng.standard_normal((3, 4)), rng.standard_normal((4, 2)), rng.standard_normal((3, 4))
    np.testing.assert_allclose(la.matmul(a.tolist(), b.tolist()), a @ b, rtol=1e-14)
    np.testing.assert_array_equal(la.transpose(a.tolist()), a.T)
    np.testing.assert_array_equal(la.add(a.tolist(), c.tolist()), a + c)
    np.testing.assert_array_equal(la.subtract(a.tolist(), c.tolist()), a - c)
    np.testing.assert_array_equal(la.scale(2.5, a.tolist()), 2.5 * a)
    np.testing.assert_array_equal(la.identity(3), np.eye(3))
    np.testing.assert_array_equal(la.zeros(2, 3), np.zeros((2, 3)))
    np.testing.assert_array_equal(la.diagonal([1, 2]), np.diag([1.0, 2.0]))
    np.testing.assert_array_equal(la.column([1, 2]), [[1.0], [2.0]])
    assert la.shape(a.tolist()) == (3, 4)
    assert la.max_abs(a.tolist()) == np.max(np.abs(a))
    assert la.norm_1(a.tolist()) == pytest.approx(np.linalg.norm(a, 1), rel=1e-15)
    square = rng.standard_normal((3, 3))
    np.testing.assert_array_equal(la.symmetric_part(square.tolist()), (square + square.T) / 2)


def test_block_and_submatrix_match_numpy():
    rng = np.random.default_rng(2)
    a, b = rng.standard_normal((2, 3)), rng.standard_normal((2, 1))
    c, d = rng.standard_normal((1, 3)), rng.standard_normal((1, 1))
    assembled = la.block([[a.tolist(), b.tolist()], [c.tolist(), d.tolist()]])
    np.testing.assert_array_equal(assembled, np.block([[a, b], [c, d]]))
    np.testing.assert_array_equal(la.submatrix(assembled, slice(1, None), slice(None, 2)),
                                  np.block([[a, b], [c, d]])[1:, :2])


def test_solve_matches_numpy_and_needs_pivoting():
    rng = np.random.default_rng(3)
    for n in range(1, 9):
        a, b = rng.standard_normal((n, n)), rng.standard_normal((n, 2))
        np.testing.assert_allclose(la.solve(a.tolist(), b.tolist()), np.linalg.solve(a, b), rtol=1e-10, atol=1e-12)
    # Zero leading pivot: without row exchanges this fails.
    a = [[0.0, 1.0], [1.0, 1.0]]
    np.testing.assert_allclose(la.solve(a, [[1.0], [2.0]]), [[1.0], [1.0]], rtol=1e-15)


def test_solve_singular_raises_input_error():
    with pytest.raises(InputError, match="singular"):
        la.solve([[1.0, 2.0], [2.0, 4.0]], [[1.0], [1.0]])


@settings(max_examples=40, deadline=None)
@given(st.integers(min_value=1, max_value=6), st.integers(min_value=0, max_value=2 ** 32 - 1))
def test_solve_residual_is_at_rounding_level(n, seed):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n)) + n * np.eye(n)  # bounded condition number
    b = rng.standard_normal((n, 1))
    x = np.array(la.solve(a.tolist(), b.tolist()))
    assert np.linalg.norm(a @ x - b) <= 1e-13 * (np.linalg.norm(a) * np.linalg.norm(x) + np.linalg.norm(b))


def test_expm_matches_scipy_on_random_matrices():
    rng = np.random.default_rng(4)
    for n in range(1, 11):
        for size in (0.01, 0.3, 1.0, 2.0):
            m = rng.standard_normal((n, n)) * size / math.sqrt(n)
            assert relative_error(la.expm(m.tolist()), scipy.linalg.expm(m)) < 1e-13


@pytest.mark.parametrize("matrix", [
    regulator_van_loan_matrix(),
    estimator_van_loan_matrix(4.0),
    estimator_van_loan_matrix(0.0),
], ids=["regulator-10x10", "estimator-6x6", "oblivious-estimator-6x6"])
def test_expm_matches_scipy_on_the_design_matrices(matrix):
    assert relative_error(la.expm(matrix.tolist()), scipy.linalg.expm(matrix)) < 1e-13


def test_expm_known_closed_forms():
    np.testing.assert_array_equal(la.expm([[0.0, 0.0], [0.0, 0.0]]), np.eye(2))
    np.testing.assert_allclose(la.expm([[1.0, 0.0], [0.0, -3.0]]), np.diag([math.e, math.exp(-3.0)]), rtol=1e-14)
    w = 2.0
    np.testing.assert_allclose(la.expm([[0.0, w], [-w, 0.0]]),
                               [[math.cos(w), math.sin(w)], [-math.sin(w), math.cos(w)]], rtol=1e-14, atol=1e-15)
    nilpotent = [[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.0]]
    np.testing.assert_allclose(la.expm(nilpotent), [[1, 1, 0.5], [0, 1, 1], [0, 0, 1]], rtol=1e-15)


def test_expm_keeps_structural_zeros_exact():
    # Row 2 and column 5 of the oblivious-estimator Van Loan matrix are zero:
    # the exponential has exactly e2ᵀ and e5 there (scipy's Padé need not).
    exponential = la.expm(estimator_van_loan_matrix(0.0).tolist())
    assert exponential[2] == [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    assert [row[5] for row in exponential] == [0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    assert all(exponential[i][j] == 0.0 for i in range(3, 6) for j in range(3))


def test_exp_and_gramian_matches_quadrature_for_a_stiff_mode():
    # Time constant 1 ms over 0.5 s: the single-exponential Van Loan formula
    # would need e^500; the doubling keeps full accuracy.
    f = np.array([[0.0, 1.0], [0.0, -1000.0]])
    q = np.diag([1.0, 2.0])
    transition, gramian = la.exp_and_gramian(f.tolist(), q.tolist(), 0.5)
    assert relative_error(transition, scipy.linalg.expm(f * 0.5)) < 1e-14
    # Closed form: e^(f s) = [[1, (1 - e^(-ks))/k], [0, e^(-ks)]], k = 1000.
    k, t = 1000.0, 0.5
    g11 = t
    g12 = (t - (1 - math.exp(-k * t)) / k) / k
    g22 = (t - 2 * (1 - math.exp(-k * t)) / k + (1 - math.exp(-2 * k * t)) / (2 * k)) / k ** 2 \
        + 2 * (1 - math.exp(-2 * k * t)) / (2 * k)
    np.testing.assert_allclose(gramian, [[g11, g12], [g12, g22]], rtol=1e-12)


def test_exp_and_gramian_is_van_loan_for_a_mild_matrix():
    rng = np.random.default_rng(5)
    f, q = rng.standard_normal((3, 3)), np.diag([1.0, 0.5, 2.0])
    transition, gramian = la.exp_and_gramian(f.tolist(), q.tolist(), 0.7)
    e = scipy.linalg.expm(np.block([[-f.T, q], [np.zeros((3, 3)), f]]) * 0.7)
    np.testing.assert_allclose(transition, e[3:, 3:], rtol=1e-13)
    np.testing.assert_allclose(gramian, e[3:, 3:].T @ e[:3, 3:], rtol=1e-12)


def test_eigenvalues_match_numpy_on_random_matrices():
    rng = np.random.default_rng(6)
    for n in range(1, 8):
        for _ in range(10):
            m = rng.standard_normal((n, n))
            reference = np.linalg.eigvals(m)
            values = la.eigenvalues(m.tolist())
            assert len(values) == n
            np.testing.assert_allclose(matched(values, reference), reference, atol=1e-10)


@pytest.mark.parametrize("matrix, expected", [
    ([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]],
     [1.0, complex(-0.5, math.sqrt(3) / 2), complex(-0.5, -math.sqrt(3) / 2)]),
    ([[0.0, 1.0], [-1.0, 0.0]], [1j, -1j]),
    ([[2.0, 5.0, 7.0], [0.0, -1.0, 3.0], [0.0, 0.0, 0.5]], [2.0, -1.0, 0.5]),
    ([[3.0]], [3.0]),
], ids=["cyclic-permutation", "rotation", "triangular", "scalar"])
def test_eigenvalues_special_cases(matrix, expected):
    np.testing.assert_allclose(matched(la.eigenvalues(matrix), expected), expected, atol=1e-13)


def test_total_and_dot_are_the_left_fold_of_cpython_3_11s_sum_not_3_12s_compensated_one():
    # ((0.0 + 1e16) + 1.0) - 1e16 = 0.0 in doubles; a compensated sum (CPython 3.12's sum(), math.fsum) gives 1.0
    assert la.total([1e16, 1.0, -1e16]) == 0.0
    assert la.dot([1e16, 1.0, -1e16], [1.0, 1.0, 1.0]) == 0.0
    assert math.fsum([1e16, 1.0, -1e16]) == 1.0
    # the fold starts from +0.0, as sum() does: a sum of negative zeros is +0.0
    assert math.copysign(1.0, la.total([-0.0, -0.0])) == 1.0
    assert la.dot([], []) == 0.0 and la.total(iter([0.1, 0.2, 0.3])) == (0.1 + 0.2) + 0.3


def test_no_builtin_sum_or_math_hypot_in_the_controller_package():
    """Both give other bits under other CPythons (sum() of floats is compensated from 3.12, hypot changed in 3.10)."""
    import ast
    from pathlib import Path

    import controller_fmu

    calls = []
    for path in Path(controller_fmu.__file__).parent.rglob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Call):
                name = ast.unparse(node.func)
                if name in ("sum", "math.hypot", "math.dist", "math.prod", "math.sumprod", "statistics.mean"):
                    calls.append(f"{path.name}:{node.lineno} {name}")
    assert calls == []
