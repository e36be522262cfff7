"""The in-process loop: the same core calls, in the same order, as the node graph makes.

Per step k (stamp t_k = k dt): observe the plant, sample the gait and the reference at t_k,
compute the controller's command, record, then integrate the plant to t_{k+1}.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..core.controller import STATUS_NAMES, ControlOutput, control_step
from ..core.metrics import position_error, rms_error, sup_error
from ..core.plant import Observation, observe, plant_step
from ..core.references import RefSample
from ..core.state import initial_state
from ..core.timebase import stamp_of_step, time_of
from .config import RunConfig

DIVERGENCE_LIMIT_M = 1e4  # a run whose position leaves this box (or goes non-finite) diverged


@dataclass
class RunResult:
    """Time histories, one row per stamp t_0 .. t_{N-1} (the state at each stamp and the command
    computed there; the bag of a graph flight holds the same N rows), and a summary."""

    config: RunConfig
    t: np.ndarray
    position: np.ndarray  # [N, 3] m
    orientation: np.ndarray  # [N, 4] (w, x, y, z)
    velocity_body: np.ndarray  # [N, 3] m/s
    rates_body: np.ndarray  # [N, 3] rad/s
    rotor_speeds: np.ndarray  # [N, 4] rad/s
    tilt: np.ndarray  # [N, 4] rad (applied at the start of each step)
    ref_xy: np.ndarray  # [N, 2] m
    rotor_cmd: np.ndarray  # [N, 4] rad/s
    attitude_ref: np.ndarray  # [N, 3] rad
    det_normalized: np.ndarray  # [N]
    status_bits: np.ndarray  # [N] int
    steps: int
    status: str
    wall_time_s: float
    flags: dict[str, int] = field(default_factory=dict)

    @property
    def sim_time_s(self) -> float:
        return self.steps * self.config.dt_ns / 1e9

    @property
    def error(self) -> np.ndarray:
        return position_error(
            self.position[:, 0], self.position[:, 1], self.ref_xy[:, 0], self.ref_xy[:, 1]
        )

    def summary(self) -> dict[str, object]:
        """The run's figures; non-finite numbers are reported as None (JSON-safe)."""
        return {k: _finite_or_none(v) for k, v in self._summary().items()}

    def _summary(self) -> dict[str, object]:
        c = self.config
        e = self.error
        sup = sup_error(self.t, e, c.sup_start_s)
        dets = np.abs(self.det_normalized[: self.steps])
        return {
            "gait": c.gait_table().name,
            "period_s": c.period_s,
            "scale": c.make_gait().scale,
            "reference": c.reference,
            "decoupler": c.controller.decoupler,
            "duration_s": c.duration_s,
            "sup_error_m": sup if math.isfinite(sup) else None,
            "rms_error_m": rms_error(self.t, e, c.sup_start_s) if math.isfinite(sup) else None,
            "sup_start_s": c.sup_start_s,
            "final_error_m": float(e[-1]) if math.isfinite(float(e[-1])) else None,
            "min_abs_det_normalized": float(dets.min()) if dets.size else None,
            "steps": self.steps,
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "steps_per_s": self.steps / self.wall_time_s if self.wall_time_s > 0 else None,
            "status": self.status,
            "flags": self.flags,
        }


def _finite_or_none(v: object) -> object:
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


Sink = Callable[[int, Observation, tuple, tuple, RefSample, ControlOutput], None]


BACKENDS = ("auto", "python", "numba")


def simulate(cfg: RunConfig, sink: Sink | None = None, backend: str = "auto") -> RunResult:
    """Fly one run in-process; returns the histories and the summary.

    ``sink(stamp_ns, obs, alpha, alpha_dot, ref, out)`` is called once per step (the bag writer).
    ``backend``: ``python`` runs the core's functions step by step (what the nodes run);
    ``numba`` runs the compiled transcription of the same loop (same numbers, bit for bit);
    ``auto`` takes numba when it is installed and no sink is given."""
    if backend not in BACKENDS:
        raise ValueError(f"unknown backend {backend!r}; choose one of {', '.join(BACKENDS)}")
    from . import fast

    if backend == "numba" or (backend == "auto" and sink is None and fast.available()):
        if sink is not None:
            raise ValueError("the numba backend takes no per-step sink; use backend='python'")
        if not fast.available():
            raise ValueError("the numba backend needs numba: pip install numba")
        return _simulate_kernel(cfg)
    return _simulate_python(cfg, sink)


