"""The tilt-rotor model, eqs. (1)-(6) of the paper, as a pure function f(t, x, u, params).

Thrust directions in the FLU body frame (unit vectors, each times K_f omega_i^2), derived from
eq. (3) with the spin signs omega_1,3 < 0, omega_2,4 > 0:
rotor 1 (+x arm) [0, -sin a1, cos a1], rotor 2 (+y) [sin a2, 0, cos a2],
rotor 3 (-x) [0, sin a3, cos a3], rotor 4 (-y) [-sin a4, 0, cos a4].
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .params import VehicleParams
from .state import STATE_SIZE, quat_to_rot

Matrix34 = tuple[tuple[float, float, float, float], ...]


def thrust_matrix_sc(s: Sequence[float], c: Sequence[float], kf: float) -> Matrix34:
    """F of eq. (3) written in s_i = sin(alpha_i), c_i = cos(alpha_i). Every entry is linear in
    (s_i, c_i) of its own column, so passing (cos a * a_dot, -sin a * a_dot) gives dF/dt."""
    s1, s2, s3, s4 = s
    c1, c2, c3, c4 = c
    return (
        (0.0, kf * s2, 0.0, -kf * s4),
        (kf * s1, 0.0, -kf * s3, 0.0),
        (-kf * c1, kf * c2, -kf * c3, kf * c4),
    )


def torque_matrix_sc(
    s: Sequence[float], c: Sequence[float], kf: float, km: float, arm: float
) -> Matrix34:
    """tau of eq. (5) in (s_i, c_i); linear in them like ``thrust_matrix_sc``."""
    s1, s2, s3, s4 = s
    c1, c2, c3, c4 = c
    lk = arm * kf
    return (
        (0.0, lk * c2 - km * s2, 0.0, -lk * c4 + km * s4),
        (lk * c1 + km * s1, 0.0, -lk * c3 - km * s3, 0.0),
        (lk * s1 - km * c1, -lk * s2 - km * c2, lk * s3 - km * c3, -lk * s4 - km * c4),
    )


def sin_cos(alpha: Sequence[float]) -> tuple[list[float], list[float]]:
    return [math.sin(a) for a in alpha], [math.cos(a) for a in alpha]


def thrust_matrix(alpha: Sequence[float], kf: float) -> Matrix34:
    """F(alpha), eq. (3): body force [N] = F(alpha) @ w with w_i = omega_i |omega_i|."""
    s, c = sin_cos(alpha)
    return thrust_matrix_sc(s, c, kf)


def torque_matrix(alpha: Sequence[float], kf: float, km: float, arm: float) -> Matrix34:
    """tau(alpha), eq. (5): body torque [N m] = tau(alpha) @ w."""
    s, c = sin_cos(alpha)
    return torque_matrix_sc(s, c, kf, km, arm)


def signed_square(omega: Sequence[float]) -> tuple[float, float, float, float]:
    """w = omega_i |omega_i| (rad^2/s^2), the input of eqs. (1) and (4)."""
    return tuple(o * abs(o) for o in omega)  # type: ignore[return-value]


def matvec34(M: Matrix34, v: Sequence[float]) -> tuple[float, float, float]:
    """3x4 matrix times a 4-vector."""
    v1, v2, v3, v4 = v
    return tuple(r[0] * v1 + r[1] * v2 + r[2] * v3 + r[3] * v4 for r in M)  # type: ignore[return-value]


def body_wrench(
    alpha: Sequence[float], omega: Sequence[float], p: VehicleParams
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(body force [N], body torque [N m]) produced by rotor speeds ``omega`` at tilts ``alpha``."""
    w = signed_square(omega)
    s, c = sin_cos(alpha)
    return matvec34(thrust_matrix_sc(s, c, p.kf), w), matvec34(
        torque_matrix_sc(s, c, p.kf, p.km, p.arm_m), w
    )


def derivative(t: float, x: np.ndarray, u: np.ndarray, p: VehicleParams) -> np.ndarray:
    """State derivative dx/dt of the tilt-rotor (state layout in ``state``).

    ``u`` = [d omega_1..4 / dt (rad/s^2), d alpha_1..4 / dt (rad/s)]: the rotor speeds and tilt
    angles are states driven by their rates (the controller's dynamic extension U = omega-dot).
    Eq. (1): P'' = -g e3 + R F(alpha) w / m. Eq. (4): omega_B' = I_B^-1 tau(alpha) w (plus the
    gyroscopic term only if ``p.gyroscopic``). Eq. (6): R' = R hat(omega_B), here as the
    quaternion kinematics q' = q (x) (0, omega_B) / 2. ``t`` is unused (time-invariant plant) and
    kept for the standard f(t, x, u, params) signature.
    """
    _, _, _, vx, vy, vz, qw, qx, qy, qz, wx, wy, wz, o1, o2, o3, o4, a1, a2, a3, a4 = x.tolist()
    fb, tb = body_wrench((a1, a2, a3, a4), (o1, o2, o3, o4), p)
    R = quat_to_rot(qw, qx, qy, qz)
    m = p.mass_kg
    ax = (R[0] * fb[0] + R[1] * fb[1] + R[2] * fb[2]) / m
    ay = (R[3] * fb[0] + R[4] * fb[1] + R[5] * fb[2]) / m
    az = (R[6] * fb[0] + R[7] * fb[1] + R[8] * fb[2]) / m - p.gravity
    ix, iy, iz = p.inertia
    tx, ty, tz = tb
    if p.gyroscopic:
        hx, hy, hz = ix * wx, iy * wy, iz * wz
        tx -= wy * hz - wz * hy
        ty -= wz * hx - wx * hz
        tz -= wx * hy - wy * hx
    dx = np.empty(STATE_SIZE)
    dx[0:3] = (vx, vy, vz)
    dx[3:6] = (ax, ay, az)
    dx[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[8] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dx[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    dx[10:13] = (tx / ix, ty / iy, tz / iz)
    dx[13:21] = u
    return dx
