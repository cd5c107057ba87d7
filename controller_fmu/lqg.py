"""Discrete LQR and Kalman design in pure Python: cost and noise discretization, DARE, gains.

Everything here is standard library only, since it runs at FMU initialization
in a host Python that may have no numpy.  The functions follow
python-control's conventions: matrices in, tuples out (``K, P = dlqr(...)``).
Matrices are lists of rows; array-likes such as numpy arrays are accepted
and converted.  The closed-loop roots are computed only on demand
(:func:`closed_loop_eigenvalues`), never by the gain functions.
"""
from __future__ import annotations

import math
from typing import List, Optional, Tuple

from . import linalg as la
from fmu_runtime.errors import InputError
from .linalg import Matrix

__all__ = ['discretize_cost', 'solve_dare', 'dlqr', 'closed_loop_eigenvalues', 'discretize_process_noise', 'kalman_gain']

# Riccati iteration stops when a step changes the solution by no more than
# this many units of double-precision rounding of its largest entry.
_RICCATI_TOLERANCE = 64 * 2.0 ** -52


_RICCATI_MAX_ITERATIONS = 100_000


def _matrix(value, name: str, rows: Optional[int] = None, cols: Optional[int] = None) -> Matrix:
    """``value`` as a list-of-rows matrix of finite floats, or :class:`InputError`."""
    try:
        matrix = [[float(x) for x in row] for row in value]
    except (TypeError, ValueError) as error:
        raise InputError(f"{name}: must be a matrix (a sequence of rows of real numbers): {error}") from None
    if not matrix or not matrix[0] or any(len(row) != len(matrix[0]) for row in matrix):
        raise InputError(f"{name}: must be a non-empty rectangular matrix")
    if not all(math.isfinite(x) for row in matrix for x in row):
        raise InputError(f"{name}: has a non-finite entry")
    actual = la.shape(matrix)
    if (rows is not None and actual[0] != rows) or (cols is not None and actual[1] != cols):
        expected = (rows if rows is not None else actual[0], cols if cols is not None else actual[1])
        raise InputError(f"{name}: shape {actual[0]}x{actual[1]}, expected {expected[0]}x{expected[1]}")
    return matrix


def _square_matrix(value, name: str) -> Matrix:
    """``value`` as a square matrix of finite floats, or :class:`InputError`."""
    matrix = _matrix(value, name)
    return _matrix(matrix, name, len(matrix), len(matrix))


def _sampled_model(F, G, input_name: str, T):
    """``F`` square and ``G`` with as many rows, as matrices of finite floats, and the positive sample period
    ``T``: (F, G, n, m, T)."""
    F = _square_matrix(F, "F")
    G = _matrix(G, input_name, len(F))
    period = float(T)
    if not (math.isfinite(period) and period > 0.0):
        raise InputError(f"T = {T!r} s: sample period must be positive and finite")
    return F, G, len(F), len(G[0]), period


