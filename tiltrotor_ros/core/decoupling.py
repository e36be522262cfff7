"""The decoupling matrix of feedback linearization (eq. (9)) and its determinant.

With outputs y = (phi, theta, psi, Z) and input U = Omega-dot (dynamic extension), every output
has relative degree three: y''' = Dbar U + Ma, **[derived]** (notes section 2)::

    Dbar = [ I_B^-1 tau(alpha) ; (1/m) e3^T R F(alpha) ] * 2 diag(|Omega_i|)
    Ma   = [0, 0, 0, (1/m) e3^T R hat(omega_B) F(alpha) w]^T

As in the paper, the attitude rows read Euler-angle derivatives as body rates and take
alpha-dot = 0 (eq. (8)). The attitude enters only through e3^T R = (-s theta, s phi c theta,
c phi c theta), so yaw drops out of det Dbar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from .linalg4 import det as det4
from .model import thrust_matrix, torque_matrix
from .params import VehicleParams


def e3_rot(phi: float, theta: float) -> tuple[float, float, float]:
    """Third row of R(phi, theta, psi) of eq. (2): (-s theta, s phi c theta, c phi c theta)."""
    return (-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta))


def output_matrix(
    alpha: Sequence[float], e3R: Sequence[float], p: VehicleParams
) -> tuple[tuple[float, float, float, float], ...]:
    """A(alpha, R) with Dbar = A * 2 diag(|Omega|): rows I_B^-1 tau(alpha) and e3^T R F(alpha)/m."""
    F = thrust_matrix(alpha, p.kf)
    T = torque_matrix(alpha, p.kf, p.km, p.arm_m)
    ix, iy, iz = p.inertia
    m = p.mass_kg
    r0, r1, r2 = e3R
    zrow = tuple((r0 * F[0][j] + r1 * F[1][j] + r2 * F[2][j]) / m for j in range(4))
    return (
        tuple(v / ix for v in T[0]),
        tuple(v / iy for v in T[1]),
        tuple(v / iz for v in T[2]),
        zrow,
    )  # type: ignore[return-value]


def decoupling_matrix(
    alpha: Sequence[float], e3R: Sequence[float], omega: Sequence[float], p: VehicleParams
) -> tuple[tuple[float, float, float, float], ...]:
    """Dbar of eq. (9) [1/s per rad/s^2 for attitude rows, m/s^3 per rad/s^2 for Z]."""
    A = output_matrix(alpha, e3R, p)
    s = [2.0 * abs(o) for o in omega]
    return tuple(tuple(row[j] * s[j] for j in range(4)) for row in A)  # type: ignore[return-value]


def decoupling_det(alpha: Sequence[float], phi: float, theta: float, p: VehicleParams) -> float:
    """det A(alpha, R) (the rotor-speed-free factor of det Dbar; det Dbar = det A * prod 2|Omega_i|).

    This is the left side of the paper's eq. (15) up to one positive constant; at zero attitude,
    of eq. (11)."""
    return det4(output_matrix(alpha, e3_rot(phi, theta), p))


def eq11(alpha: Sequence[float]) -> float:
    """Left side of the paper's eq. (11), transcribed as printed (zero-attitude condition)."""
    s1, s2, s3, s4 = (math.sin(a) for a in alpha)
    c1, c2, c3, c4 = (math.cos(a) for a in alpha)
    return (
        4.000 * c1 * c2 * c3 * c4
        + 5.592 * (c1 * c2 * c3 * s4 - c1 * c2 * s3 * c4 + c1 * s2 * c3 * c4 - s1 * c2 * c3 * c4)
        + 0.9716 * (c1 * c2 * s3 * s4 + c1 * s2 * s3 * c4 + s1 * c2 * c3 * s4 + s1 * s2 * c3 * c4)
        + 2.000 * (-c1 * s2 * c3 * s4 - s1 * c2 * s3 * c4)
        + 0.1687 * (-c1 * s2 * s3 * s4 + s1 * c2 * s3 * s4 - s1 * s2 * c3 * s4 + s1 * s2 * s3 * c4)
    )