def _simulate_kernel(cfg: RunConfig) -> RunResult:
    from .fast import run_kernel, warm_up

    warm_up(cfg, DIVERGENCE_LIMIT_M)
    start = time.perf_counter()
    rows, diverged, out = run_kernel(cfg, DIVERGENCE_LIMIT_M)
    wall = time.perf_counter() - start
    t, pos, quat, vbody, rates, rotors, tilt, ref_xy, cmd, att, detn, bits = (a[:rows] for a in out)
    return _result(cfg, t, pos, quat, vbody, rates, rotors, tilt, ref_xy, cmd, att, detn, bits,
                   "diverged" if diverged else "ok", wall)  # fmt: skip


def _result(
    cfg, t, pos, quat, vbody, rates, rotors, tilt, ref_xy, cmd, att, detn, bits, status, wall
) -> RunResult:
    m = len(t)
    flags = {name: int(np.count_nonzero(bits & bit)) for bit, name in STATUS_NAMES.items()}
    if status == "ok" and (flags["singular"] or flags["nonfinite"]):
        status = "singular" if flags["singular"] else "nonfinite"
    return RunResult(
        config=cfg, t=t, position=pos, orientation=quat, velocity_body=vbody, rates_body=rates,
        rotor_speeds=rotors, tilt=tilt, ref_xy=ref_xy, rotor_cmd=cmd, attitude_ref=att,
        det_normalized=detn, status_bits=bits, steps=m, status=status, wall_time_s=wall, flags=flags,
    )  # fmt: skip


def _simulate_python(cfg: RunConfig, sink: Sink | None) -> RunResult:
    gait = cfg.make_gait()
    ref = cfg.make_reference()
    p, ctl = cfg.vehicle, cfg.controller
    n = cfg.steps
    dt = cfg.dt_ns / 1e9
    x = initial_state(rotor_speed=cfg.initial_rotor_speed)

    t = np.empty(n)
    pos = np.empty((n, 3))
    quat = np.empty((n, 4))
    vbody = np.empty((n, 3))
    rates = np.empty((n, 3))
    rotors = np.empty((n, 4))
    tilt = np.empty((n, 4))
    ref_xy = np.empty((n, 2))
    cmd = np.empty((n, 4))
    att = np.empty((n, 3))
    detn = np.empty(n)
    bits = np.zeros(n, dtype=np.int64)

    status = "ok"
    start = time.perf_counter()
    k = 0
    for k in range(n):
        stamp = stamp_of_step(k, cfg.dt_ns)
        tk = time_of(stamp)
        obs = observe(x)
        alpha, alpha_dot = gait.sample(tk)
        r = ref.sample(tk)
        out = control_step(obs, alpha, alpha_dot, r, ctl, p)
        t[k] = tk
        pos[k] = obs.position
        quat[k] = obs.orientation
        vbody[k] = obs.velocity_body
        rates[k] = obs.rates_body
        rotors[k] = obs.rotor_speeds
        tilt[k] = alpha
        ref_xy[k] = (r.x[0], r.y[0])
        cmd[k] = out.rotor_cmd
        att[k] = out.attitude_ref
        detn[k] = out.det_normalized
        bits[k] = out.status
        if sink is not None:
            sink(stamp, obs, alpha, alpha_dot, r, out)
        x = plant_step(x, tk, out.rotor_cmd, alpha, alpha_dot, p, dt, cfg.integrator)
        if not (np.all(np.isfinite(x)) and np.max(np.abs(x[0:3])) < DIVERGENCE_LIMIT_M):
            status = "diverged"
            k += 1
            break
    else:
        k = n
    wall = time.perf_counter() - start
    m = k  # rows recorded (stamps t_0 .. t_{m-1})
    return _result(cfg, t[:m], pos[:m], quat[:m], vbody[:m], rates[:m], rotors[:m], tilt[:m], ref_xy[:m],
                   cmd[:m], att[:m], detn[:m], bits[:m], status, wall)  # fmt: skip
