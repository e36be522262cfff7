"""The tilt-rotor model, eqs. (1)-(6) of the paper: the thrust and torque matrices and the state
derivative, written once as kernels (``jit``).

Thrust directions in the FLU body frame (unit vectors, each times K_f omega_i^2), derived from
eq. (3) with the spin signs omega_1,3 < 0, omega_2,4 > 0:
rotor 1 (+x arm) [0, -sin a1, cos a1], rotor 2 (+y) [sin a2, 0, cos a2],
rotor 3 (-x) [0, sin a3, cos a3], rotor 4 (-y) [-sin a4, 0, cos a4].

Matrices are tuples of rows; ``p`` is a ``params.Vehicle`` kernel tuple.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from .jit import kernel
from .params import ActuatorParams, VehicleParams
from .state import QUAT0, RATES0, ROTORS0, STATE_SIZE, TILT0, quat_to_rot, rotate

NAN = math.nan
# The input of one step (``derivative``'s ``u``): the rotors' ramp rates to their commands, the
# tilt set point's rate, the commands, and the tilt set point at the step's start.
U_RAMP0, U_TILT_RATE0, U_CMD0, U_TILT0 = 0, 4, 8, 12
U_SIZE = 16


@kernel
def sin_cos(a0, a1, a2, a3):
    """((sin a_i), (cos a_i)); a non-finite angle gives NaN (never a domain error)."""
    s0, c0 = (math.sin(a0), math.cos(a0)) if math.isfinite(a0) else (NAN, NAN)
    s1, c1 = (math.sin(a1), math.cos(a1)) if math.isfinite(a1) else (NAN, NAN)
    s2, c2 = (math.sin(a2), math.cos(a2)) if math.isfinite(a2) else (NAN, NAN)
    s3, c3 = (math.sin(a3), math.cos(a3)) if math.isfinite(a3) else (NAN, NAN)
    return (s0, s1, s2, s3), (c0, c1, c2, c3)


@kernel
def rate_sin_cos(s, c, ad):
    """d/dt of (sin a_i, cos a_i) at rates ``ad``: (c_i ad_i, -s_i ad_i). Every entry of F and
    tau is linear in its column's (s_j, c_j), so passing these for (s, c) gives dF/dt, dtau/dt."""
    return (
        (c[0] * ad[0], c[1] * ad[1], c[2] * ad[2], c[3] * ad[3]),
        (-s[0] * ad[0], -s[1] * ad[1], -s[2] * ad[2], -s[3] * ad[3]),
    )


@kernel
def thrust_matrix(s, c, kf):
    """F of eq. (3) in s_i = sin(alpha_i), c_i = cos(alpha_i): body force [N] = F w."""
    s1, s2, s3, s4 = s
    c1, c2, c3, c4 = c
    return (
        (0.0, kf * s2, 0.0, -kf * s4),
        (kf * s1, 0.0, -kf * s3, 0.0),
        (-kf * c1, kf * c2, -kf * c3, kf * c4),
    )


@kernel
def torque_matrix(s, c, kf, km, arm):
    """tau of eq. (5) in (s_i, c_i): body torque [N m] = tau w."""
    s1, s2, s3, s4 = s
    c1, c2, c3, c4 = c
    lk = arm * kf
    return (
        (0.0, lk * c2 - km * s2, 0.0, -lk * c4 + km * s4),
        (lk * c1 + km * s1, 0.0, -lk * c3 - km * s3, 0.0),
        (lk * s1 - km * c1, -lk * s2 - km * c2, lk * s3 - km * c3, -lk * s4 - km * c4),
    )


@kernel
def signed_square(o0, o1, o2, o3):
    """w = omega_i |omega_i| [rad^2/s^2], the input of eqs. (1) and (4)."""
    return (o0 * abs(o0), o1 * abs(o1), o2 * abs(o2), o3 * abs(o3))


@kernel
def matvec34(M, v):
    """3x4 matrix times a 4-vector."""
    return (
        M[0][0] * v[0] + M[0][1] * v[1] + M[0][2] * v[2] + M[0][3] * v[3],
        M[1][0] * v[0] + M[1][1] * v[1] + M[1][2] * v[2] + M[1][3] * v[3],
        M[2][0] * v[0] + M[2][1] * v[1] + M[2][2] * v[2] + M[2][3] * v[3],
    )


@kernel
def wrench(s, c, w, p):
    """(body force [N], body torque [N m]) of rotor inputs w at tilts with sines/cosines s, c."""
    return (
        matvec34(thrust_matrix(s, c, p.kf), w),
        matvec34(torque_matrix(s, c, p.kf, p.km, p.arm_m), w),
    )


