"""Feedback-linearization controller with dynamic extension (Section 3.1, Appendix A).

One call maps (observation, tilt set point, reference sample) to the commanded rotor speeds:

1. outer position loop -> commanded lateral acceleration (``decouplers``);
2. attitude-position decoupler (conventional or modified) -> (phi_r, theta_r);
3. PD law (A1) on y = (phi, theta, psi, Z) -> y'''_d, with (c2, c1, c0) from the gain reading;
4. U = Dbar^-1 (y'''_d - Ma), eq. (10), with the singularity guard below;
5. Omega_cmd = Omega + U dt, kept on each rotor's spin side and within [omega_min, omega_max].

U = Omega-dot is the controller's internal input; Omega_cmd is the physical command (the plant
ramps to it over the step, see ``plant``). The controller is stateless: its output depends only
on its arguments, so a replay of the same inputs reproduces the same commands bit for bit.

Singularity guard: when |det Dbar| normalized by the product of its row norms (1 for orthogonal
rows, as at alpha = 0; 0 when singular) drops below ``singular_threshold``, the controller does
not invert Dbar. It solves the row-normalized system by damped least squares
U = A^T (A A^T + lambda^2 I)^-1 b with lambda = ``damping`` and raises the SINGULAR flag. Any
non-finite intermediate makes it hold the current rotor speeds (U = 0) and raise NONFINITE, so
no NaN or inf ever leaves the controller.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Literal

from .decouplers import DECOUPLERS, attitude_from_acceleration, hover_lateral_force
from .decoupling import decoupling_matrix
from .gains import PAPER_GAINS, READINGS, GainTable, Reading, error_coefficients
from .linalg4 import damped_solve, hadamard_normalized_det, solve_det
from .model import (
    body_wrench,
    matvec34,
    signed_square,
    sin_cos,
    thrust_matrix_sc,
    torque_matrix_sc,
)
from .params import SPIN, VehicleParams
from .plant import Observation
from .references import RefSample
from .state import quat_to_rot, rot_to_euler, wrap_angle

# Status bits (also published on the controller status topic).
SINGULAR = 1  # Dbar nearly singular: damped least squares used instead of the inverse
SATURATED = 2  # a commanded rotor speed was clipped to [omega_min, omega_max]
NONFINITE = 4  # a non-finite value appeared: rotor speeds held
LATERAL_FORCE_SINGULAR = 8  # modified decoupler: hover allocation singular, F_X = F_Y = 0 used
TILT_REF_CLIPPED = 16  # |phi_r| or |theta_r| clipped to max_tilt_ref

STATUS_NAMES = {
    SINGULAR: "singular",
    SATURATED: "saturated",
    NONFINITE: "nonfinite",
    LATERAL_FORCE_SINGULAR: "lateral_force_singular",
    TILT_REF_CLIPPED: "tilt_ref_clipped",
}

AttitudeFF = Literal["none", "rate"]
RefSampleAxis = tuple[float, float, float, float]  # value and three time derivatives


def status_names(bits: int) -> list[str]:
    return [name for bit, name in STATUS_NAMES.items() if bits & bit]


@dataclass(frozen=True)
class PositionGains:
    """Outer-loop gains **[assumption, calibrated]**: k_p [1/s^2], k_d [1/s] on X and Y. The
    defaults put the walk (1/3, T = 1 s, line) at the paper's 2.47 m / 0.19 m (README)."""

    kp: float = 0.25
    kd: float = 1.5

    def __post_init__(self) -> None:
        if not (math.isfinite(self.kp) and math.isfinite(self.kd)):
            raise ValueError(f"position gains must be finite, got kp={self.kp!r}, kd={self.kd!r}")


