"""Core values <-> contract messages, shared by the nodes and the in-process bag writer (ROS-free).

The in-process engine records exactly the bytes the nodes publish, through these functions."""

from __future__ import annotations

from collections.abc import Sequence

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.controller import SINGULAR, ControlOutput
from ..core.plant import Observation
from ..core.references import Reference, RefSample


def status_values(out: ControlOutput) -> tuple[float, ...]:
    """The controller_status vector in the order of ``contract.STATUS_FIELDS``."""
    return (
        out.det, out.det_normalized, float(out.status), 1.0 if out.status & SINGULAR else 0.0,
        *out.attitude_ref, out.z_ref, *out.lateral_force, *out.accel_cmd,
    )  # fmt: skip


def reference_axes(ref: Reference | RefSample, t: float | None = None) -> tuple:
    """(x, y, z, yaw), each (value, 1st, 2nd, 3rd derivative), of a reference (sampled at t)."""
    s = ref if isinstance(ref, RefSample) else ref.sample(t)  # type: ignore[arg-type]
    return (s.x, s.y, s.z, s.yaw)


def observation_from_odom(
    data: bytes, rotor_speeds: Sequence[float], tilt: Sequence[float]
) -> tuple[int, Observation]:
    """(stamp, Observation) from an odom message plus the rotor speeds and tilt of the step."""
    stamp, pos, quat, vb, rates = M.decode_odom(data)
    return stamp, Observation(pos, quat, vb, rates, tuple(rotor_speeds), tuple(tilt))  # type: ignore[arg-type]


def odom_message(stamp: int, obs: Observation) -> bytes:
    """The plant's odometry of an observation (pose in world, twist in base_link)."""
    return M.odom(stamp, obs.position, obs.orientation, obs.velocity_body, obs.rates_body)


def rotor_state_message(stamp: int, rotor_speeds: Sequence[float], rotor_cmd: Sequence[float],
                        alpha: Sequence[float], alpha_dot: Sequence[float], dt: float) -> bytes:  # fmt: skip
    """What the plant applies over the step: speeds at the stamp, the ramp rate to the command,
    the tilt set point."""
    accel = [(c - o) / dt for c, o in zip(rotor_cmd, rotor_speeds, strict=True)]
    return M.rotor_state(stamp, rotor_speeds, accel, alpha, alpha_dot)


def step_messages(stamp: int, obs: Observation, alpha: Sequence[float], alpha_dot: Sequence[float],
                  ref: RefSample, out: ControlOutput, dt: float) -> list[tuple[str, bytes]]:  # fmt: skip
    """Every contract message of one step, as the graph publishes them (topic, CDR bytes)."""
    return [
        (C.CLOCK, M.clock(stamp)),
        (C.ODOM, odom_message(stamp, obs)),
        (C.TILT_SETPOINT, M.tilt_setpoint(stamp, alpha, alpha_dot)),
        (C.REFERENCE, M.reference(stamp, reference_axes(ref))),
        (C.ROTOR_CMD, M.rotor_cmd(stamp, out.rotor_cmd, out.rotor_accel)),
        (C.CONTROLLER_STATUS, M.controller_status(stamp, status_values(out))),
        (
            C.ROTOR_STATE,
            rotor_state_message(stamp, obs.rotor_speeds, out.rotor_cmd, alpha, alpha_dot, dt),
        ),
    ]
