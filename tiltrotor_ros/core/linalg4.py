"""Small dense linear algebra on 4x4 row-major tuples: deterministic, allocation-light, no NaN.

Gaussian elimination with partial pivoting; the same code path is used by the in-process
engine and the controller node, so both produce bit-identical numbers.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

Matrix4 = Sequence[Sequence[float]]


def solve_det(A: Matrix4, b: Sequence[float]) -> tuple[tuple[float, ...] | None, float]:
    """Solve A x = b. Returns (x, det A); x is None when A is exactly singular."""
    n = len(b)
    M = [[*map(float, A[i]), float(b[i])] for i in range(n)]
    det = 1.0
    for c in range(n):
        piv = max(range(c, n), key=lambda r: abs(M[r][c]))
        if M[piv][c] == 0.0:
            return None, 0.0
        if piv != c:
            M[c], M[piv] = M[piv], M[c]
            det = -det
        pc = M[c][c]
        det *= pc
        rowc = M[c]
        for r in range(c + 1, n):
            f = M[r][c] / pc
            if f != 0.0:
                rowr = M[r]
                for k in range(c, n + 1):
                    rowr[k] -= f * rowc[k]
    x = [0.0] * n
    for r in range(n - 1, -1, -1):
        s = M[r][n]
        for k in range(r + 1, n):
            s -= M[r][k] * x[k]
        x[r] = s / M[r][r]
    return tuple(x), det


def det(A: Matrix4) -> float:
    """Determinant by elimination."""
    return solve_det(A, [0.0] * len(A))[1]


def hadamard_normalized_det(A: Matrix4, d: float) -> float:
    """det A divided by the product of its row norms: in [-1, 1], scale-free; +-1 when the
    rows are orthogonal (Hadamard's inequality)."""
    prod = 1.0
    for row in A:
        prod *= math.sqrt(sum(v * v for v in row))
    return d / prod if prod > 0.0 else 0.0


def damped_solve(A: Matrix4, b: Sequence[float], damping: float) -> tuple[float, ...]:
    """Damped least squares x = A^T (A A^T + damping^2 I)^-1 b (always solvable for damping > 0)."""
    n = len(b)
    AAt = [
        [sum(A[i][k] * A[j][k] for k in range(n)) + (damping * damping if i == j else 0.0)
         for j in range(n)]
        for i in range(n)
    ]  # fmt: skip
    y, _ = solve_det(AAt, b)
    if y is None:  # only if damping == 0 and A is singular
        return (0.0,) * n
    return tuple(sum(A[k][i] * y[k] for k in range(n)) for i in range(n))
