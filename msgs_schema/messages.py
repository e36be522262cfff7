"""Core values <-> CDR bytes of the contract's messages (ROS-free, one code path for every node,
the recorder, the in-process bag writer and the reader).

Nodes publish these bytes with rclpy's serialized publish and read them from raw
subscriptions, so the graph and the engine carry bit-identical messages.
"""

from __future__ import annotations

from collections.abc import Sequence
from functools import cache
from typing import Any

from . import cdr
from .contract import (
    BODY_FRAME,
    REFERENCE_AXES,
    ROTOR_JOINTS,
    STATUS_FIELDS,
    TILT_JOINTS,
    WORLD_FRAME,
)

CLOCK_T = "rosgraph_msgs/msg/Clock"
ODOM_T = "nav_msgs/msg/Odometry"
JOINT_STATE_T = "sensor_msgs/msg/JointState"
TRAJECTORY_T = "trajectory_msgs/msg/JointTrajectory"
NS = 1_000_000_000

Vec = Sequence[float]


def split_stamp(stamp_ns: int) -> tuple[int, int]:
    """(sec, nanosec) of an integer-nanosecond stamp (non-negative)."""
    return stamp_ns // NS, stamp_ns % NS


def join_stamp(sec: int, nanosec: int) -> int:
    return sec * NS + nanosec


def _header(frame: str = "") -> dict[str, Any]:
    return {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame}


def _joint_state(
    names: Sequence[str], frame: str = "", velocity: bool = True, effort: bool = True
) -> dict[str, Any]:
    n = len(names)
    return {"header": _header(frame), "name": list(names), "position": [0.0] * n,
            "velocity": [0.0] * n if velocity else [], "effort": [0.0] * n if effort else []}  # fmt: skip


STAMP = ["header.stamp.sec", "header.stamp.nanosec"]


def _paths(field: str, n: int) -> list[str]:
    return [f"{field}[{i}]" for i in range(n)]


class _Codec:
    """A template and its packer/unpacker for one message layout."""

    def __init__(self, type_name: str, prototype: dict[str, Any], paths: list[str]) -> None:
        self.template = cdr.Template(type_name, prototype)
        self.type_name = type_name
        self.pack = self.template.packer(paths)
        self.unpack = self.template.unpacker(paths)


