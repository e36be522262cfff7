"""The plant's step: what the simulator does between two 1 kHz stamps, and what it reports.

Contract of one step k -> k+1 (dt = 1 ms by default):

* the tilt angles start the step at the gait scheduler's set point alpha_k and move at its
  rate alpha_dot_k (first-order hold, an ideal servo);
* each rotor ramps linearly from its current speed Omega_k to the controller's commanded speed
  Omega_cmd (an ideal motor): d Omega / dt = (Omega_cmd - Omega_k) / dt over the step, so the
  controller's internal input U = Omega-dot is exactly what the plant integrates, and
  Omega_{k+1} = Omega_cmd;
* the rigid body is integrated with ``bs3`` (ode3) or ``rk4``; the quaternion is re-normalized.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .integrators import get_integrator
from .model import derivative
from .params import VehicleParams
from .state import POS, QUAT, RATES, ROTORS, TILT, VEL, quat_to_rot


class PlantInputError(ValueError):
    """A command or set point the plant refuses (wrong length, not finite)."""


@dataclass(frozen=True)
class Observation:
    """What the plant reports at a stamp (odometry + rotor state), floats in SI units.

    position: world ENU [m]; orientation: quaternion (w, x, y, z) body->world;
    velocity_body: linear velocity expressed in the FLU body frame [m/s] (REP-105 twist);
    rates_body: (p, q, r) [rad/s]; rotor_speeds: signed omega_1..4 [rad/s]; tilt: alpha_1..4 [rad].
    """

    position: tuple[float, float, float]
    orientation: tuple[float, float, float, float]
    velocity_body: tuple[float, float, float]
    rates_body: tuple[float, float, float]
    rotor_speeds: tuple[float, float, float, float]
    tilt: tuple[float, float, float, float]


def observe(x: np.ndarray) -> Observation:
    """The observation of state ``x``; world velocity is rotated into the body frame."""
    qw, qx, qy, qz = x[QUAT].tolist()
    R = quat_to_rot(qw, qx, qy, qz)
    vx, vy, vz = x[VEL].tolist()
    vb = (
        R[0] * vx + R[3] * vy + R[6] * vz,
        R[1] * vx + R[4] * vy + R[7] * vz,
        R[2] * vx + R[5] * vy + R[8] * vz,
    )
    return Observation(
        position=tuple(x[POS].tolist()),  # type: ignore[arg-type]
        orientation=(qw, qx, qy, qz),
        velocity_body=vb,
        rates_body=tuple(x[RATES].tolist()),  # type: ignore[arg-type]
        rotor_speeds=tuple(x[ROTORS].tolist()),  # type: ignore[arg-type]
        tilt=tuple(x[TILT].tolist()),  # type: ignore[arg-type]
    )


def check_vector(name: str, values: Sequence[float], size: int = 4) -> tuple[float, ...]:
    """Validate a command vector: exactly ``size`` finite floats, else PlantInputError."""
    if len(values) != size:
        raise PlantInputError(f"{name}: expected {size} values, got {len(values)}")
    out = tuple(float(v) for v in values)
    if not all(math.isfinite(v) for v in out):
        raise PlantInputError(f"{name}: non-finite value in {list(out)}")
    return out


def plant_step(
    x: np.ndarray,
    t: float,
    rotor_cmd: Sequence[float],
    tilt: Sequence[float],
    tilt_rate: Sequence[float],
    p: VehicleParams,
    dt: float = 1e-3,
    integrator: str = "bs3",
) -> np.ndarray:
    """Advance the state from stamp ``t`` to ``t + dt`` (see the module docstring)."""
    cmd = check_vector("rotor_cmd", rotor_cmd)
    alpha = check_vector("tilt", tilt)
    alpha_dot = check_vector("tilt_rate", tilt_rate)
    x0 = x.copy()
    x0[TILT] = alpha
    u = np.empty(8)
    u[0:4] = [(c - o) / dt for c, o in zip(cmd, x0[ROTORS].tolist(), strict=True)]
    u[4:8] = alpha_dot
    x1 = get_integrator(integrator)(derivative, t, x0, u, dt, p)
    qw, qx, qy, qz = x1[QUAT].tolist()
    n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)  # scalar, fixed order: reproducible
    x1[QUAT] = (qw / n, qx / n, qy / n, qz / n)
    x1[ROTORS] = cmd
    return x1