def discretize_cost(F, G, A, B, T) -> Tuple[Matrix, Matrix, Matrix, Matrix, Matrix]:
    """Discrete equivalent of a continuous plant and quadratic cost (Van Loan).

    The plant ``ẋ = F x + G u`` with ``u`` held constant over each sample
    period ``T`` (zero-order hold) and the cost ``∫ (xᵀ A x + uᵀ B u) dt`` are
    converted exactly into

        x[n+1] = Φ x[n] + Γ u[n],
        J = Σ_n ( x[n]ᵀ Qd x[n] + 2 x[n]ᵀ Nd u[n] + u[n]ᵀ Rd u[n] ).

    With ``Fa = [[F, G], [0, 0]]`` and ``Qa = blkdiag(A, B)`` (the state
    augmented with the held input),

        Φa = e^(Fa T) = [[Φ, Γ], [0, I]],
        W = ∫₀ᵀ e^(Faᵀ t) Qa e^(Fa t) dt = [[Qd, Nd], [Ndᵀ, Rd]],

    both read off one exponential (Van Loan, 1978):

        E = exp([[-Faᵀ, Qa], [0, Fa]] T),   Φa = E₂₂,   W = Φaᵀ E₁₂.

    ``E₁₁ = e^(-Faᵀ T)`` grows like ``e^(T/τ)``: for a fast actuator
    (τ = 0.01 s, T = 0.5 s: e^50) the product ``Φaᵀ E₁₂`` keeps no correct
    digit.  The formula is therefore applied over ``T / 2^s`` and the period
    doubled exactly (:func:`controller_fmu.linalg.exp_and_gramian`).

    The cross term ``Nd`` is kept: the state moves during the period under the
    held input, and dropping it moves the design's roots: for the paper's
    plant the real root z = -0.021 becomes +0.074 without ``Nd`` (and +0.044
    with the naive weights ``Qd = A T``, ``Rd = B T``).

    Parameters
    ----------
    F : (n, n) matrix
        Continuous state matrix.
    G : (n, m) matrix
        Continuous input matrix.
    A : (n, n) matrix
        Continuous state weight (symmetric, positive semidefinite).
    B : (m, m) matrix
        Continuous input weight (symmetric, positive definite).
    T : float
        Sample period, s.

    Returns
    -------
    Phi, Gamma, Qd, Nd, Rd : matrices
        ``(n, n), (n, m), (n, n), (n, m), (m, m)``; ``W`` is symmetrized.

    Raises
    ------
    InputError
        On a shape mismatch, a non-finite entry or a non-positive ``T``.
    """
    F, G, n, m, period = _sampled_model(F, G, "G", T)
    A = _matrix(A, "A", n, n)
    B = _matrix(B, "B", m, m)
    augmented = la.block([[F, G], [la.zeros(m, n), la.zeros(m, m)]])
    augmented_weight = la.block([[A, la.zeros(n, m)], [la.zeros(m, n), B]])
    transition, weight = la.exp_and_gramian(augmented, augmented_weight, period)
    weight = la.symmetric_part(weight)
    return (
        la.submatrix(transition, slice(None, n), slice(None, n)),
        la.submatrix(transition, slice(None, n), slice(n, None)),
        la.submatrix(weight, slice(None, n), slice(None, n)),
        la.submatrix(weight, slice(None, n), slice(n, None)),
        la.submatrix(weight, slice(n, None), slice(n, None)),
    )


def solve_dare(Phi, Gamma, Q, R, N=None) -> Matrix:
    """Solve the discrete algebraic Riccati equation by Riccati iteration.

    Finds ``X`` with

        X = Φᵀ X Φ - (Φᵀ X Γ + N)(R + Γᵀ X Γ)⁻¹(Γᵀ X Φ + Nᵀ) + Q

    as the limit of the iteration ``X₀ = 0``, ``X_{k+1} = right-hand side at
    X_k`` (the cost of the k-step problem), stopped when a step changes ``X``
    by at most 64 rounding units of its largest entry.  For a stabilizable
    ``(Φ, Γ)`` and a detectable cost this is the stabilizing solution (the one
    ``scipy.linalg.solve_discrete_are`` returns); the iteration converges
    linearly, by the squared spectral radius of the closed loop per step.

    The iteration uses only products, sums and a solve with
    ``R + Γᵀ X Γ``, so a row and column of ``X`` that the weight ``Q`` leaves
    exactly zero, on a mode that ``Φᵀ`` maps onto itself, stay *exactly* zero.
    For the Kalman filter (called through duality with ``Φᵀ, Hᵀ``) this means
    a state the process noise cannot reach gets exactly zero covariance and
    exactly zero gain, although the equation has no stabilizing solution then.

    Parameters
    ----------
    Phi : (n, n) matrix
    Gamma : (n, m) matrix
    Q : (n, n) matrix
        Symmetric; the block ``[[Q, N], [Nᵀ, R]]`` positive semidefinite.
    R : (m, m) matrix
        Symmetric positive definite.
    N : (n, m) matrix, optional
        Cross weight; zero when omitted.

    Returns
    -------
    X : (n, n) matrix
        Symmetric solution.

    Raises
    ------
    InputError
        On a shape mismatch or non-finite entry, a singular ``R + Γᵀ X Γ``,
        when the iteration diverges (``(Φ, Γ)`` not stabilizable) or when it
        has not converged in 100 000 steps (a mode on the unit circle that the
        cost sees but the input cannot move).
    """
    Phi = _square_matrix(Phi, "Phi")
    n = len(Phi)
    Gamma = _matrix(Gamma, "Gamma", n)
    m = len(Gamma[0])
    Q = _matrix(Q, "Q", n, n)
    R = _matrix(R, "R", m, m)
    N = la.zeros(n, m) if N is None else _matrix(N, "N", n, m)
    Phi_t, Gamma_t = la.transpose(Phi), la.transpose(Gamma)
    solution = la.zeros(n, n)
    for _ in range(_RICCATI_MAX_ITERATIONS):
        solution_Gamma = la.matmul(solution, Gamma)
        coupling = la.add(la.matmul(la.transpose(solution_Gamma), Phi), la.transpose(N))  # Γᵀ X Φ + Nᵀ
        curvature = la.add(R, la.matmul(Gamma_t, solution_Gamma))  # R + Γᵀ X Γ
        following = la.symmetric_part(la.add(
            la.subtract(la.matmul(la.matmul(Phi_t, solution), Phi),
                        la.matmul(la.transpose(coupling), la.solve(curvature, coupling))),
            Q))
        change = la.max_abs(la.subtract(following, solution))
        solution = following
        if not math.isfinite(change):
            raise InputError("Phi, Gamma, Q: Riccati iteration diverged: (Phi, Gamma) not stabilizable")
        if change <= _RICCATI_TOLERANCE * la.max_abs(solution):
            return solution
    raise InputError(f"Phi, Gamma, Q: Riccati iteration did not converge in {_RICCATI_MAX_ITERATIONS} "
                     "steps: (Phi, Gamma) not stabilizable or the cost not detectable")


