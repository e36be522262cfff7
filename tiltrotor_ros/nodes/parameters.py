"""The nodes' ROS parameters: names, defaults, descriptions, and the mapping to and from the
core's configuration objects. ROS-free, so the orchestrator and tests can use it without rclpy.

Every run parameter of every node is listed here; nodes declare exactly these (with a
descriptor carrying the description and, where one exists, the allowed values), and build the
same config objects the in-process engine builds.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ..core.controller import ControllerConfig, PositionGains
from ..core.decouplers import DECOUPLERS
from ..core.gains import READINGS, GainTable
from ..core.integrators import INTEGRATORS
from ..core.params import INITIAL_ROTOR_SPEED, VehicleParams
from ..core.references import REFERENCES
from ..core.timebase import DEFAULT_DT_NS
from ..engine.config import RunConfig
from ..gaits import GAIT_NAMES


@dataclass(frozen=True)
class Param:
    name: str
    default: Any
    description: str
    choices: tuple[str, ...] = ()


_V = VehicleParams()
VEHICLE = (
    Param("mass_kg", _V.mass_kg, "total mass m [kg] (paper)"),
    Param("arm_m", _V.arm_m, "arm length L [m] (paper)"),
    Param("gravity", _V.gravity, "gravitational acceleration g [m/s^2] (paper)"),
    Param("kf", _V.kf, "thrust coefficient K_f [N s^2/rad^2] (paper)"),
    Param("km", _V.km, "drag-torque coefficient K_m [N m s^2/rad^2] (paper)"),
    Param("inertia", list(_V.inertia), "diagonal of I_B [kg m^2] (paper)"),
    Param("gyroscopic", _V.gyroscopic, "add -I^-1 (w x I w) to eq. (4) (paper: false)"),
)
_C = ControllerConfig()
COMMON = (
    Param("step_ns", DEFAULT_DT_NS, "simulation and control step [ns] (paper: 1 ms)"),
    Param("initial_rotor_speed", INITIAL_ROTOR_SPEED, "|omega| at t = 0 [rad/s] (paper: 300)"),
)

# The gait scheduler and the reference generator depend on time only, so they may answer step k
# with the messages of steps up to k+W as well: the controller and the plant then find them
# waiting, and these nodes (like the recorder) can wake in batches instead of once per message.
EXECUTORS = ("direct", "single", "events")  # TILTROTOR_EXECUTOR; see nodes/executor.py
PIPELINED_LOOKAHEAD_STEPS = 50  # what ``tiltrotor fly`` uses (50 ms of simulated time ahead)
PIPELINED_BATCH_S = 0.005  # ... and how often the time-only nodes and the recorder wake
BATCH = Param("batch_period_s", 0.0, "sleep this many wall seconds after each wake-up, so "
              "queued messages are taken in batches (0: wake per message)")  # fmt: skip
NICE = Param("niceness", 0, "add this to the process's nice value at start (off the lockstep's "
             "critical path: let the plant and the controller run first on a busy machine)")  # fmt: skip
PIPELINED_NICENESS = 5
PIPELINE = (
    Param("lookahead_steps", 0, "answer odom(k) with every stamp up to step k+W (0: only k)"),
    Param("step_ns", DEFAULT_DT_NS, "step [ns], for the lookahead stamps"),
    Param("steps", 0, "number of steps of the flight: no lookahead past the last (0: unbounded)"),
    BATCH,
    NICE,
)

NODE_PARAMS: dict[str, tuple[Param, ...]] = {
    "sim_node": (
        Param("duration_s", 40.0, "simulated seconds to fly (steps = duration / step)"),
        Param("integrator", "bs3", "fixed-step integrator: bs3 (ode3, paper) or rk4", tuple(INTEGRATORS)),
        Param("peers", "gait_scheduler,reference_generator,controller",
              "comma-separated nodes whose endpoints must be matched before step 0 (add 'recorder' to wait for it)"),
        Param("watchdog_timeout_s", 10.0, "wall seconds to wait for a step's rotor_cmd / tilt_setpoint"),
        Param("startup_timeout_s", 60.0, "wall seconds to wait for the peers to appear"),
        *COMMON,
        *VEHICLE,
    ),
    "gait_scheduler": (
        *PIPELINE,
        Param("gait", "trot", "shipped gait", GAIT_NAMES),
        Param("gait_file", "", "gait table file (TOML); overrides 'gait' when set"),
        Param("period_s", 1.0, "gait period [s]"),
        Param("scale", 0, "scale tilt angles by 1/scale; 0 = the paper's scale for the gait"),
    ),
    "reference_generator": (
        *PIPELINE,
        Param("reference", "line", "reference trajectory (paper: line eq. 19, circle eq. 20)", REFERENCES),
    ),
    "controller": (
        Param("decoupler", _C.decoupler, "attitude-position decoupler", DECOUPLERS),
        Param("gains_reading", _C.reading, "how the (A2)-(A4) table is read", READINGS),
        Param("gains_k1", list(_C.gains.k1), "K1 of (A2), order phi, theta, psi, Z"),
        Param("gains_k2", list(_C.gains.k2), "K2 of (A3)"),
        Param("gains_k3", list(_C.gains.k3), "K3 of (A4)"),
        Param("kp", _C.position.kp, "outer-loop position gain [1/s^2] (assumption)"),
        Param("kd", _C.position.kd, "outer-loop velocity gain [1/s] (assumption)"),
        Param("attitude_ff", _C.attitude_ff, "feed-forward of the attitude references' rate", ("none", "rate")),
        Param("tilt_rate_ff", _C.tilt_rate_ff, "add the alpha-dot terms eq. (8) drops to Ma"),
        Param("max_tilt_ref_rad", _C.max_tilt_ref_rad, "clip of |phi_r|, |theta_r| [rad]"),
        Param("singular_threshold", _C.singular_threshold, "normalized |det Dbar| below which the guard engages"),
        Param("damping", _C.damping, "damped-least-squares lambda of the guard"),
        Param("omega_min", _C.omega_min, "smallest commanded |omega| [rad/s]"),
        Param("omega_max", _C.omega_max, "largest commanded |omega| [rad/s]"),
        *COMMON,
        *VEHICLE,
    ),
    "recorder": (
        Param("bag", "bags/flight", "bag directory to write (rosbag2 layout: metadata.yaml + .mcap)"),
        Param("expected_steps", 0,
              "finish by itself once every handshake topic holds this many messages (0: until SIGINT)"),
        Param("run_config", "", "JSON of the run configuration, stored in the bag's metadata"),
        Param("chunk_size", 1 << 20, "MCAP chunk size [bytes]"),
        Param("batch_period_s", PIPELINED_BATCH_S, BATCH.description),
        NICE,
    ),
}  # fmt: skip


def values(node: str, overrides: dict[str, Any] | None = None) -> dict[str, Any]:
    """Defaults of a node's parameters, updated with ``overrides``."""
    out = {p.name: p.default for p in NODE_PARAMS[node]}
    for k, v in (overrides or {}).items():
        if k not in out:
            raise KeyError(f"{node} has no parameter {k!r}")
        out[k] = v
    return out