@cache
def _codecs() -> dict[str, _Codec]:
    js8 = _joint_state((*ROTOR_JOINTS, *TILT_JOINTS))
    js_tilt = _joint_state(TILT_JOINTS, effort=False)
    js_cmd = _joint_state(ROTOR_JOINTS)
    js_status = _joint_state(STATUS_FIELDS, velocity=False, effort=False)
    odom = {
        "header": _header(WORLD_FRAME),
        "child_frame_id": BODY_FRAME,
        "pose": {"pose": {"position": {"x": 0.0, "y": 0.0, "z": 0.0},
                          "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0}},
                 "covariance": [0.0] * 36},
        "twist": {"twist": {"linear": {"x": 0.0, "y": 0.0, "z": 0.0},
                            "angular": {"x": 0.0, "y": 0.0, "z": 0.0}},
                  "covariance": [0.0] * 36},
    }  # fmt: skip
    odom_paths = [
        *STAMP,
        "pose.pose.position.x", "pose.pose.position.y", "pose.pose.position.z",
        "pose.pose.orientation.w", "pose.pose.orientation.x", "pose.pose.orientation.y",
        "pose.pose.orientation.z", "twist.twist.linear.x", "twist.twist.linear.y",
        "twist.twist.linear.z", "twist.twist.angular.x", "twist.twist.angular.y",
        "twist.twist.angular.z",
    ]  # fmt: skip
    traj = {
        "header": _header(WORLD_FRAME),
        "joint_names": list(REFERENCE_AXES),
        "points": [{"positions": [0.0] * 4, "velocities": [0.0] * 4, "accelerations": [0.0] * 4,
                    "effort": [0.0] * 4, "time_from_start": {"sec": 0, "nanosec": 0}}],
    }  # fmt: skip
    traj_paths = STAMP + [
        f"points[0].{f}[{i}]"
        for i in range(4)
        for f in ("positions", "velocities", "accelerations", "effort")
    ]
    return {
        "clock": _Codec(CLOCK_T, {"clock": {"sec": 0, "nanosec": 0}}, ["clock.sec", "clock.nanosec"]),
        "odom": _Codec(ODOM_T, odom, odom_paths),
        "rotor_state": _Codec(
            JOINT_STATE_T, js8, STAMP + _paths("position", 8) + _paths("velocity", 8) + _paths("effort", 8)
        ),
        "tilt_setpoint": _Codec(JOINT_STATE_T, js_tilt, STAMP + _paths("position", 4) + _paths("velocity", 4)),
        "rotor_cmd": _Codec(JOINT_STATE_T, js_cmd, STAMP + _paths("velocity", 4) + _paths("effort", 4)),
        "controller_status": _Codec(JOINT_STATE_T, js_status, STAMP + _paths("position", len(STATUS_FIELDS))),
        "reference": _Codec(TRAJECTORY_T, traj, traj_paths),
    }  # fmt: skip


# ---- encoders ---------------------------------------------------------------------------


def clock(stamp_ns: int) -> bytes:
    return _codecs()["clock"].pack(*split_stamp(stamp_ns))


def odom(
    stamp_ns: int, position: Vec, orientation_wxyz: Vec, velocity_body: Vec, rates_body: Vec
) -> bytes:
    """Odometry: pose in ``world``, twist in ``base_link`` (REP-105)."""
    return _codecs()["odom"].pack(
        *split_stamp(stamp_ns), *position, *orientation_wxyz, *velocity_body, *rates_body
    )


def rotor_state(
    stamp_ns: int, rotor_speed: Vec, rotor_accel: Vec, tilt: Vec, tilt_rate: Vec
) -> bytes:
    z = (0.0,) * 4
    return _codecs()["rotor_state"].pack(
        *split_stamp(stamp_ns), *z, *tilt, *rotor_speed, *tilt_rate, *rotor_accel, *z
    )


def tilt_setpoint(stamp_ns: int, alpha: Vec, alpha_dot: Vec) -> bytes:
    return _codecs()["tilt_setpoint"].pack(*split_stamp(stamp_ns), *alpha, *alpha_dot)


def rotor_cmd(stamp_ns: int, speed: Vec, accel: Vec) -> bytes:
    return _codecs()["rotor_cmd"].pack(*split_stamp(stamp_ns), *speed, *accel)


def controller_status(stamp_ns: int, values: Vec) -> bytes:
    return _codecs()["controller_status"].pack(*split_stamp(stamp_ns), *values)


def reference(stamp_ns: int, axes: Sequence[Vec]) -> bytes:
    """``axes`` = (x, y, z, yaw), each (value, 1st, 2nd, 3rd derivative)."""
    flat = [axes[i][k] for i in range(4) for k in range(4)]
    return _codecs()["reference"].pack(*split_stamp(stamp_ns), *flat)


# ---- decoders ---------------------------------------------------------------------------


def stamp_of(data: bytes | memoryview) -> int:
    """Header stamp [ns] of any contract message (the header is the first field) or a Clock."""
    r = cdr._Reader(data)
    return join_stamp(r.take("<i", 4), r.take("<I", 4))


def _fast_or_generic(key: str, data: bytes | memoryview) -> tuple[Any, ...] | None:
    c = _codecs()[key]
    return c.unpack(data) if c.template.matches(data) else None


def decode_odom(
    data: bytes | memoryview,
) -> tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, position, orientation (w, x, y, z), velocity_body, rates_body)."""
    v = _fast_or_generic("odom", data)
    if v is None:
        d = cdr.decode(ODOM_T, data)
        p, o = d["pose"]["pose"]["position"], d["pose"]["pose"]["orientation"]
        lin, ang = d["twist"]["twist"]["linear"], d["twist"]["twist"]["angular"]
        v = (d["header"]["stamp"]["sec"], d["header"]["stamp"]["nanosec"], p["x"], p["y"], p["z"],
             o["w"], o["x"], o["y"], o["z"], lin["x"], lin["y"], lin["z"], ang["x"], ang["y"], ang["z"])  # fmt: skip
    return join_stamp(v[0], v[1]), tuple(v[2:5]), tuple(v[5:9]), tuple(v[9:12]), tuple(v[12:15])


def decode_joint_state(
    data: bytes | memoryview, names: Sequence[str]
) -> tuple[int, dict[str, tuple[float, float, float]]]:
    """(stamp_ns, {name: (position, velocity, effort)}) for the requested ``names`` (missing
    velocity/effort arrays read as NaN). Raises CdrError if a name is absent."""
    d = cdr.decode(JOINT_STATE_T, data)
    nan = float("nan")
    index = {n: i for i, n in enumerate(d["name"])}
    out = {}
    for n in names:
        if n not in index:
            raise cdr.CdrError(f"joint {n!r} missing from JointState")
        i = index[n]
        pos = d["position"][i] if i < len(d["position"]) else nan
        vel = d["velocity"][i] if i < len(d["velocity"]) else nan
        eff = d["effort"][i] if i < len(d["effort"]) else nan
        out[n] = (pos, vel, eff)
    return join_stamp(d["header"]["stamp"]["sec"], d["header"]["stamp"]["nanosec"]), out


def decode_tilt_setpoint(
    data: bytes | memoryview,
) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    v = _fast_or_generic("tilt_setpoint", data)
    if v is not None:
        return join_stamp(v[0], v[1]), tuple(v[2:6]), tuple(v[6:10])
    stamp, j = decode_joint_state(data, TILT_JOINTS)
    return stamp, tuple(j[n][0] for n in TILT_JOINTS), tuple(j[n][1] for n in TILT_JOINTS)


def decode_rotor_cmd(data: bytes | memoryview) -> tuple[int, tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, commanded speeds, accelerations)."""
    v = _fast_or_generic("rotor_cmd", data)
    if v is not None:
        return join_stamp(v[0], v[1]), tuple(v[2:6]), tuple(v[6:10])
    stamp, j = decode_joint_state(data, ROTOR_JOINTS)
    return stamp, tuple(j[n][1] for n in ROTOR_JOINTS), tuple(j[n][2] for n in ROTOR_JOINTS)


