"""Design of the sampled pointing controller: LQR with integral and Kalman estimator.

Kline-Schoder & Powell, "Precision Attitude Control for Tethered Satellites",
sections "Control Law Development" and "State Estimator".  Everything here is
pure Python (standard library only): :func:`design` runs once, at FMU
initialization, in a host Python that may have no numpy.

The functions follow python-control's conventions: matrices in, tuples out
(``K, P, E = dlqr(...)``).  Matrices are lists of rows; array-likes such as
numpy arrays are accepted and converted.  All quantities are SI (rad, m, s).

Public API
----------
discretize_cost, solve_dare, dlqr, discretize_process_noise, kalman_gain,
ControllerDesign, Gains, design, closed_loop_roots, estimator_roots.
"""
from __future__ import annotations

import math
import numbers
from dataclasses import dataclass, fields
from typing import List, Optional, Sequence, Tuple

from . import linalg as la
from fmu_runtime.errors import InputError, ParameterError
from .linalg import Matrix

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


def _sample_period(value) -> float:
    period = float(value)
    if not (math.isfinite(period) and period > 0.0):
        raise InputError(f"T = {value!r} s: sample period must be positive and finite")
    return period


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
    F = _square_matrix(F, "F")
    n = len(F)
    G = _matrix(G, "G", n)
    m = len(G[0])
    A = _matrix(A, "A", n, n)
    B = _matrix(B, "B", m, m)
    period = _sample_period(T)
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


