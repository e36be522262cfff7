"""Controller replay check: feed a recorded flight's odometry, tilt set points and references, with
the rotor speeds the plant reported (``rotor_state``), to the core controller and compare with
the recorded commands, bit for bit (ROS-free)."""

from __future__ import annotations

import json
from dataclasses import dataclass

import numpy as np

from ..config import RunConfig, run_config_from_dict
from ..core.controller import control_step
from ..core.references import RefSample
from ..graph.messages import observation_from_odom
from .reader import BagError, Flight, read_flight


@dataclass(frozen=True)
class ReplayCheck:
    steps: int
    mismatches: int
    max_abs_diff: float

    @property
    def exact(self) -> bool:
        return self.mismatches == 0


def bag_run_config(f: Flight) -> RunConfig:
    meta = f.metadata.get("tiltrotor", {})
    if "run_config" not in meta:
        raise BagError(f"{f.path}: bag holds no run configuration (metadata 'tiltrotor')")
    return run_config_from_dict(json.loads(meta["run_config"]))


def replay_controller(bag: str, cfg: RunConfig | None = None) -> ReplayCheck:
    """Recompute every step's command from the recorded inputs; count mismatches (bit-exact)."""
    f = read_flight(bag)
    cfg = cfg or bag_run_config(f)
    ctl, vehicle = cfg.controller, cfg.vehicle
    mismatches, worst = 0, 0.0
    steps = 0
    for i, raw in enumerate(f.raw_odom):
        if (
            np.isnan(f.rotor_cmd[i, 0])
            or np.isnan(f.tilt_setpoint[i, 0])
            or np.isnan(f.reference[i, 0, 0])
        ):
            continue  # an incomplete last step of a truncated bag
        if np.isnan(f.rotor_speed[i, 0]):
            continue
        alpha, rate = tuple(f.tilt_setpoint[i]), tuple(f.tilt_setpoint_rate[i])
        _, obs = observation_from_odom(raw, tuple(f.rotor_speed[i]), alpha)
        axes = tuple(tuple(float(v) for v in f.reference[i, a]) for a in range(4))
        out = control_step(obs, alpha, rate, RefSample(*axes), ctl, vehicle)
        diff = float(np.max(np.abs(np.array(out.rotor_cmd) - f.rotor_cmd[i])))
        steps += 1
        if diff != 0.0:
            mismatches += 1
            worst = max(worst, diff)
    return ReplayCheck(steps, mismatches, worst)
