"""Configuration of one run: gait, reference, controller, plant, duration."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ..core.controller import ControllerConfig
from ..core.integrators import INTEGRATORS
from ..core.metrics import SUP_START_S
from ..core.params import INITIAL_ROTOR_SPEED, VehicleParams
from ..core.references import REFERENCES, Reference, make_reference
from ..core.timebase import DEFAULT_DT_NS, steps_for
from ..gaits import Gait, GaitTable, load_gait, load_gait_file
from ..gaits.schedule import MAX_PERIOD_S, MIN_PERIOD_S

MAX_STEPS = 5_000_000  # histories of ~320 bytes per step stay under ~2 GB


@dataclass(frozen=True)
class RunConfig:
    """One flight. ``gait`` is a shipped gait name; ``gait_file`` (a path) overrides it.
    ``scale`` n means 1/n (eq. (16)); None takes the gait's default (the paper's scale).
    ``duration_s`` [s]; ``dt_ns`` the step [ns]; ``integrator`` ``bs3`` (ode3) or ``rk4``;
    ``sup_start_s`` the start of the metric's supremum (eq. (21))."""

    gait: str = "trot"
    period_s: float = 1.0
    scale: int | None = None
    reference: str = "line"
    duration_s: float = 40.0
    gait_file: str | None = None
    controller: ControllerConfig = field(default_factory=ControllerConfig)
    vehicle: VehicleParams = field(default_factory=VehicleParams)
    integrator: str = "bs3"
    dt_ns: int = DEFAULT_DT_NS
    initial_rotor_speed: float = INITIAL_ROTOR_SPEED
    sup_start_s: float = SUP_START_S

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and MIN_PERIOD_S <= self.period_s <= MAX_PERIOD_S):
            raise ValueError(
                f"period must be > 0 s (between {MIN_PERIOD_S:g} and {MAX_PERIOD_S:g}), got {self.period_s!r}"
            )
        if self.scale is not None and (
            isinstance(self.scale, bool) or not isinstance(self.scale, int) or self.scale < 1
        ):
            raise ValueError(f"scale must be an integer n >= 1 (meaning 1/n), got {self.scale!r}")
        if not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise ValueError(f"duration must be > 0 s, got {self.duration_s!r}")
        if not (isinstance(self.dt_ns, int) and self.dt_ns > 0):
            raise ValueError(f"dt_ns must be a positive integer, got {self.dt_ns!r}")
        if self.duration_s * 1e9 / self.dt_ns > MAX_STEPS:
            raise ValueError(
                f"duration {self.duration_s:g} s is more than {MAX_STEPS} steps "
                f"({MAX_STEPS * self.dt_ns / 1e9:g} s), the most kept in memory"
            )
        if self.reference not in REFERENCES:
            raise ValueError(
                f"unknown reference {self.reference!r}; choose one of {', '.join(REFERENCES)}"
            )
        if self.integrator not in INTEGRATORS:
            raise ValueError(
                f"unknown integrator {self.integrator!r}; choose one of {', '.join(INTEGRATORS)}"
            )
        if self.steps < 1:
            raise ValueError(f"duration {self.duration_s!r} s is shorter than one step")
        if self.controller.dt * 1e9 != self.dt_ns and round(self.controller.dt * 1e9) != self.dt_ns:
            raise ValueError("controller.dt must equal dt_ns")

    @property
    def steps(self) -> int:
        return steps_for(self.duration_s, self.dt_ns)

    def gait_table(self) -> GaitTable:
        return load_gait_file(self.gait_file) if self.gait_file else load_gait(self.gait)

    def make_gait(self) -> Gait:
        table = self.gait_table()
        return Gait(
            table, self.period_s, self.scale if self.scale is not None else table.default_scale
        )

    def make_reference(self) -> Reference:
        return make_reference(self.reference)


def run_config_from_dict(d: dict) -> RunConfig:
    """Rebuild a RunConfig from ``dataclasses.asdict`` output (e.g. a bag's ``run_config``);
    unknown keys are ignored."""
    from ..core.controller import PositionGains
    from ..core.gains import GainTable

    c = dict(d.get("controller", {}))
    if "gains" in c:
        c["gains"] = GainTable(**{k: tuple(v) for k, v in c["gains"].items()})
    if "position" in c:
        c["position"] = PositionGains(**c["position"])
    ctl_fields = set(ControllerConfig.__dataclass_fields__)
    v = dict(d.get("vehicle", {}))
    if "inertia" in v:
        v["inertia"] = tuple(v["inertia"])
    veh_fields = set(VehicleParams.__dataclass_fields__)
    top = {
        k: val
        for k, val in d.items()
        if k in RunConfig.__dataclass_fields__ and k not in ("controller", "vehicle")
    }
    return RunConfig(
        **top,
        controller=ControllerConfig(**{k: val for k, val in c.items() if k in ctl_fields}),
        vehicle=VehicleParams(**{k: val for k, val in v.items() if k in veh_fields}),
    )


def config_record(cfg: RunConfig, **extra: object) -> dict:
    """What a bag stores as ``tiltrotor/run_config``: the configuration (``asdict``), the gait
    table's text and the versions; ``run_config_from_dict`` reads it back."""
    import sys
    from dataclasses import asdict
    from pathlib import Path

    from .. import __version__

    d = asdict(cfg)
    table = cfg.gait_table()
    d["gait_table_toml"] = Path(table.path).read_text() if table.path else ""
    d["tiltrotor_ros_version"] = __version__
    d["python"] = sys.version.split()[0]
    d.update(extra)
    return d
