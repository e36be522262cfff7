"""Recover a bag cut short (recorder killed): rewrite every complete message into a finalized
MCAP (with summary and footer) and a fresh ``metadata.yaml``, so that any reader, rosbags
included, opens it. The cut original is kept beside it as ``*.mcap.truncated``."""

from __future__ import annotations

import os
from pathlib import Path

from mcap.records import Channel, Message, Metadata

from msgs_schema import contract as C

from .reader import MAGIC, BagError, mcap_file, scan_records
from .writer import BagWriter


def needs_recovery(path: str | Path) -> bool:
    """True when the MCAP does not end with the closing magic (it was cut short)."""
    f = mcap_file(path)
    with open(f, "rb") as fh:
        fh.seek(0, os.SEEK_END)
        size = fh.tell()
        if size < 2 * len(MAGIC):
            return True
        fh.seek(size - len(MAGIC))
        return fh.read() != MAGIC


def recover(path: str | Path) -> dict[str, int]:
    """Rewrite a truncated bag in place; returns the message count per topic kept."""
    src = mcap_file(path)
    bag_dir = src.parent
    gen, _ = scan_records(src)
    channels: dict[int, str] = {}
    messages: list[tuple[str, int, bytes]] = []
    run_meta: dict[str, str] = {}
    for rec in gen:
        if isinstance(rec, Channel):
            channels[rec.id] = rec.topic
        elif isinstance(rec, Message) and rec.channel_id in channels:
            messages.append((channels[rec.channel_id], rec.log_time, bytes(rec.data)))
        elif isinstance(rec, Metadata) and rec.name == "tiltrotor":
            run_meta = dict(rec.metadata)
    odom = [t for t in channels.values() if t.endswith("/" + C.ODOM)]
    if not odom:
        raise BagError(f"{src}: nothing to recover (no odom channel)")
    namespace = odom[0][: -len("/" + C.ODOM)] or "/"
    kept = src.with_name(src.name + ".truncated")
    os.replace(src, kept)
    (bag_dir / "metadata.yaml").unlink(missing_ok=True)
    tmp_dir = bag_dir.with_name(bag_dir.name + ".recovering")
    writer = BagWriter.create(tmp_dir, namespace=namespace, overwrite=True,
                              run_metadata={**run_meta, "recovered_from": kept.name})  # fmt: skip
    known = set(writer.topics())
    for topic, stamp, data in messages:
        if topic in known:
            writer.write(topic, stamp, data)
    writer.close()
    counts = writer.counts()
    # Move the finalized files into the bag directory under the original name.
    os.replace(writer.mcap_path, src)
    text = (tmp_dir / "metadata.yaml").read_text().replace(writer.mcap_path.name, src.name)
    (bag_dir / "metadata.yaml").write_text(text)
    for p in tmp_dir.iterdir():
        p.unlink()
    tmp_dir.rmdir()
    return counts