@dataclass(frozen=True)
class ControllerConfig:
    """Everything the controller needs besides the vehicle parameters.

    decoupler: ``conventional`` or ``modified`` (eqs. (12)-(14)).
    gains, reading: the (A2)-(A4) table and how it is read (see ``gains``).
    position: outer-loop gains. attitude_ff: ``rate`` feeds the first time derivative of
    (phi_r, theta_r) forward (computed from the model's acceleration and alpha-dot), ``none``
    treats the attitude references as constants. tilt_rate_ff: add the alpha-dot terms that
    eq. (8) drops (d/dt of I_B^-1 tau(alpha) w and e3^T R F(alpha) w / m through alpha) to Ma
    (default True, a deviation: the set point's alpha-dot is known); False is the paper's model.
    max_tilt_ref_rad: clip of |phi_r|, |theta_r|.
    singular_threshold: on the normalized |det Dbar|. damping: lambda of the damped solve.
    omega_min, omega_max: rotor speed magnitude limits [rad/s]. dt: control period [s].
    """

    decoupler: str = "modified"
    gains: GainTable = PAPER_GAINS
    reading: Reading = "cascade"
    position: PositionGains = field(default_factory=PositionGains)
    attitude_ff: AttitudeFF = "rate"
    tilt_rate_ff: bool = True
    max_tilt_ref_rad: float = 0.5
    singular_threshold: float = 1e-3
    damping: float = 0.05
    omega_min: float = 10.0
    omega_max: float = 2000.0
    dt: float = 1e-3

    def __post_init__(self) -> None:
        if self.decoupler not in DECOUPLERS:
            raise ValueError(
                f"unknown decoupler {self.decoupler!r}; choose one of {', '.join(DECOUPLERS)}"
            )
        if self.reading not in READINGS:
            raise ValueError(
                f"unknown gain reading {self.reading!r}; choose one of {', '.join(READINGS)}"
            )
        if self.attitude_ff not in ("none", "rate"):
            raise ValueError(f"attitude_ff must be 'none' or 'rate', got {self.attitude_ff!r}")
        if not (self.dt > 0 and 0 <= self.omega_min < self.omega_max < math.inf):
            raise ValueError("need dt > 0 and 0 <= omega_min < omega_max (finite)")
        if not (0 < self.max_tilt_ref_rad < math.inf):
            raise ValueError(
                f"max_tilt_ref_rad must be finite and > 0, got {self.max_tilt_ref_rad!r}"
            )
        for name in ("singular_threshold", "damping"):
            if not (0 <= getattr(self, name) < math.inf):
                raise ValueError(f"{name} must be finite and >= 0, got {getattr(self, name)!r}")


@dataclass(frozen=True)
class ControlOutput:
    """One control step's result.

    rotor_cmd: commanded signed rotor speeds [rad/s] (the physical command);
    rotor_accel: U = Omega-dot actually applied, (rotor_cmd - Omega) / dt [rad/s^2];
    det: det Dbar (raw); det_normalized: det Dbar / prod(row norms), in [-1, 1];
    status: bit set of SINGULAR | SATURATED | NONFINITE | LATERAL_FORCE_SINGULAR | TILT_REF_CLIPPED;
    attitude_ref: (phi_r, theta_r, psi_r) [rad]; z_ref [m]; lateral_force: (F_X, F_Y) [N];
    accel_cmd: commanded world (X'', Y'') [m/s^2].
    """

    rotor_cmd: tuple[float, float, float, float]
    rotor_accel: tuple[float, float, float, float]
    det: float
    det_normalized: float
    status: int
    attitude_ref: tuple[float, float, float]
    z_ref: float
    lateral_force: tuple[float, float]
    accel_cmd: tuple[float, float]

    @property
    def singular(self) -> bool:
        return bool(self.status & SINGULAR)


def _finite(values: Sequence[float]) -> bool:
    return all(math.isfinite(v) for v in values)


