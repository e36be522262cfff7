"""Small dense linear algebra (n = 4 in practice) as kernels: deterministic, no NaN of its own.

Gaussian elimination with partial pivoting (the first largest pivot). The engine, the
controller node and the analysis all run these same kernels, so they agree bit for bit.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .jit import kernel


@kernel
def solve_into(A, b, out):
    """Solve A x = b into ``out``; returns (ok, det A). ok is False (and det 0) when A is
    exactly singular; ``out`` is then untouched."""
    n = b.shape[0]
    M = np.empty((n, n + 1))
    for i in range(n):
        for j in range(n):
            M[i, j] = A[i, j]
        M[i, n] = b[i]
    det = 1.0
    for c in range(n):
        piv = c
        for r in range(c + 1, n):
            if abs(M[r, c]) > abs(M[piv, c]):
                piv = r
        if M[piv, c] == 0.0:
            return False, 0.0
        if piv != c:
            for k in range(n + 1):
                tmp = M[c, k]
                M[c, k] = M[piv, k]
                M[piv, k] = tmp
            det = -det
        pc = M[c, c]
        det *= pc
        for r in range(c + 1, n):
            f = M[r, c] / pc
            if f != 0.0:
                for k in range(c, n + 1):
                    M[r, k] -= f * M[c, k]
    for r in range(n - 1, -1, -1):
        s = M[r, n]
        for k in range(r + 1, n):
            s -= M[r, k] * out[k]
        out[r] = s / M[r, r]
    return True, det


@kernel
def hadamard_normalized(A, d):
    """det A divided by the product of its row norms: in [-1, 1], scale-free; +-1 when the
    rows are orthogonal (Hadamard's inequality); 0 for a zero row."""
    prod = 1.0
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * A[i, j]
        prod *= math.sqrt(acc)
    return d / prod if prod > 0.0 else 0.0


@kernel
def damped_solve_into(A, b, damping, out):
    """Damped least squares x = A^T (A A^T + damping^2 I)^-1 b into ``out`` (always solvable
    for damping > 0; zeros if A A^T is exactly singular)."""
    n = b.shape[0]
    AAt = np.empty((n, n))
    for i in range(n):
        for j in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * A[j, k]
            AAt[i, j] = acc + (damping * damping if i == j else 0.0)
    y = np.empty(n)
    ok, _ = solve_into(AAt, b, y)
    for i in range(n):
        acc = 0.0
        if ok:
            for k in range(n):
                acc += A[k, i] * y[k]
        out[i] = acc


# -- typed adapters ------------------------------------------------------------------------


def _matrix(A: Sequence[Sequence[float]]) -> np.ndarray:
    return np.array([[float(v) for v in row] for row in A], dtype=float)


def solve_det(
    A: Sequence[Sequence[float]], b: Sequence[float]
) -> tuple[tuple[float, ...] | None, float]:
    """Solve A x = b. Returns (x, det A); x is None when A is exactly singular."""
    out = np.empty(len(b))
    ok, d = solve_into(_matrix(A), np.array(b, dtype=float), out)
    return (tuple(out.tolist()) if ok else None), d


def det(A: Sequence[Sequence[float]]) -> float:
    """Determinant by elimination."""
    return solve_det(A, [0.0] * len(A))[1]


def hadamard_normalized_det(A: Sequence[Sequence[float]], d: float) -> float:
    return hadamard_normalized(_matrix(A), float(d))


def damped_solve(
    A: Sequence[Sequence[float]], b: Sequence[float], damping: float
) -> tuple[float, ...]:
    out = np.empty(len(b))
    damped_solve_into(_matrix(A), np.array(b, dtype=float), float(damping), out)
    return tuple(out.tolist())
