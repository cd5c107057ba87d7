"""Small dense matrix algebra in pure Python, for the controller design.

Matrices are lists of rows (``list[list[float]]``); a column vector is an
``n x 1`` matrix.  Only what :mod:`controller_fmu.design` needs is here: the
design runs once at FMU initialization in a host Python that may have no
numpy, on matrices of at most 10 x 10.

The matrix exponential is a Taylor series with scaling and squaring.  It uses
only products and sums, so an entry that is structurally zero (no path between
the two indices in the sparsity graph of the argument) comes out *exactly*
zero.  The design relies on that: a state the process noise cannot reach gets
an exactly zero row in the discrete noise covariance, and the Kalman gain on it
is exactly zero (the paper's "oblivious filter").

Every sum is :func:`dot` or :func:`total`, a plain left fold: the built-in
``sum`` of floats is compensated from CPython 3.12 on and a left fold before,
so a design through ``sum`` would give other gains, in the last bits, under
another interpreter.
"""
from __future__ import annotations

import cmath
import math
from typing import List, Sequence

from fmu_runtime.errors import InputError

__all__ = ["Matrix", "total", "dot", "zeros", "identity", "column", "diagonal", "shape", "transpose", "matmul", "add",
           "subtract", "scale", "symmetric_part", "max_abs", "norm_1", "block", "submatrix", "solve", "expm",
           "exp_and_gramian", "eigenvalues"]

Matrix = List[List[float]]

_EPSILON = 2.0 ** -52
# The Taylor series is summed for arguments of 1-norm at most this, after
# scaling by a power of two; the series then converges to double precision
# within about 20 terms.
_TAYLOR_NORM_LIMIT = 0.5
_TAYLOR_MAX_TERMS = 40


def total(values) -> float:
    """``((0.0 + v_1) + v_2) + …``, left to right: the bits of CPython 3.9–3.11's ``sum``, on every CPython."""
    result = 0.0
    for value in values:
        result += value
    return result


def dot(xs, ys) -> float:
    """``Σ x_i y_i`` as :func:`total` sums it: left to right from 0.0, the same bits on every CPython."""
    result = 0.0
    for x, y in zip(xs, ys):
        result += x * y
    return result


def zeros(rows: int, cols: int) -> Matrix:
    """The ``rows x cols`` zero matrix."""
    return [[0.0] * cols for _ in range(rows)]


def identity(n: int) -> Matrix:
    """The ``n x n`` identity matrix."""
    return [[1.0 if i == j else 0.0 for j in range(n)] for i in range(n)]


def column(values: Sequence[float]) -> Matrix:
    """The column vector (``n x 1`` matrix) holding ``values``."""
    return [[float(v)] for v in values]


def diagonal(values: Sequence[float]) -> Matrix:
    """The square matrix with ``values`` on its diagonal."""
    n = len(values)
    return [[float(values[i]) if i == j else 0.0 for j in range(n)] for i in range(n)]


def shape(a: Matrix) -> tuple:
    """``(rows, cols)`` of a matrix."""
    return len(a), len(a[0]) if a else 0


def transpose(a: Matrix) -> Matrix:
    """``aᵀ``."""
    return [list(row) for row in zip(*a)]


def matmul(a: Matrix, b: Matrix) -> Matrix:
    """The product ``a b``."""
    b_columns = list(zip(*b))
    return [[dot(row, col) for col in b_columns] for row in a]


def add(a: Matrix, b: Matrix) -> Matrix:
    """``a + b``."""
    return [[x + y for x, y in zip(row_a, row_b)] for row_a, row_b in zip(a, b)]


def subtract(a: Matrix, b: Matrix) -> Matrix:
    """``a - b``."""
    return [[x - y for x, y in zip(row_a, row_b)] for row_a, row_b in zip(a, b)]


def scale(factor: float, a: Matrix) -> Matrix:
    """``factor * a``."""
    return [[factor * x for x in row] for row in a]


def symmetric_part(a: Matrix) -> Matrix:
    """``(a + aᵀ) / 2``: removes the rounding asymmetry of a computed symmetric matrix."""
    n = len(a)
    return [[0.5 * (a[i][j] + a[j][i]) for j in range(n)] for i in range(n)]


def max_abs(a: Matrix) -> float:
    """The largest absolute entry of ``a``."""
    return max(abs(x) for row in a for x in row)


def norm_1(a: Matrix) -> float:
    """The 1-norm (largest absolute column sum) of ``a``."""
    return max(total(abs(x) for x in col) for col in zip(*a))


def block(blocks: Sequence[Sequence[Matrix]]) -> Matrix:
    """Assemble a matrix from a grid of blocks, like ``numpy.block``.

    The blocks of one block row must have equal row counts and the blocks of
    one block column equal column counts.
    """
    assembled: Matrix = []
    for block_row in blocks:
        for i in range(len(block_row[0])):
            assembled.append([x for piece in block_row for x in piece[i]])
    return assembled


