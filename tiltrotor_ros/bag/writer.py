"""Write a rosbag2 bag directory (``metadata.yaml`` + one ``.mcap``) the way rosbag2's MCAP
storage does: profile ``ros2``; ``ros2msg`` schemas with the full dependency text; ``cdr``
messages; channel metadata ``offered_qos_profiles`` and ``topic_type_hash``; a ``rosbag2``
metadata record; log time = publish time = the message's stamp; chunked (zstd), indexed, with a
summary. ROS-free: the recorder node and the in-process engine both use it.

Memory stays bounded: messages go to the current chunk (``chunk_size`` bytes) and are flushed
with it; only per-channel counts and the chunk index grow with the flight.
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from msgs_schema import contract as C
from msgs_schema.definitions import TYPE_HASHES
from msgs_schema.msgdef import schema_text

from .. import __version__

ROS_DISTRO = "jazzy"
ROSBAG2_VERSION = 9


class BagExistsError(FileExistsError):
    pass


@dataclass
class _Channel:
    id: int
    topic: str
    type: str
    qos: str
    count: int = 0


def _yaml(obj: Any, indent: int = 0) -> str:
    """A tiny block-YAML emitter (dicts, lists, str, int, float, bool, None)."""
    pad = " " * indent
    if isinstance(obj, dict):
        if not obj:
            return "{}"
        lines = []
        for k, v in obj.items():
            if isinstance(v, dict | list) and v:
                lines.append(f"{pad}{k}:\n{_yaml(v, indent + 2)}")
            else:
                lines.append(f"{pad}{k}: {_yaml(v, 0)}")
        return "\n".join(lines)
    if isinstance(obj, list):
        if not obj:
            return "[]"
        out = []
        for v in obj:
            body = _yaml(v, indent + 2)
            out.append(
                f"{pad}- {body.lstrip()}" if isinstance(v, dict | list) else f"{pad}- {_yaml(v, 0)}"
            )
        return "\n".join(out)
    if obj is None:
        return "~"
    if isinstance(obj, bool):
        return "true" if obj else "false"
    if isinstance(obj, int | float):
        return repr(obj)
    return json.dumps(str(obj))  # a JSON string is a valid YAML double-quoted scalar


@dataclass
class BagWriter:
    """Open with ``BagWriter.create(dir)``; ``write(topic, stamp_ns, cdr_bytes)``; ``close()``."""

    path: Path
    namespace: str = C.DEFAULT_NAMESPACE
    chunk_size: int = 1 << 20
    run_metadata: dict[str, str] = field(default_factory=dict)
    _channels: dict[str, _Channel] = field(default_factory=dict)
    _first: int | None = None
    _last: int = 0
    _closed: bool = False

    @classmethod
    def create(cls, path: str | Path, namespace: str = C.DEFAULT_NAMESPACE, overwrite: bool = False,
               chunk_size: int = 1 << 20, run_metadata: dict[str, str] | None = None) -> BagWriter:  # fmt: skip
        p = Path(path)
        if p.exists() and any(p.iterdir()) and not overwrite:
            raise BagExistsError(
                f"{p}: bag directory exists and is not empty (choose another --bag path)"
            )
        p.mkdir(parents=True, exist_ok=True)
        for old in p.glob("*.mcap"):
            old.unlink()
        w = cls(
            path=p,
            namespace=namespace,
            chunk_size=chunk_size,
            run_metadata=dict(run_metadata or {}),
        )
        w._open()
        return w

    @property
    def mcap_path(self) -> Path:
        return self.path / f"{self.path.name}_0.mcap"

    def _open(self) -> None:
        self._stream = open(self.mcap_path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(
            self._stream, chunk_size=self.chunk_size, compression=CompressionType.ZSTD
        )
        self._writer.start(profile="ros2", library=f"tiltrotor_ros {__version__} (mcap-python)")
        schemas: dict[str, int] = {}
        for t in C.TOPICS:
            if t.type not in schemas:
                schemas[t.type] = self._writer.register_schema(
                    name=t.type, encoding="ros2msg", data=schema_text(t.type).encode()
                )
            topic = C.resolve(t.name, self.namespace)
            qos = C.qos_yaml(t.qos)
            cid = self._writer.register_channel(
                topic=topic, message_encoding="cdr", schema_id=schemas[t.type],
                metadata={"offered_qos_profiles": qos, "topic_type_hash": TYPE_HASHES[t.type]},
            )  # fmt: skip
            self._channels[topic] = _Channel(cid, topic, t.type, qos)
        self._write_metadata_yaml()  # a bag cut short still has one (with the counts at start)

    def topics(self) -> list[str]:
        return list(self._channels)

    def write(self, topic: str, stamp_ns: int, data: bytes) -> None:
        ch = self._channels[topic]
        self._writer.add_message(
            ch.id, log_time=stamp_ns, data=data, publish_time=stamp_ns, sequence=ch.count
        )
        ch.count += 1
        if self._first is None:
            self._first = stamp_ns
        self._last = max(self._last, stamp_ns)

    def count(self, topic: str) -> int:
        return self._channels[topic].count

    def counts(self) -> dict[str, int]:
        return {t: c.count for t, c in self._channels.items()}

    def _info(self) -> dict[str, Any]:
        start = self._first or 0
        duration = self._last - start if self._first is not None else 0
        total = sum(c.count for c in self._channels.values())
        fname = self.mcap_path.name
        return {
            "version": ROSBAG2_VERSION,
            "storage_identifier": "mcap",
            "duration": {"nanoseconds": duration},
            "starting_time": {"nanoseconds_since_epoch": start},
            "message_count": total,
            "topics_with_message_count": [
                {
                    "topic_metadata": {
                        "name": c.topic,
                        "type": c.type,
                        "serialization_format": "cdr",
                        "offered_qos_profiles": c.qos,
                        "type_description_hash": TYPE_HASHES[c.type],
                    },
                    "message_count": c.count,
                }
                for c in self._channels.values()
            ],
            "compression_format": "",
            "compression_mode": "",
            "relative_file_paths": [fname],
            "files": [
                {
                    "path": fname,
                    "starting_time": {"nanoseconds_since_epoch": start},
                    "duration": {"nanoseconds": duration},
                    "message_count": total,
                }
            ],
            "custom_data": dict(self.run_metadata) or None,
            "ros_distro": ROS_DISTRO,
        }

    def _write_metadata_yaml(self) -> None:
        text = "rosbag2_bagfile_information:\n" + _yaml(self._info(), 2) + "\n"
        tmp = self.path / "metadata.yaml.tmp"
        tmp.write_text(text)
        os.replace(tmp, self.path / "metadata.yaml")

    def close(self) -> None:
        """Finish the MCAP (summary, footer) and write ``metadata.yaml``. Idempotent."""
        if self._closed:
            return
        self._closed = True
        info = "rosbag2_bagfile_information:\n" + _yaml(self._info(), 2) + "\n"
        self._writer.add_metadata("rosbag2", {"serialized_metadata": info})
        if self.run_metadata:
            self._writer.add_metadata("tiltrotor", dict(self.run_metadata))
        self._writer.finish()
        self._stream.close()
        self._write_metadata_yaml()