def dlqr(Phi, Gamma, Qd, Rd, Nd=None) -> Tuple[Matrix, Matrix, List[complex]]:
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
        Riccati solution.
    E : list of complex
        Closed-loop eigenvalues ``eig(Φ - Γ K)``, computed in pure Python
        (:func:`controller_fmu.linalg.eigenvalues`); order unspecified.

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
    return K, P, la.eigenvalues(la.subtract(Phi, la.matmul(Gamma, K)))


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
        On a shape mismatch, a non-finite entry or a non-positive ``T``.
    """
    F = _square_matrix(F, "F")
    n = len(F)
    Gd = _matrix(Gd, "Gd", n)
    Qw = _matrix(Qw, "Qw", len(Gd[0]), len(Gd[0]))
    period = _sample_period(T)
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


_UNITS = {
    "sample_period": "s",
    "tension_over_inertia": "m^-1 s^-2",
    "time_constant": "s",
    "weight_attitude": "rad^-2",
    "weight_rate": "(rad/s)^-2",
    "weight_integral": "(rad s)^-2",
    "weight_attach_point": "m^-2",
    "control_weight": "m^-2",
    "noise_ratio": "(dimensionless)",
    "cm_noise_gain": "m s/rad",
}


@dataclass(frozen=True)
class ControllerDesign:
    """Design parameters of the pointing controller (SI units).

    Defaults are the paper's nominal design; ``sample_period`` is not printed
    in the paper, 0.5 s reproduces its closed-loop roots.

    Attributes
    ----------
    sample_period : float
        ``T``, s.
    tension_over_inertia : float
        ``a = F0 / I``, m⁻¹ s⁻² (tether tension over pitch inertia).
    time_constant : float
        ``τ`` of the attach-point lag ``τ ṙ + r = u``, s; 0 ignores the
        stepper dynamics (``r = u``, paper Table 2).
    weight_attitude, weight_rate, weight_integral, weight_attach_point : float
        Diagonal of the continuous state weight ``A`` on ``q, q̇, e, r``:
        rad⁻², (rad/s)⁻², (rad s)⁻², m⁻².
    control_weight : float
        Continuous input weight ``B`` on the commanded attach point, m⁻².
    noise_ratio : float
        The paper's "R/Q".  It behaves as process over measurement noise (a
        larger value gives a faster estimator): the filter is designed with
        ``Qw = noise_ratio`` and ``R_v = 1``.  At 0.5 the estimator roots are
        the paper's z = 0.88, 0.66 ± 0.25j.
    estimate_cm : bool
        Estimate the mass-center offset; False gives the paper's "oblivious
        filter" (``G_d = [0, 1, 0]ᵀ``, zero gain on the offset).
    cm_noise_gain : float
        Third entry of ``G_d = [0, 1, cm_noise_gain]ᵀ`` when ``estimate_cm``,
        m s/rad (offset drift per unit rate noise); the paper uses 4.
    """

    sample_period: float = 0.5
    tension_over_inertia: float = 1.0 / 15.0
    time_constant: float = 0.2
    weight_attitude: float = 100.0
    weight_rate: float = 1.0
    weight_integral: float = 5.0
    weight_attach_point: float = 1.0
    control_weight: float = 1.0
    noise_ratio: float = 0.5
    estimate_cm: bool = True
    cm_noise_gain: float = 4.0

    def __post_init__(self) -> None:
        self.validate()

    def validate(self) -> None:
        """Check every parameter; raise :class:`ParameterError` on the first bad one.

        Besides finiteness and signs, the checks guarantee that the design
        problems are well posed: ``a > 0`` (a taut tether, and the plant
        controllable), ``weight_integral > 0`` (the integrator's mode at
        z = 1 must appear in the cost, otherwise no stabilizing LQR exists),
        a positive continuous input weight (``control_weight`` when τ > 0,
        ``control_weight + weight_attach_point`` when τ = 0 because then
        ``r = u``), ``noise_ratio > 0`` and a nonzero ``cm_noise_gain`` when
        the offset is estimated (with zero, no noise reaches it and it would
        not be estimated).
        """
        for field in fields(self):
            if field.name == "estimate_cm":
                continue
            value = getattr(self, field.name)
            if isinstance(value, bool) or not isinstance(value, numbers.Real) or not math.isfinite(value):
                self._fail(field.name, "must be a finite real number")
        if not isinstance(self.estimate_cm, bool):
            raise ParameterError(f"estimate_cm = {self.estimate_cm!r}: must be a bool (True or False)")
        if self.sample_period <= 0:
            self._fail("sample_period", "must be positive")
        if self.tension_over_inertia <= 0:
            self._fail("tension_over_inertia", "must be positive (the tether pulls: F0 > 0)")
        if self.time_constant < 0:
            self._fail("time_constant", "must be non-negative (0 ignores the stepper dynamics)")
        for name in ("weight_attitude", "weight_rate", "weight_attach_point", "control_weight"):
            if getattr(self, name) < 0:
                self._fail(name, "must be non-negative")
        if self.weight_integral <= 0:
            self._fail("weight_integral", "must be positive: the integrator mode must be in the cost "
                                          "for a stabilizing LQR to exist")
        if self.time_constant > 0 and self.control_weight <= 0:
            self._fail("control_weight", "must be positive when time_constant > 0")
        if self.time_constant == 0 and self.control_weight + self.weight_attach_point <= 0:
            self._fail("control_weight", "must be positive when time_constant = 0 and weight_attach_point = 0 "
                                         "(the input weight is control_weight + weight_attach_point)")
        if self.noise_ratio <= 0:
            self._fail("noise_ratio", "must be positive")
        if self.estimate_cm and self.cm_noise_gain == 0:
            self._fail("cm_noise_gain", "must be nonzero when estimate_cm is True "
                                        "(with 0 no noise reaches the offset and it is not estimated)")

    def _fail(self, name: str, reason: str) -> None:
        raise ParameterError(f"{name} = {getattr(self, name)!r} {_UNITS[name]}: {reason}")


@dataclass(frozen=True)
class Gains:
    """What the runtime controller needs, from :func:`design`.

    Attributes
    ----------
    K : tuple of 4 floats
        Feedback gains on ``[q, q̇, e, r]``, units m/rad, m s/rad, m/(rad s), 1;
        ``u = -K·x``.  ``K[3] = 0`` when ``time_constant = 0``.
    L : tuple of 3 floats
        Current-estimator gains on ``[q, q̇, d]`` per radian of innovation:
        1, 1/s, m/rad.  ``L[2] = 0`` when ``estimate_cm`` is False.
    prediction_transition : 3x3 tuple
        ``Φ_ee``: the estimate's own contribution to the next prediction.
    prediction_attach_point : tuple of 3 floats
        ``φ_er``: contribution of the attach point at the previous sample
        (zero when ``time_constant = 0``).
    prediction_command : tuple of 3 floats
        ``γ_e``: contribution of the previous command.
    """

    K: Tuple[float, float, float, float]
    L: Tuple[float, float, float]
    prediction_transition: Tuple[Tuple[float, float, float], ...]
    prediction_attach_point: Tuple[float, float, float]
    prediction_command: Tuple[float, float, float]


def _regulator(params: ControllerDesign) -> Tuple[List[float], List[complex]]:
    """Feedback gains on ``[q, q̇, e, r]`` and the closed-loop roots of the design model."""
    a, tau = params.tension_over_inertia, params.time_constant
    if tau > 0:
        F = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, a], [1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, -1.0 / tau]]
        G = la.column([0.0, 0.0, 0.0, 1.0 / tau])
        A = la.diagonal([params.weight_attitude, params.weight_rate, params.weight_integral,
                         params.weight_attach_point])
        B = [[params.control_weight]]
    else:
        # τ = 0: the attach point follows the command at once, r = u.  The
        # state shrinks to [q, q̇, e], u drives q̈ = a u, and the attach-point
        # weight A44 r² becomes an input weight: B_eff = B + A44.
        F = [[0.0, 1.0, 0.0], [0.0, 0.0, 0.0], [1.0, 0.0, 0.0]]
        G = la.column([0.0, a, 0.0])
        A = la.diagonal([params.weight_attitude, params.weight_rate, params.weight_integral])
        B = [[params.control_weight + params.weight_attach_point]]
    Phi, Gamma, Qd, Nd, Rd = discretize_cost(F, G, A, B, params.sample_period)
    K, _, roots = dlqr(Phi, Gamma, Qd, Rd, Nd)
    gains = list(K[0])
    return (gains if tau > 0 else gains + [0.0]), roots


def _estimator(params: ControllerDesign) -> Tuple[Matrix, List[float]]:
    """``Φ_e`` and the current-estimator gain ``L`` of the model of paper Eq. (7)."""
    a = params.tension_over_inertia
    F_e = [[0.0, 1.0, 0.0], [0.0, 0.0, -a], [0.0, 0.0, 0.0]]
    G_d = la.column([0.0, 1.0, params.cm_noise_gain if params.estimate_cm else 0.0])
    Phi_e, Qd = discretize_process_noise(F_e, G_d, [[params.noise_ratio]], params.sample_period)
    L, _ = kalman_gain(Phi_e, [[1.0, 0.0, 0.0]], Qd, [[1.0]])
    return Phi_e, [row[0] for row in L]


def _prediction(params: ControllerDesign) -> Tuple[Matrix, List[float], List[float]]:
    """``Φ_ee, φ_er, γ_e`` of the time update, by zero-order hold over one period.

    τ > 0: ``z = [q, q̇, d, r]`` with ``q̈ = a (r - d)``, ``ḋ = 0``,
    ``τ ṙ = u - r``, from ``r`` at the previous sample under the held command.
    τ = 0: ``[q, q̇, d]`` with ``r = u`` held, input column ``[0, a, 0]``.
    """
    a, tau = params.tension_over_inertia, params.time_constant
    if tau > 0:
        F_z = [[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, -a, a], [0.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, -1.0 / tau]]
        G_z = la.column([0.0, 0.0, 0.0, 1.0 / tau])
    else:
        F_z = [[0.0, 1.0, 0.0], [0.0, 0.0, -a], [0.0, 0.0, 0.0]]
        G_z = la.column([0.0, a, 0.0])
    size = len(F_z)
    hold = la.expm(la.scale(params.sample_period, la.block([[F_z, G_z], [la.zeros(1, size), la.zeros(1, 1)]])))
    transition = la.submatrix(hold, slice(None, 3), slice(None, 3))
    command = [hold[i][size] for i in range(3)]
    attach_point = [hold[i][3] for i in range(3)] if tau > 0 else [0.0, 0.0, 0.0]
    return transition, attach_point, command


def design(params: ControllerDesign) -> Gains:
    """Compute the controller and estimator gains and the time-update matrices.

    Regulator (paper Eqs. 1-4): ``x = [q, q̇, e, r]``,

        F = [[0, 1, 0, 0], [0, 0, 0, a], [1, 0, 0, 0], [0, 0, 0, -1/τ]],
        G = [0, 0, 0, 1/τ]ᵀ,

    cost ``∫ xᵀ A x + B u² dt``, ``A = diag(weights)``, discretized with the
    cross term (:func:`discretize_cost`) and solved by :func:`dlqr`.  For
    τ = 0 see :class:`ControllerDesign` (``x = [q, q̇, e]``, ``B + A44``,
    ``K[3] = 0``).

    Estimator (paper Eq. 7): ``x_e = [q, q̇, d]`` with ``d = -c`` (``c`` the
    mass-center offset of Eq. 6),

        F_e = [[0, 1, 0], [0, 0, -a], [0, 0, 0]],   H = [1, 0, 0],
        G_d = [0, 1, g]ᵀ,  g = cm_noise_gain (estimate_cm) or 0,

    ``Qw = noise_ratio``, ``R_v = 1``; :func:`discretize_process_noise` then
    :func:`kalman_gain`.

    Parameters
    ----------
    params : ControllerDesign

    Returns
    -------
    Gains
    """
    K, _ = _regulator(params)
    _, L = _estimator(params)
    transition, attach_point, command = _prediction(params)
    return Gains(
        K=tuple(K),
        L=tuple(L),
        prediction_transition=tuple(tuple(row) for row in transition),
        prediction_attach_point=tuple(attach_point),
        prediction_command=tuple(command),
    )


def closed_loop_roots(params: ControllerDesign) -> List[complex]:
    """Roots ``eig(Φ - Γ K)`` of the regulator design model (4, or 3 when τ = 0).

    Sorted by real part, then imaginary part.  For the nominal design:
    z ≈ -0.0213, 0.7649 ± 0.1955j, 0.8947 (paper: -0.02, 0.76 ± 0.2j, 0.89).
    """
    _, roots = _regulator(params)
    return _sorted_roots(roots)


def estimator_roots(params: ControllerDesign) -> List[complex]:
    """Roots ``eig(Φ_e - Φ_e L H)`` of the prediction error, sorted as :func:`closed_loop_roots`.

    For the nominal design: z ≈ 0.6610 ± 0.2489j, 0.8755 (paper: 0.88,
    0.66 ± 0.25j).  With ``estimate_cm`` False one root is exactly at 1
    (the unestimated offset).
    """
    Phi_e, L = _estimator(params)
    Phi_e_L = la.matmul(Phi_e, la.column(L))
    return _sorted_roots(la.eigenvalues(la.subtract(Phi_e, la.matmul(Phi_e_L, [[1.0, 0.0, 0.0]]))))


def _sorted_roots(roots: Sequence[complex]) -> List[complex]:
    return sorted(roots, key=lambda z: (z.real, z.imag))