def control_step(
    obs: Observation,
    tilt: Sequence[float],
    tilt_rate: Sequence[float],
    ref: RefSample,
    cfg: ControllerConfig,
    p: VehicleParams,
    attitude_override: tuple[RefSampleAxis, RefSampleAxis] | None = None,
) -> ControlOutput:
    """Commanded rotor speeds for one 1 kHz step (see the module docstring).

    ``tilt``/``tilt_rate`` are the gait scheduler's set point for the step (rad, rad/s).
    ``attitude_override`` replaces the decoupler's (phi, theta) reference axes (value and three
    derivatives each); used by step-response tests and by users flying attitude directly.
    """
    status = 0
    g, m = p.gravity, p.mass_kg
    R = quat_to_rot(*obs.orientation)
    phi, theta, psi = rot_to_euler(R)
    vb = obs.velocity_body
    V = (
        R[0] * vb[0] + R[1] * vb[1] + R[2] * vb[2],
        R[3] * vb[0] + R[4] * vb[1] + R[5] * vb[2],
        R[6] * vb[0] + R[7] * vb[1] + R[8] * vb[2],
    )
    pos = obs.position
    wb = obs.rates_body
    omega = obs.rotor_speeds
    alpha = tuple(tilt)
    fb, tb = body_wrench(alpha, omega, p)
    acc = (
        (R[0] * fb[0] + R[1] * fb[1] + R[2] * fb[2]) / m,
        (R[3] * fb[0] + R[4] * fb[1] + R[5] * fb[2]) / m,
        (R[6] * fb[0] + R[7] * fb[1] + R[8] * fb[2]) / m - g,
    )
    ix, iy, iz = p.inertia
    wdot = (tb[0] / ix, tb[1] / iy, tb[2] / iz)

    # 1-2. Outer loop and decoupler.
    kp, kd = cfg.position.kp, cfg.position.kd
    rx, ry = ref.x, ref.y
    ax = rx[2] + kd * (rx[1] - V[0]) + kp * (rx[0] - pos[0])
    ay = ry[2] + kd * (ry[1] - V[1]) + kp * (ry[0] - pos[1])
    fx = fy = fxd = fyd = 0.0
    if cfg.decoupler == "modified":
        lf = hover_lateral_force(alpha, tilt_rate if cfg.attitude_ff == "rate" else None, p)
        if not lf.ok:
            status |= LATERAL_FORCE_SINGULAR
        fx, fy, fxd, fyd = lf.fx, lf.fy, lf.fx_dot, lf.fy_dot
    phi_r, theta_r = attitude_from_acceleration(ax, ay, psi, fx, fy, p)
    phi_rd = theta_rd = 0.0
    if cfg.attitude_ff == "rate":
        axd = rx[3] + kd * (rx[2] - acc[0]) + kp * (rx[1] - V[0])
        ayd = ry[3] + kd * (ry[2] - acc[1]) + kp * (ry[1] - V[1])
        psid = wb[2]
        phi_rd, theta_rd = attitude_from_acceleration(axd, ayd, psi, fxd, fyd, p)
        sp, cp = math.sin(psi), math.cos(psi)
        phi_rd += (ax * cp + ay * sp) * psid / g
        theta_rd += (-ax * sp + ay * cp) * psid / g
    lim = cfg.max_tilt_ref_rad
    if abs(phi_r) > lim:
        phi_r, phi_rd, status = math.copysign(lim, phi_r), 0.0, status | TILT_REF_CLIPPED
    if abs(theta_r) > lim:
        theta_r, theta_rd, status = math.copysign(lim, theta_r), 0.0, status | TILT_REF_CLIPPED
    refs = [(phi_r, phi_rd, 0.0, 0.0), (theta_r, theta_rd, 0.0, 0.0), ref.yaw, ref.z]
    if attitude_override is not None:
        refs[0], refs[1] = attitude_override

    # 3. PD law (A1).
    y = (phi, theta, psi, pos[2])
    yd = (wb[0], wb[1], wb[2], V[2])
    ydd = (wdot[0], wdot[1], wdot[2], acc[2])
    c2, c1, c0 = error_coefficients(cfg.gains, cfg.reading)
    v = []
    for i in range(4):
        r0, r1, r2, r3 = refs[i]
        e0 = wrap_angle(r0 - y[i]) if i == 2 else r0 - y[i]
        v.append(r3 + c2[i] * (r2 - ydd[i]) + c1[i] * (r1 - yd[i]) + c0[i] * e0)

    # 4. Dbar U = v - Ma, Ma = (0, 0, 0, e3^T R (omega_B x F w) / m).
    e3R = (R[6], R[7], R[8])
    cx = wb[1] * fb[2] - wb[2] * fb[1]
    cy = wb[2] * fb[0] - wb[0] * fb[2]
    cz = wb[0] * fb[1] - wb[1] * fb[0]
    ma_z = (e3R[0] * cx + e3R[1] * cy + e3R[2] * cz) / m
    ma = [0.0, 0.0, 0.0, ma_z]
    if cfg.tilt_rate_ff:
        ss, cc = sin_cos(alpha)
        sd = [cc[j] * tilt_rate[j] for j in range(4)]
        cd = [-ss[j] * tilt_rate[j] for j in range(4)]
        w = signed_square(omega)
        fbd = matvec34(thrust_matrix_sc(sd, cd, p.kf), w)
        tbd = matvec34(torque_matrix_sc(sd, cd, p.kf, p.km, p.arm_m), w)
        ma[0] += tbd[0] / ix
        ma[1] += tbd[1] / iy
        ma[2] += tbd[2] / iz
        ma[3] += (e3R[0] * fbd[0] + e3R[1] * fbd[1] + e3R[2] * fbd[2]) / m
    b = (v[0] - ma[0], v[1] - ma[1], v[2] - ma[2], v[3] - ma[3])
    D = decoupling_matrix(alpha, e3R, omega, p)
    U, det = solve_det(D, b)
    det_n = hadamard_normalized_det(D, det)
    if U is None or not (abs(det_n) >= cfg.singular_threshold):
        status |= SINGULAR
        norms = [math.sqrt(sum(a * a for a in row)) or 1.0 for row in D]
        Dn = [[a / norms[i] for a in D[i]] for i in range(4)]
        bn = [b[i] / norms[i] for i in range(4)]
        U = damped_solve(Dn, bn, cfg.damping)

    # 5. Physical command.
    dt = cfg.dt
    cmd = [omega[i] + U[i] * dt for i in range(4)]
    if not (_finite(cmd) and _finite(v) and math.isfinite(det)):
        status |= NONFINITE
        cmd = list(omega) if _finite(omega) else [s * cfg.omega_min for s in SPIN]
        det = det if math.isfinite(det) else 0.0
        det_n = det_n if math.isfinite(det_n) else 0.0
    for i in range(4):
        mag = SPIN[i] * cmd[i]
        if mag < cfg.omega_min or mag > cfg.omega_max:
            status |= SATURATED
            cmd[i] = SPIN[i] * min(max(mag, cfg.omega_min), cfg.omega_max)
    accel = tuple((cmd[i] - omega[i]) / dt for i in range(4))
    if not _finite(accel):
        accel = (0.0, 0.0, 0.0, 0.0)
    att = (refs[0][0], refs[1][0], refs[2][0])
    if not (_finite(att) and _finite((ax, ay, fx, fy))):
        status |= NONFINITE
        att = tuple(a if math.isfinite(a) else 0.0 for a in att)
        ax, ay = (a if math.isfinite(a) else 0.0 for a in (ax, ay))
        fx, fy = (f if math.isfinite(f) else 0.0 for f in (fx, fy))
    z_ref = refs[3][0] if math.isfinite(refs[3][0]) else 0.0
    return ControlOutput(
        rotor_cmd=tuple(cmd),  # type: ignore[arg-type]
        rotor_accel=accel,  # type: ignore[arg-type]
        det=det,
        det_normalized=det_n,
        status=status,
        attitude_ref=att,  # type: ignore[arg-type]
        z_ref=z_ref,
        lateral_force=(fx, fy),
        accel_cmd=(ax, ay),
    )
