"""The decoupling matrix of feedback linearization (eq. (9)) and its determinant.

With outputs y = (phi, theta, psi, Z) and input U = Omega-dot (dynamic extension), every output
has relative degree three: y''' = Dbar U + Ma, **[derived]** (notes section 2)::

    Dbar = [ I_B^-1 tau(alpha) ; (1/m) e3^T R F(alpha) ] * 2 diag(|Omega_i|)
    Ma   = [0, 0, 0, (1/m) e3^T R hat(omega_B) F(alpha) w]^T

As in the paper, the attitude rows read Euler-angle derivatives as body rates and take
alpha-dot = 0 (eq. (8)); the controller adds the alpha-dot terms to Ma as an option. The
attitude enters only through e3^T R = (-s theta, s phi c theta, c phi c theta), so yaw drops
out of det Dbar.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .jit import kernel
from .linalg4 import solve_into
from .model import sin_cos, thrust_matrix, torque_matrix
from .params import VehicleParams


@kernel
def output_matrix_into(s, c, e3R, p, A):
    """A(alpha, R) into ``A`` [4, 4], with Dbar = A * 2 diag(|Omega|): rows I_B^-1 tau(alpha)
    and e3^T R F(alpha) / m (``s``, ``c``: sines and cosines of the tilts)."""
    F = thrust_matrix(s, c, p.kf)
    T = torque_matrix(s, c, p.kf, p.km, p.arm_m)
    ix, iy, iz = p.inertia
    m = p.mass_kg
    for j in range(4):
        A[0, j] = T[0][j] / ix
        A[1, j] = T[1][j] / iy
        A[2, j] = T[2][j] / iz
        A[3, j] = (e3R[0] * F[0][j] + e3R[1] * F[1][j] + e3R[2] * F[2][j]) / m


@kernel
def decoupling_into(s, c, e3R, omega, p, D):
    """Dbar of eq. (9) into ``D`` [1/s per rad/s^2 for attitude rows, m/s^3 per rad/s^2 for Z]."""
    output_matrix_into(s, c, e3R, p, D)
    for i in range(4):
        for j in range(4):
            D[i, j] = D[i, j] * (2.0 * abs(omega[j]))


@kernel
def zero_tilt_det(p):
    """det A(0, I): the rotor-speed-free factor of det Dbar at zero tilt and level attitude."""
    A = np.empty((4, 4))
    output_matrix_into((0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0), (0.0, 0.0, 1.0), p, A)
    return solve_into(A, np.zeros(4), np.empty(4))[1]


@kernel
def det_relative(det, omega, p):
    """det Dbar relative to det Dbar at zero tilt and level attitude for the same rotor speeds,
    i.e. det A(alpha, R) / det A(0, I): 1 at alpha = 0, level; 0 when singular, whichever row
    vanishes (a row normalization would miss a row that shrinks to zero while staying orthogonal
    to the others: the yaw row at tilts (A, -A, A, -A), tan A = K_m / (L K_f)); cos(phi) cos(theta)
    at alpha = 0 and another attitude; it may exceed 1. At level attitude it is the gait
    analysis' measure (``gaits.singularity``), so both call the same instants singular."""
    scale = zero_tilt_det(p)
    for j in range(4):
        scale *= 2.0 * abs(omega[j])
    return det / scale if scale != 0.0 else 0.0


# -- typed adapters ------------------------------------------------------------------------


def e3_rot(phi: float, theta: float) -> tuple[float, float, float]:
    """Third row of R(phi, theta, psi) of eq. (2): (-s theta, s phi c theta, c phi c theta)."""
    return (-math.sin(theta), math.sin(phi) * math.cos(theta), math.cos(phi) * math.cos(theta))


def output_matrix(alpha: Sequence[float], e3R: Sequence[float], p: VehicleParams) -> np.ndarray:
    """A(alpha, R) [4, 4] (see ``output_matrix_into``)."""
    A = np.empty((4, 4))
    s, c = sin_cos(*(float(a) for a in alpha))
    output_matrix_into(s, c, tuple(float(v) for v in e3R), p.kernel, A)
    return A


def decoupling_matrix(
    alpha: Sequence[float], e3R: Sequence[float], omega: Sequence[float], p: VehicleParams
) -> np.ndarray:
    """Dbar of eq. (9) [4, 4] at tilts ``alpha``, attitude row ``e3R`` and rotor speeds ``omega``."""
    D = np.empty((4, 4))
    s, c = sin_cos(*(float(a) for a in alpha))
    decoupling_into(s, c, tuple(float(v) for v in e3R), np.array(omega, dtype=float), p.kernel, D)
    return D


def decoupling_det(alpha: Sequence[float], phi: float, theta: float, p: VehicleParams) -> float:
    """det A(alpha, R) (the rotor-speed-free factor of det Dbar; det Dbar = det A * prod 2|Omega_i|).

    This is the left side of the paper's eq. (15) up to one positive constant; at zero attitude,
    of eq. (11)."""
    return solve_into(output_matrix(alpha, e3_rot(phi, theta), p), np.zeros(4), np.empty(4))[1]


def eq11(alpha: Sequence[float]) -> float:
    """Left side of the paper's eq. (11), transcribed as printed (zero-attitude condition); the
    tests hold it against ``decoupling_det`` (same zero set, one positive factor)."""
    s1, s2, s3, s4 = (math.sin(a) for a in alpha)
    c1, c2, c3, c4 = (math.cos(a) for a in alpha)
    return (
        4.000 * c1 * c2 * c3 * c4
        + 5.592 * (c1 * c2 * c3 * s4 - c1 * c2 * s3 * c4 + c1 * s2 * c3 * c4 - s1 * c2 * c3 * c4)
        + 0.9716 * (c1 * c2 * s3 * s4 + c1 * s2 * s3 * c4 + s1 * c2 * c3 * s4 + s1 * s2 * c3 * c4)
        + 2.000 * (-c1 * s2 * c3 * s4 - s1 * c2 * s3 * c4)
        + 0.1687 * (-c1 * s2 * s3 * s4 + s1 * c2 * s3 * s4 - s1 * s2 * c3 * s4 + s1 * s2 * s3 * c4)
    )