def dlqr(Phi, Gamma, Qd, Rd, Nd=None) -> Tuple[Matrix, Matrix]:
    """Discrete linear-quadratic regulator with cross term.

    Minimizes ``Σ_n (xᵀ Qd x + 2 xᵀ Nd u + uᵀ Rd u)`` subject to
    ``x[n+1] = Φ x[n] + Γ u[n]`` with the feedback ``u[n] = -K x[n]``,

        K = (Rd + Γᵀ P Γ)⁻¹ (Γᵀ P Φ + Ndᵀ),

    ``P`` the stabilizing solution of the DARE (:func:`solve_dare`).

    Parameters
    ----------
    Phi : (n, n) matrix
    Gamma : (n, m) matrix
    Qd : (n, n) matrix
    Rd : (m, m) matrix
    Nd : (n, m) matrix, optional
        Cross weight (from :func:`discretize_cost`); zero when omitted.

    Returns
    -------
    K : (m, n) matrix
        State feedback gain.
    P : (n, n) matrix
        Riccati solution.  The closed-loop roots are
        :func:`closed_loop_eigenvalues` ``(Phi, Gamma, K)``, computed only on demand.

    Raises
    ------
    InputError
        As :func:`solve_dare`.
    """
    P = solve_dare(Phi, Gamma, Qd, Rd, Nd)
    Phi, Gamma, Rd = _matrix(Phi, "Phi"), _matrix(Gamma, "Gamma"), _matrix(Rd, "Rd")
    Nd = la.zeros(len(Gamma), len(Gamma[0])) if Nd is None else _matrix(Nd, "Nd")
    P_Gamma = la.matmul(P, Gamma)
    K = la.solve(la.add(Rd, la.matmul(la.transpose(Gamma), P_Gamma)),
                 la.add(la.matmul(la.transpose(P_Gamma), Phi), la.transpose(Nd)))
    return K, P


def closed_loop_eigenvalues(Phi, Gamma, K) -> List[complex]:
    """The eigenvalues of ``Φ - Γ K`` (pure Python, :func:`controller_fmu.linalg.eigenvalues`), in no order.

    Examples
    --------
    >>> closed_loop_eigenvalues([[1.0]], [[1.0]], [[0.5]])
    [(0.5+0j)]
    """
    Phi, Gamma, K = _matrix(Phi, "Phi"), _matrix(Gamma, "Gamma"), _matrix(K, "K")
    return la.eigenvalues(la.subtract(Phi, la.matmul(Gamma, K)))