def submatrix(a: Matrix, rows: slice, cols: slice) -> Matrix:
    """``a[rows, cols]`` for two slices."""
    return [list(row[cols]) for row in a[rows]]


def solve(a: Matrix, b: Matrix) -> Matrix:
    """Solve ``a x = b`` by Gaussian elimination with partial pivoting.

    Raises
    ------
    InputError
        If ``a`` is singular (a pivot is exactly zero).
    """
    n = len(a)
    lu = [list(map(float, row)) for row in a]
    x = [list(map(float, row)) for row in b]
    for k in range(n):
        pivot_row = max(range(k, n), key=lambda i: abs(lu[i][k]))
        if lu[pivot_row][k] == 0.0:
            raise InputError(f"a: coefficient matrix is singular (no pivot in column {k})")
        lu[k], lu[pivot_row] = lu[pivot_row], lu[k]
        x[k], x[pivot_row] = x[pivot_row], x[k]
        pivot = lu[k][k]
        for i in range(k + 1, n):
            factor = lu[i][k] / pivot
            if factor != 0.0:
                lu[i] = [u - factor * v for u, v in zip(lu[i], lu[k])]
                x[i] = [u - factor * v for u, v in zip(x[i], x[k])]
    for k in range(n - 1, -1, -1):
        row = lu[k]
        for j in range(len(x[k])):
            x[k][j] = (x[k][j] - dot(row[k + 1:n], (x[i][j] for i in range(k + 1, n)))) / row[k]
    return x


def expm(a: Matrix) -> Matrix:
    """The matrix exponential ``e^a`` by a Taylor series with scaling and squaring.

    With ``s`` the smallest integer such that ``‖a‖₁ / 2^s ≤ 1/2``,

        e^a = (Σ_k (a / 2^s)^k / k!)^(2^s),

    the series being summed until a term no longer changes the sum.  The
    truncation error of the series is below 2⁻⁵³ relative; the squarings
    amplify rounding no more than those of a Padé approximant would.
    Structurally zero entries of ``e^a`` come out exactly zero (see the
    module docstring).
    """
    squarings = _squarings_needed(norm_1(a))
    result = _taylor_exp(scale(2.0 ** -squarings, a))
    for _ in range(squarings):
        result = matmul(result, result)
    return result


def exp_and_gramian(f: Matrix, q: Matrix, t: float) -> tuple:
    """``e^(f t)`` and ``W = ∫₀ᵗ e^(fᵀ s) q e^(f s) ds`` for ``t > 0``, also for stiff ``f``.

    Van Loan's formula reads both off one exponential,

        E = exp([[-fᵀ, q], [0, f]] h),   e^(f h) = E₂₂,   W(h) = E₂₂ᵀ E₁₂,

    but ``E₁₁ = e^(-fᵀ h)`` grows like ``e^(h/τ)`` for a fast stable mode of
    time constant ``τ``, and for ``h ≫ τ`` the product ``E₂₂ᵀ E₁₂`` loses
    all digits to cancellation (at ``h/τ = 50`` nothing is left).  So the
    formula is applied at the step ``h = t / 2^s`` that brings the 1-norm of
    the block matrix to at most 1/2 (the growth is then at most ``e^(1/2)``),
    and the step is doubled exactly ``s`` times with

        e^(f 2h) = e^(f h)²,   W(2h) = W(h) + e^(fᵀ h) W(h) e^(f h),

    which adds positive semidefinite terms and cancels nothing.  Only
    products and sums are used, so structural zeros stay exact.

    Returns
    -------
    (e^(f t), W) : tuple of two matrices
    """
    n = len(f)
    van_loan = block([[scale(-1.0, transpose(f)), q], [zeros(n, n), f]])
    doublings = _squarings_needed(t * norm_1(van_loan))
    exponential = _taylor_exp(scale(t * 2.0 ** -doublings, van_loan))
    transition = submatrix(exponential, slice(n, None), slice(n, None))
    gramian = matmul(transpose(transition), submatrix(exponential, slice(None, n), slice(n, None)))
    for _ in range(doublings):
        gramian = add(gramian, matmul(matmul(transpose(transition), gramian), transition))
        transition = matmul(transition, transition)
    return transition, gramian


def _squarings_needed(norm: float) -> int:
    """The smallest ``s ≥ 0`` with ``norm / 2^s ≤ 1/2``."""
    return max(0, math.ceil(math.log2(norm / _TAYLOR_NORM_LIMIT))) if norm > 0.0 else 0


def _taylor_exp(a: Matrix) -> Matrix:
    """``Σ_k a^k / k!`` until a term no longer changes the sum (for ``‖a‖₁ ≤ 1/2``)."""
    result = identity(len(a))
    term = identity(len(a))
    for k in range(1, _TAYLOR_MAX_TERMS + 1):
        term = scale(1.0 / k, matmul(term, a))
        result = add(result, term)
        if max_abs(term) <= _EPSILON * max_abs(result):
            break
    return result