@kernel
def actuator_rates(x, u, a, t, j):
    """(d omega_j / dt, d alpha_j / dt) at ``t`` seconds into the step: ideal actuators follow the
    step's ramp and the set point's rate; lagging ones (``params.ActuatorParams``) their own
    first-order dynamics."""
    if a.rotor_time_constant_s > 0.0:
        wdot = (u[U_CMD0 + j] - x[ROTORS0 + j]) / a.rotor_time_constant_s
    else:
        wdot = u[U_RAMP0 + j]
    if a.tilt_time_constant_s > 0.0:
        target = u[U_TILT0 + j] + u[U_TILT_RATE0 + j] * t
        adot = (target - x[TILT0 + j]) / a.tilt_time_constant_s
        lim = a.tilt_rate_limit_rad_s
        if lim > 0.0:
            adot = min(max(adot, -lim), lim)
    else:
        adot = u[U_TILT_RATE0 + j]
    return wdot, adot


@kernel
def derivative(x, u, p, a, t, dx):
    """dx/dt of the tilt-rotor into ``dx`` (state layout in ``state``), ``t`` seconds into a
    step with input ``u`` (layout ``U_*``) and actuators ``a`` (``params.Actuators``).

    Rotor speeds and tilts are states driven by their rates (the controller's dynamic extension
    U = omega-dot), see ``actuator_rates``.
    Eq. (1): P'' = -g e3 + R F(alpha) w / m. Eq. (4): omega_B' = I_B^-1 tau(alpha) w (plus the
    gyroscopic term only if ``p.gyroscopic``). Eq. (6): R' = R hat(omega_B), here as the
    quaternion kinematics q' = q (x) (0, omega_B) / 2."""
    w = signed_square(x[ROTORS0], x[ROTORS0 + 1], x[ROTORS0 + 2], x[ROTORS0 + 3])
    s, c = sin_cos(x[TILT0], x[TILT0 + 1], x[TILT0 + 2], x[TILT0 + 3])
    fb, tb = wrench(s, c, w, p)
    qw, qx, qy, qz = x[QUAT0], x[QUAT0 + 1], x[QUAT0 + 2], x[QUAT0 + 3]
    wx, wy, wz = x[RATES0], x[RATES0 + 1], x[RATES0 + 2]
    acc = rotate(quat_to_rot(qw, qx, qy, qz), fb[0], fb[1], fb[2])
    m = p.mass_kg
    dx[0] = x[3]
    dx[1] = x[4]
    dx[2] = x[5]
    dx[3] = acc[0] / m
    dx[4] = acc[1] / m
    dx[5] = acc[2] / m - p.gravity
    ix, iy, iz = p.inertia
    tx, ty, tz = tb
    if p.gyroscopic:
        hx, hy, hz = ix * wx, iy * wy, iz * wz
        tx -= wy * hz - wz * hy
        ty -= wz * hx - wx * hz
        tz -= wx * hy - wy * hx
    dx[6] = 0.5 * (-qx * wx - qy * wy - qz * wz)
    dx[7] = 0.5 * (qw * wx + qy * wz - qz * wy)
    dx[8] = 0.5 * (qw * wy + qz * wx - qx * wz)
    dx[9] = 0.5 * (qw * wz + qx * wy - qy * wx)
    dx[10] = tx / ix
    dx[11] = ty / iy
    dx[12] = tz / iz
    for j in range(4):
        dx[ROTORS0 + j], dx[TILT0 + j] = actuator_rates(x, u, a, t, j)


# -- typed adapters ------------------------------------------------------------------------


def body_wrench(
    alpha: Sequence[float], omega: Sequence[float], p: VehicleParams
) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
    """(body force [N], body torque [N m]) of rotor speeds ``omega`` at tilts ``alpha``."""
    s, c = sin_cos(*(float(a) for a in alpha))
    return wrench(s, c, signed_square(*(float(o) for o in omega)), p.kernel)


def state_derivative(
    x: np.ndarray, rates: np.ndarray, p: VehicleParams, actuators: ActuatorParams | None = None
) -> np.ndarray:
    """dx/dt (a new array) for state ``x`` with ideal actuators driven at ``rates`` = [omega-dot
    (4), alpha-dot (4)] (see ``derivative``)."""
    u = np.zeros(U_SIZE)
    u[U_RAMP0 : U_RAMP0 + 4] = rates[0:4]
    u[U_TILT_RATE0 : U_TILT_RATE0 + 4] = rates[4:8]
    dx = np.empty(STATE_SIZE)
    a = (actuators or ActuatorParams()).kernel
    derivative(np.asarray(x, dtype=float), u, p.kernel, a, 0.0, dx)
    return dx