def discretize_process_noise(F, Gd, Qw, T) -> Tuple[Matrix, Matrix]:
    """Discrete equivalent of continuous white process noise (Van Loan).

    For ``ẋ = F x + Gd w``, ``w`` white with spectral density ``Qw``, the
    sampled state obeys ``x[n+1] = Φ x[n] + w[n]`` with ``Φ = e^(F T)`` and

        Qd = cov(w[n]) = ∫₀ᵀ e^(F t) Gd Qw Gdᵀ e^(Fᵀ t) dt,

    read off one exponential:

        E = exp([[-F, Gd Qw Gdᵀ], [0, Fᵀ]] T),   Φ = E₂₂ᵀ,   Qd = Φ E₁₂,

    evaluated over ``T / 2^s`` and doubled with ``Qd(2h) = Qd(h) + Φ(h) Qd(h)
    Φ(h)ᵀ`` (:func:`controller_fmu.linalg.exp_and_gramian`).

    A state the noise cannot reach through ``F`` gets an exactly zero row and
    column in ``Qd`` (the Taylor-series exponential keeps structural zeros).

    Parameters
    ----------
    F : (n, n) matrix
    Gd : (n, k) matrix
        Disturbance influence matrix.
    Qw : (k, k) matrix
        Spectral density of ``w``.
    T : float
        Sample period, s.

    Returns
    -------
    Phi : (n, n) matrix
    Qd : (n, n) matrix
        Symmetrized.

    Raises
    ------
    InputError
        As :func:`discretize_cost`.
    """
    F, Gd, n, inputs, period = _sampled_model(F, Gd, "Gd", T)
    Qw = _matrix(Qw, "Qw", inputs, inputs)
    continuous_covariance = la.matmul(la.matmul(Gd, Qw), la.transpose(Gd))
    Phi_t, Qd = la.exp_and_gramian(la.transpose(F), continuous_covariance, period)
    Phi, Qd = la.transpose(Phi_t), la.symmetric_part(Qd)
    return Phi, Qd


def kalman_gain(Phi, H, Qd, R) -> Tuple[Matrix, Matrix]:
    """Steady-state Kalman gain of the current estimator.

    For ``x[n+1] = Φ x[n] + w[n]``, ``y[n] = H x[n] + v[n]``,
    ``cov(w) = Qd``, ``cov(v) = R``, the a-priori covariance ``P`` (of the
    prediction ``x̄[n]``, before measurement ``y[n]``) solves the filter DARE

        P = Φ P Φᵀ - Φ P Hᵀ (H P Hᵀ + R)⁻¹ H P Φᵀ + Qd

    (:func:`solve_dare` with ``Φᵀ, Hᵀ`` by duality) and the current-estimator
    gain is

        L = P Hᵀ (H P Hᵀ + R)⁻¹,   x̂[n] = x̄[n] + L (y[n] - H x̄[n]).

    The prediction error then evolves with ``Φ - Φ L H``.  A state with zero
    rows of ``Qd`` that ``Φ`` keeps to itself gets exactly zero gain.

    Parameters
    ----------
    Phi : (n, n) matrix
    H : (p, n) matrix
        Measurement matrix.
    Qd : (n, n) matrix
        Discrete process noise covariance.
    R : (p, p) matrix
        Measurement noise covariance, positive definite.

    Returns
    -------
    L : (n, p) matrix
        Current-estimator gain.
    P : (n, n) matrix
        A-priori steady-state covariance.

    Raises
    ------
    InputError
        As :func:`solve_dare`.
    """
    H = _matrix(H, "H")
    R = _matrix(R, "R", len(H), len(H))
    P = solve_dare(la.transpose(_square_matrix(Phi, "Phi")), la.transpose(H), Qd, R)
    H_P = la.matmul(H, P)
    innovation_covariance = la.add(la.matmul(H_P, la.transpose(H)), R)
    return la.transpose(la.solve(innovation_covariance, H_P)), P