def vehicle_from(p: dict[str, Any]) -> VehicleParams:
    return VehicleParams(
        mass_kg=float(p["mass_kg"]), arm_m=float(p["arm_m"]), gravity=float(p["gravity"]),
        kf=float(p["kf"]), km=float(p["km"]), inertia=tuple(float(v) for v in p["inertia"]),  # type: ignore[arg-type]
        gyroscopic=bool(p["gyroscopic"]),
    )  # fmt: skip


def controller_from(p: dict[str, Any]) -> ControllerConfig:
    return ControllerConfig(
        decoupler=p["decoupler"],
        reading=p["gains_reading"],
        gains=GainTable(*(tuple(float(v) for v in p[f"gains_k{i}"]) for i in (1, 2, 3))),  # type: ignore[arg-type]
        position=PositionGains(kp=float(p["kp"]), kd=float(p["kd"])),
        attitude_ff=p["attitude_ff"],
        tilt_rate_ff=bool(p["tilt_rate_ff"]),
        max_tilt_ref_rad=float(p["max_tilt_ref_rad"]),
        singular_threshold=float(p["singular_threshold"]),
        damping=float(p["damping"]),
        omega_min=float(p["omega_min"]),
        omega_max=float(p["omega_max"]),
        dt=int(p["step_ns"]) / 1e9,
    )


