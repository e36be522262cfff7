"""Glue between a RunConfig and the compiled kernel (``kernel.run``)."""

from __future__ import annotations

import numpy as np

from ..core.gains import error_coefficients
from ..core.references import CircleReference, HoverReference, LineReference
from ..core.state import initial_state
from . import kernel
from .config import RunConfig


def available() -> bool:
    return kernel.njit is not None


def kernel_inputs(cfg: RunConfig) -> dict:
    v, c = cfg.vehicle, cfg.controller
    p = np.array(
        [v.mass_kg, v.arm_m, v.gravity, v.kf, v.km, *v.inertia, 1.0 if v.gyroscopic else 0.0]
    )
    cp = np.array([
        1.0 if c.decoupler == "modified" else 0.0, c.position.kp, c.position.kd,
        1.0 if c.attitude_ff == "rate" else 0.0, 1.0 if c.tilt_rate_ff else 0.0, c.max_tilt_ref_rad,
        c.singular_threshold, c.damping, c.omega_min, c.omega_max, c.dt,
    ])  # fmt: skip
    c2, c1, c0 = (np.array(a, dtype=float) for a in error_coefficients(c.gains, c.reading))
    gait = cfg.make_gait()
    knots = np.array(gait._knots, dtype=float)
    coef = np.array(gait._coef, dtype=float)  # [nseg, 4, 2 or 4]
    ref = cfg.make_reference()
    if isinstance(ref, LineReference):
        kind, rp = kernel.REF_LINE, [ref.vx, ref.vy, ref.x0, ref.y0, ref.z]
    elif isinstance(ref, CircleReference):
        kind, rp = kernel.REF_CIRCLE, [ref.radius, ref.rate, ref.z]
    elif isinstance(ref, HoverReference):
        kind, rp = kernel.REF_HOVER, [ref.x, ref.y, ref.z, ref.yaw]
    else:  # pragma: no cover
        raise TypeError(f"no kernel for reference {ref!r}")
    return {
        "p": p, "cp": cp, "c2": c2, "c1": c1, "c0": c0, "period": float(gait.period_s), "knots": knots,
        "coef": coef, "cubic": gait.table.interpolation == "cubic", "ref_kind": kind,
        "rp": np.array(rp, dtype=float), "rk4": cfg.integrator == "rk4",
    }  # fmt: skip


_WARM: set[tuple[bool, bool]] = set()


def warm_up(cfg: RunConfig, limit: float) -> None:
    """Compile (or load from numba's cache) before timing: one step of the same signature."""
    key = (cfg.make_gait().table.interpolation == "cubic", cfg.integrator == "rk4")
    if key not in _WARM:
        run_kernel(cfg, limit, steps=1)
        _WARM.add(key)


def run_kernel(
    cfg: RunConfig, limit: float, steps: int | None = None
) -> tuple[int, bool, tuple[np.ndarray, ...]]:
    n = cfg.steps if steps is None else steps
    out = (
        np.empty(n), np.empty((n, 3)), np.empty((n, 4)), np.empty((n, 3)), np.empty((n, 3)),
        np.empty((n, 4)), np.empty((n, 4)), np.empty((n, 2)), np.empty((n, 4)), np.empty((n, 3)),
        np.empty(n), np.zeros(n, dtype=np.int64),
    )  # fmt: skip
    x = initial_state(rotor_speed=cfg.initial_rotor_speed)
    k = kernel_inputs(cfg)
    rows, diverged = kernel.run(
        x, n, cfg.dt_ns, k["p"], k["cp"], k["c2"], k["c1"], k["c0"], k["period"], k["knots"], k["coef"],
        k["cubic"], k["ref_kind"], k["rp"], k["rk4"], limit, out,
    )  # fmt: skip
    return rows, diverged, out