def decode_reference(
    data: bytes | memoryview,
) -> tuple[int, tuple[tuple[float, float, float, float], ...]]:
    """(stamp_ns, (x, y, z, yaw) each (value, 1st, 2nd, 3rd derivative))."""
    v = _fast_or_generic("reference", data)
    if v is not None:
        flat = v[2:]
        return join_stamp(v[0], v[1]), tuple(tuple(flat[4 * i : 4 * i + 4]) for i in range(4))  # type: ignore[misc]
    d = cdr.decode(TRAJECTORY_T, data)
    names = d["joint_names"]
    if not d["points"]:
        raise cdr.CdrError("reference has no trajectory point")
    pt = d["points"][0]
    axes = []
    for a in REFERENCE_AXES:
        if a not in names:
            raise cdr.CdrError(f"reference axis {a!r} missing")
        i = names.index(a)
        axes.append(tuple(float(pt[f][i]) if i < len(pt[f]) else 0.0
                          for f in ("positions", "velocities", "accelerations", "effort")))  # fmt: skip
    return join_stamp(d["header"]["stamp"]["sec"], d["header"]["stamp"]["nanosec"]), tuple(axes)  # type: ignore[return-value]


def decode_rotor_state(
    data: bytes | memoryview,
) -> tuple[int, tuple[float, ...], tuple[float, ...], tuple[float, ...]]:
    """(stamp_ns, rotor speeds, tilt, tilt rate)."""
    stamp, j = decode_joint_state(data, (*ROTOR_JOINTS, *TILT_JOINTS))
    return (stamp, tuple(j[n][1] for n in ROTOR_JOINTS), tuple(j[n][0] for n in TILT_JOINTS),
            tuple(j[n][1] for n in TILT_JOINTS))  # fmt: skip


def decode_status(data: bytes | memoryview) -> tuple[int, dict[str, float]]:
    stamp, j = decode_joint_state(data, STATUS_FIELDS)
    return stamp, {k: v[0] for k, v in j.items()}