def eigenvalues(a: Matrix) -> List[complex]:
    """All eigenvalues of a real square matrix, as complex numbers.

    Householder reduction to upper Hessenberg form, then the complex
    single-shift QR algorithm with Wilkinson shifts and deflation.  The order
    of the returned values is unspecified; a complex-conjugate pair is returned
    as two values conjugate to rounding.

    Raises
    ------
    InputError
        If the QR iteration does not converge (it converges in a few steps per
        eigenvalue for the matrices of this design).
    """
    h = [[complex(x) for x in row] for row in _hessenberg(a)]
    found: List[complex] = []
    high = len(h) - 1
    steps_on_this_eigenvalue = 0
    while high >= 0:
        low = high
        while low > 0 and abs(h[low][low - 1]) > _EPSILON * (abs(h[low][low]) + abs(h[low - 1][low - 1])):
            low -= 1
        if low == high:
            found.append(h[high][high])
            high -= 1
            steps_on_this_eigenvalue = 0
            continue
        steps_on_this_eigenvalue += 1
        if steps_on_this_eigenvalue > 60:
            raise InputError("a: QR eigenvalue iteration did not converge in 60 steps")
        if steps_on_this_eigenvalue % 10 == 0:
            # Exceptional shift, breaks the rare cycles of the Wilkinson shift.
            shift = h[high][high] + 0.75 * abs(h[high][high - 1])
        else:
            shift = _wilkinson_shift(h[high - 1][high - 1], h[high - 1][high], h[high][high - 1], h[high][high])
        _shifted_qr_step(h, low, high, shift)
    return found


def _hessenberg(a: Matrix) -> Matrix:
    """An upper Hessenberg matrix similar to ``a`` (Householder reflections)."""
    n = len(a)
    h = [list(map(float, row)) for row in a]
    for k in range(n - 2):
        x = [h[i][k] for i in range(k + 1, n)]
        length = math.sqrt(dot(x, x))
        if length == 0.0:
            continue
        v = list(x)
        v[0] += math.copysign(length, x[0])
        v_norm_squared = dot(v, v)
        # h <- (I - 2 v vᵀ / vᵀv) h (I - 2 v vᵀ / vᵀv) on rows/columns k+1..n-1.
        for j in range(n):
            projection = 2.0 * dot(v, (h[k + 1 + i][j] for i in range(len(v)))) / v_norm_squared
            for i in range(len(v)):
                h[k + 1 + i][j] -= projection * v[i]
        for row in h:
            projection = 2.0 * dot(v, row[k + 1:k + 1 + len(v)]) / v_norm_squared
            for i in range(len(v)):
                row[k + 1 + i] -= projection * v[i]
        for i in range(k + 2, n):
            h[i][k] = 0.0
    return h


def _hypot(x: float, y: float) -> float:
    """``sqrt(x² + y²)`` for ``x, y >= 0``, scaled by the larger against overflow; IEEE operations only, since
    ``math.hypot`` changed its algorithm in CPython 3.10."""
    larger, smaller = (x, y) if x >= y else (y, x)
    if larger == 0.0:
        return 0.0
    ratio = smaller / larger
    return larger * math.sqrt(1.0 + ratio * ratio)


def _wilkinson_shift(a: complex, b: complex, c: complex, d: complex) -> complex:
    """The eigenvalue of ``[[a, b], [c, d]]`` closer to ``d``."""
    half_trace = 0.5 * (a + d)
    root = cmath.sqrt(0.25 * (a - d) ** 2 + b * c)
    first, second = half_trace + root, half_trace - root
    return first if abs(first - d) <= abs(second - d) else second


def _shifted_qr_step(h: List[List[complex]], low: int, high: int, shift: complex) -> None:
    """One QR step ``H - μI = QR, H <- RQ + μI`` on the window ``h[low:high+1, low:high+1]``.

    The window is an unreduced Hessenberg block; the entries outside it do not
    affect its eigenvalues and are left alone.
    """
    for i in range(low, high + 1):
        h[i][i] -= shift
    rotations = []
    for i in range(low, high):
        x, y = h[i][i], h[i + 1][i]
        radius = _hypot(abs(x), abs(y))
        c, s = (x / radius, y / radius) if radius > 0.0 else (1.0, 0.0)
        for j in range(i, high + 1):
            upper, lower = h[i][j], h[i + 1][j]
            h[i][j] = c.conjugate() * upper + s.conjugate() * lower
            h[i + 1][j] = c * lower - s * upper
        rotations.append((c, s))
    for i, (c, s) in zip(range(low, high), rotations):
        for j in range(low, i + 2):
            left, right = h[j][i], h[j][i + 1]
            h[j][i] = c * left + s * right
            h[j][i + 1] = c.conjugate() * right - s.conjugate() * left
    for i in range(low, high + 1):
        h[i][i] += shift