def _vehicle_values(v: VehicleParams) -> dict[str, Any]:
    return {"mass_kg": v.mass_kg, "arm_m": v.arm_m, "gravity": v.gravity, "kf": v.kf, "km": v.km,
            "inertia": list(v.inertia), "gyroscopic": v.gyroscopic}  # fmt: skip


def from_run_config(
    cfg: RunConfig, bag: str = "", peers: list[str] | None = None, lookahead: bool = False
) -> dict[str, dict[str, Any]]:
    """Every node's parameters for flying ``cfg`` through the graph (the engine's twin); with
    ``lookahead`` the time-only nodes run ``PIPELINED_LOOKAHEAD_STEPS`` ahead and, with the
    recorder, wake every ``PIPELINED_BATCH_S`` (results are the same either way)."""
    c = cfg.controller
    common = {"step_ns": cfg.dt_ns, "initial_rotor_speed": cfg.initial_rotor_speed}
    vehicle = _vehicle_values(cfg.vehicle)
    nice = PIPELINED_NICENESS if lookahead else 0
    pipeline = {"lookahead_steps": PIPELINED_LOOKAHEAD_STEPS if lookahead else 0,
                "step_ns": cfg.dt_ns, "steps": cfg.steps,
                "batch_period_s": PIPELINED_BATCH_S if lookahead else 0.0, "niceness": nice}  # fmt: skip
    out = {
        "sim_node": values("sim_node", {"duration_s": cfg.duration_s, "integrator": cfg.integrator,
                                        **common, **vehicle,
                                        **({"peers": ",".join(peers)} if peers is not None else {})}),
        "gait_scheduler": values("gait_scheduler", {**pipeline, "gait": cfg.gait, "gait_file": cfg.gait_file or "",
                                                    "period_s": cfg.period_s, "scale": cfg.scale or 0}),
        "reference_generator": values("reference_generator", {**pipeline, "reference": cfg.reference}),
        "controller": values("controller", {
            "decoupler": c.decoupler, "gains_reading": c.reading, "gains_k1": list(c.gains.k1),
            "gains_k2": list(c.gains.k2), "gains_k3": list(c.gains.k3), "kp": c.position.kp,
            "kd": c.position.kd, "attitude_ff": c.attitude_ff, "tilt_rate_ff": c.tilt_rate_ff,
            "max_tilt_ref_rad": c.max_tilt_ref_rad, "singular_threshold": c.singular_threshold,
            "damping": c.damping, "omega_min": c.omega_min, "omega_max": c.omega_max,
            **common, **vehicle}),
        "recorder": values("recorder", {"bag": bag, "expected_steps": cfg.steps, "niceness": nice}),
    }  # fmt: skip
    return out


def _yaml_scalar(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return (
            repr(float(v))
            if v == v and abs(v) != float("inf")
            else (".nan" if v != v else ("-.inf" if v < 0 else ".inf"))
        )
    s = str(v).replace("\\", "\\\\").replace('"', '\\"')
    return f'"{s}"'


def _yaml_value(v: Any) -> str:
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_yaml_scalar(x) for x in v) + "]"
    return _yaml_scalar(v)


def params_yaml(node_params: dict[str, dict[str, Any]], namespace: str) -> str:
    """A ``--params-file`` YAML for the given nodes (keys are fully qualified node names)."""
    ns = namespace.rstrip("/")
    lines = []
    for node, params in node_params.items():
        lines.append(f"{ns}/{node}:")
        lines.append("  ros__parameters:")
        # The data path takes time from the messages' stamps; the plant publishes /clock for
        # tools. Off, no node keeps a /clock subscription of its own (one per node per step).
        lines.append("    use_sim_time: false")
        for k, v in params.items():
            lines.append(f"    {k}: {_yaml_value(v)}")
    return "\n".join(lines) + "\n"


EXAMPLE_HEADER = """\
# Example parameters for every node of the graph (the defaults). Use with
#   ros2 run tiltrotor_ros <node> --ros-args -r __ns:=/tiltrotor --params-file config/example_params.yaml
# Generated (a test keeps it current): python -m tiltrotor_ros.nodes.parameters > config/example_params.yaml
"""


def example_yaml() -> str:
    """The shipped ``config/example_params.yaml``: every node's defaults."""
    return EXAMPLE_HEADER + params_yaml(
        from_run_config(RunConfig(), bag="bags/flight"), "/tiltrotor"
    )


if __name__ == "__main__":
    print(example_yaml(), end="")
