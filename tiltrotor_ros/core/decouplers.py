"""Outer position loop and the two attitude-position decouplers (Section 3.1, eqs. (12)-(14)).

Position loop **[assumption]** (the paper gives none, yet eqs. (12)-(13) need X'', Y''):
    X''_c = X''_r + k_d (X'_r - X') + k_p (X_r - X), the same for Y.
Decouplers **[paper]**, restored left sides (notes section 2):
    phi_r   = (X''_c s psi - Y''_c c psi) / g + F_Y / (m g)
    theta_r = (X''_c c psi + Y''_c s psi) / g - F_X / (m g)
The conventional decoupler is the same with F_X = F_Y = 0. [F_X, F_Y] **[derived]** (eq. (14)
as printed counts K_f twice): the body lateral force F(alpha) w_h of the rotor input w_h that
gives zero body torque and vertical acceleration g at zero attitude for the current alpha(t).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from .linalg4 import hadamard_normalized_det, solve_det
from .model import sin_cos, thrust_matrix_sc, torque_matrix_sc
from .params import VehicleParams

DECOUPLERS: tuple[str, ...] = ("conventional", "modified")


@dataclass(frozen=True)
class LateralForce:
    """Body lateral force of the hover input at the current tilt, and its rate.

    fx, fy [N]; fx_dot, fy_dot [N/s] (from alpha-dot; zero when not requested);
    ok: False when the hover allocation matrix is (nearly) singular, in which case all four are
    zero and the modified decoupler degrades to the conventional one for that step."""

    fx: float
    fy: float
    fx_dot: float
    fy_dot: float
    ok: bool


def _hover_matrix(s: Sequence[float], c: Sequence[float], p: VehicleParams) -> list[list[float]]:
    T = torque_matrix_sc(s, c, p.kf, p.km, p.arm_m)
    F = thrust_matrix_sc(s, c, p.kf)
    ix, iy, iz = p.inertia
    return [
        [v / ix for v in T[0]],
        [v / iy for v in T[1]],
        [v / iz for v in T[2]],
        [v / p.mass_kg for v in F[2]],
    ]


def hover_lateral_force(
    alpha: Sequence[float],
    alpha_dot: Sequence[float] | None,
    p: VehicleParams,
    min_normalized_det: float = 1e-3,
) -> LateralForce:
    """[F_X, F_Y] of eq. (14) (meaning restored) and, if ``alpha_dot`` is given, its time rate
    by implicit differentiation of M(alpha) w_h = (0, 0, 0, g)."""
    s, c = sin_cos(alpha)
    M = _hover_matrix(s, c, p)
    rhs = (0.0, 0.0, 0.0, p.gravity)
    wh, d = solve_det(M, rhs)
    if wh is None or abs(hadamard_normalized_det(M, d)) < min_normalized_det:
        return LateralForce(0.0, 0.0, 0.0, 0.0, False)
    F = thrust_matrix_sc(s, c, p.kf)
    fx = sum(F[0][j] * wh[j] for j in range(4))
    fy = sum(F[1][j] * wh[j] for j in range(4))
    if alpha_dot is None:
        return LateralForce(fx, fy, 0.0, 0.0, True)
    # d/dt of a column-j entry linear in (s_j, c_j): substitute (c_j a_j', -s_j a_j').
    sd = [c[j] * alpha_dot[j] for j in range(4)]
    cd = [-s[j] * alpha_dot[j] for j in range(4)]
    Md = _hover_matrix(sd, cd, p)
    Mdw = [-sum(Md[i][j] * wh[j] for j in range(4)) for i in range(4)]
    whd, _ = solve_det(M, Mdw)
    assert whd is not None  # M is regular here
    Fd = thrust_matrix_sc(sd, cd, p.kf)
    fxd = sum(Fd[0][j] * wh[j] + F[0][j] * whd[j] for j in range(4))
    fyd = sum(Fd[1][j] * wh[j] + F[1][j] * whd[j] for j in range(4))
    return LateralForce(fx, fy, fxd, fyd, True)


def attitude_from_acceleration(
    ax: float, ay: float, psi: float, fx: float, fy: float, p: VehicleParams
) -> tuple[float, float]:
    """(phi_r, theta_r) [rad] of eqs. (12)-(13) for a commanded world acceleration (ax, ay)."""
    g, mg = p.gravity, p.mass_kg * p.gravity
    sp, cp = math.sin(psi), math.cos(psi)
    return (ax * sp - ay * cp) / g + fy / mg, (ax * cp + ay * sp) / g - fx / mg
