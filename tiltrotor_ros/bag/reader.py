"""Read a flight back from a bag (a rosbag2 directory or a bare ``.mcap``), without ROS.

A bag cut short (no summary, a partial last chunk) is read up to its last complete record and
marked ``truncated``. A missing, foreign or corrupt file, or one without the topics the
evaluation needs, raises ``BagError`` with a one-line message.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Header, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from msgs_schema import contract as C
from msgs_schema import messages as M
from msgs_schema.cdr import CdrError

MAGIC = b"\x89MCAP0\r\n"


class BagError(ValueError):
    """A bag that cannot be evaluated; the message is one line."""


@dataclass
class Flight:
    """Time histories from a bag, one row per stamp of ``odom`` (seconds, SI units)."""

    path: Path
    truncated: bool
    counts: dict[str, int]
    t: np.ndarray
    position: np.ndarray
    orientation: np.ndarray
    velocity_body: np.ndarray
    rates_body: np.ndarray
    reference: np.ndarray  # [N, 4 axes (x, y, z, yaw), 4 derivatives]; NaN where missing
    rotor_speed: np.ndarray  # from rotor_state [N, 4]; NaN where missing
    tilt: np.ndarray
    tilt_rate: np.ndarray
    rotor_cmd: np.ndarray
    tilt_setpoint: np.ndarray  # from tilt_setpoint [N, 4] rad
    tilt_setpoint_rate: np.ndarray  # [N, 4] rad/s
    status: dict[str, np.ndarray] = field(default_factory=dict)
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    raw_odom: list[bytes] = field(default_factory=list, repr=False)

    @property
    def steps(self) -> int:
        return len(self.t)


def mcap_file(path: str | Path) -> Path:
    p = Path(path)
    if not p.exists():
        raise BagError(f"{p}: no such bag")
    if p.is_dir():
        files = sorted(p.glob("*.mcap"))
        if not files:
            raise BagError(f"{p}: directory holds no .mcap file")
        return files[0]
    return p


def scan_records(path: Path):
    """Yield MCAP records; sets the returned flag when the file ends early."""
    state = {"truncated": False}

    def gen():
        with open(path, "rb") as f:
            head = f.read(len(MAGIC))
            if head != MAGIC:
                raise BagError(f"{path}: not an MCAP file")
            f.seek(0)
            reader = StreamReader(f, skip_magic=False)
            try:
                yield from reader.records
            except (McapError, struct.error, EOFError, ValueError) as exc:
                state["truncated"] = True
                state["error"] = str(exc)
            except Exception as exc:  # zstd / lz4 errors on a cut chunk
                state["truncated"] = True
                state["error"] = f"{type(exc).__name__}: {exc}"

    return gen(), state


def _find(channels: dict[int, tuple[str, str]], name: str) -> list[int]:
    """Channel ids carrying contract topic ``name`` (any namespace) with the contract's type."""
    want = C.TOPIC_BY_NAME[name].type
    suffix = name if name.startswith("/") else "/" + name
    return [cid for cid, (topic, typ) in channels.items() if topic.endswith(suffix) and typ == want]


def read_flight(path: str | Path) -> Flight:
    file = mcap_file(path)
    gen, state = scan_records(file)
    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    by_channel: dict[int, list[tuple[int, bytes]]] = {}
    metadata: dict[str, dict[str, str]] = {}
    profile = None
    try:
        for rec in gen:
            if isinstance(rec, Header):
                profile = rec.profile
            elif isinstance(rec, Schema):
                schemas[rec.id] = rec.name
            elif isinstance(rec, Channel):
                channels[rec.id] = (rec.topic, schemas.get(rec.schema_id, ""))
            elif isinstance(rec, Message):
                by_channel.setdefault(rec.channel_id, []).append((rec.log_time, rec.data))
            elif isinstance(rec, Metadata):
                metadata[rec.name] = dict(rec.metadata)
    except OSError as exc:
        raise BagError(f"{file}: cannot read ({exc})") from None
    if profile is None:
        raise BagError(f"{file}: corrupt MCAP (no header record)")
    if profile != "ros2":
        raise BagError(f"{file}: MCAP profile {profile!r} is not 'ros2'")
    counts = {channels[c][0]: len(v) for c, v in by_channel.items()}
    for c in channels:
        counts.setdefault(channels[c][0], 0)

    def messages(name: str) -> list[tuple[int, bytes]]:
        out: list[tuple[int, bytes]] = []
        for cid in _find(channels, name):
            out.extend(by_channel.get(cid, []))
        return out

    missing = [n for n in C.REQUIRED_FOR_EVAL if not messages(n)]
    if missing:
        raise BagError(f"{file}: bag has no messages on required topic(s) {', '.join(missing)}")
    try:
        odom = sorted(((*M.decode_odom(d), d) for _, d in messages(C.ODOM)), key=lambda r: r[0])
        stamps = np.array([r[0] for r in odom], dtype=np.int64)
        index = {s: i for i, s in enumerate(stamps.tolist())}
        n = len(stamps)
        ref = np.full((n, 4, 4), np.nan)
        for _, d in messages(C.REFERENCE):
            s, axes = M.decode_reference(d)
            if s in index:
                ref[index[s]] = axes
        rs, tilt, trate = (np.full((n, 4), np.nan) for _ in range(3))
        for _, d in messages(C.ROTOR_STATE):
            s, w, a, ad = M.decode_rotor_state(d)
            if s in index:
                i = index[s]
                rs[i], tilt[i], trate[i] = w, a, ad
        tsp, tsr = np.full((n, 4), np.nan), np.full((n, 4), np.nan)
        for _, d in messages(C.TILT_SETPOINT):
            s, a, ad = M.decode_tilt_setpoint(d)
            if s in index:
                tsp[index[s]], tsr[index[s]] = a, ad
        cmd = np.full((n, 4), np.nan)
        for _, d in messages(C.ROTOR_CMD):
            s, w, _ = M.decode_rotor_cmd(d)
            if s in index:
                cmd[index[s]] = w
        status = {k: np.full(n, np.nan) for k in C.STATUS_FIELDS}
        for _, d in messages(C.CONTROLLER_STATUS):
            s, vals = M.decode_status(d)
            if s in index:
                for k, v in vals.items():
                    status[k][index[s]] = v
    except CdrError as exc:
        raise BagError(f"{file}: corrupt message ({exc})") from None
    return Flight(
        path=file, truncated=state["truncated"], counts=counts, t=stamps / 1e9,
        position=np.array([r[1] for r in odom]), orientation=np.array([r[2] for r in odom]),
        velocity_body=np.array([r[3] for r in odom]), rates_body=np.array([r[4] for r in odom]),
        reference=ref, rotor_speed=rs, tilt=tilt, tilt_rate=trate, rotor_cmd=cmd, tilt_setpoint=tsp,
        tilt_setpoint_rate=tsr, status=status,
        metadata=metadata, raw_odom=[r[5] for r in odom],
    )  # fmt: skip
