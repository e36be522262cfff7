"""Bag playback: republish a recorded flight (with its ``/clock``) so live tools can watch it.

Playback is paced by the wall clock at ``rate`` times real time: it is a viewer, not part of any
data path. Messages go out as recorded (serialized), with each contract topic's QoS.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import rclpy
from mcap.reader import make_reader

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..bag.reader import BagError, mcap_file
from .common import msg_type, qos_profile, ros_env_defaults


def play(bag: str | Path, rate: float = 1.0, domain_id: int | None = None,
         progress: Callable[[float, float], None] | None = None) -> int:  # fmt: skip
    """Publish every message of ``bag`` in log-time order; returns the number published."""
    ros_env_defaults()
    path = mcap_file(bag)
    context = rclpy.Context()
    rclpy.init(context=context, domain_id=domain_id)
    node = rclpy.create_node("player", context=context)
    published = 0
    try:
        with open(path, "rb") as f:
            reader = make_reader(f)
            try:
                summary = reader.get_summary()
            except Exception as exc:
                raise BagError(f"{path}: cannot play a bag without a summary ({exc})") from None
            if summary is None:
                raise BagError(f"{path}: cannot play a bag without a summary")
            stats = summary.statistics
            t0 = stats.message_start_time if stats else 0
            t1 = stats.message_end_time if stats else 0
            pubs = {}
            for cid, ch in summary.channels.items():
                typ = summary.schemas[ch.schema_id].name
                name = ch.topic.rsplit("/", 1)[-1] if ch.topic != C.CLOCK else C.CLOCK
                qos = C.TOPIC_BY_NAME[name].qos if name in C.TOPIC_BY_NAME else C.HANDSHAKE_QOS
                pubs[cid] = node.create_publisher(msg_type(typ), ch.topic, qos_profile(qos))
            has_clock = any(ch.topic == C.CLOCK for ch in summary.channels.values())
            clock_pub = (
                None
                if has_clock
                else node.create_publisher(msg_type("rosgraph_msgs/msg/Clock"), C.CLOCK, 10)
            )
            time.sleep(1.0)  # let live tools discover the publishers
            start = time.monotonic()
            last_clock = -1
            for _, channel, message in reader.iter_messages(log_time_order=True):
                due = start + (message.log_time - t0) / 1e9 / rate
                delay = due - time.monotonic()
                if delay > 0:
                    time.sleep(delay)
                if clock_pub is not None and message.log_time != last_clock:
                    clock_pub.publish(M.clock(message.log_time))
                    last_clock = message.log_time
                pubs[channel.id].publish(bytes(message.data))
                published += 1
                if progress and published % 1000 == 0:
                    progress((message.log_time - t0) / 1e9, (t1 - t0) / 1e9)
    finally:
        node.destroy_node()
        rclpy.shutdown(context=context)
    return published
