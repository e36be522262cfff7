"""A node's ``/diagnostics`` publisher: its ``graph.diagnostics.Health`` on the wire.

``Monitor(node, kind, params, timing)`` is made first in a node's constructor (``node.monitor``),
so that every endpoint the node then makes through ``contract_publisher`` and
``contract_subscription`` is counted. Reports go out:

* lockstep: when the flight's stamp reaches the next whole period (``at``: after each odometry
  message the node handles; the plant at each step it begins), stamped with that stamp, once
  the node's start-up gate is open (it waits for it as a flight's first publication does: a
  report before could be lost to a recorder whose reader has not matched this writer yet);
* free-running: from a loop of its own on the host clock (``loop()``, which the node adds to
  the loops its ``FreeRunner`` runs), stamped with the host clock.
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.node import Node

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..graph.diagnostics import Health
from ..graph.loop import LoopClock
from ..graph.parameters import options_from
from .common import msg_type, qos_profile
from .free import Loop, host_ns


class Monitor:
    def __init__(self, node: Node, kind: str, params: dict[str, Any], timing: str) -> None:
        options = options_from(kind, params).diagnostics
        self.node = node
        self.health = Health(node.get_fully_qualified_name(), timing, options)
        self.timing = timing
        # Made even when reports are off (period 0): a recorder waits for every node's writer.
        t = C.topic(C.DIAGNOSTICS, timing)
        self.pub = node.create_publisher(msg_type(t.type), t.name, qos_profile(t.qos))
        self.active = True  # (a managed node sets it with its state)
        node.monitor = self  # type: ignore[attr-defined]

    def at(self, stamp_ns: int) -> None:
        """Lockstep: the flight is at ``stamp_ns`` (an odometry handled, a step begun): a report
        when that reaches the next one's stamp."""
        if self.health.due(stamp_ns):
            self.report(stamp_ns)

    def report(self, stamp_ns: int) -> None:
        """Publish a report stamped ``stamp_ns``, once the node's start-up gate is open (it
        waits as the node's first publication of a flight does)."""
        gate = getattr(self.node, "gate", None)
        if gate is not None:
            gate.wait()
        self.pub.publish(M.diagnostic_array(stamp_ns, [self.health.status()]))
        self.health.reported_at(stamp_ns)

    def rearm(self) -> None:
        self.health.rearm()

    # -- free-running ---------------------------------------------------------------------
    def loop(self) -> list[Loop]:
        """The reporting loop for a free-running node's ``loops`` (none when reports are off)."""
        if self.timing != "free" or not self.health.enabled:
            return []
        clock = LoopClock(self.health.options.diagnostics_period_s, name="diagnostics")
        clock.start(time.monotonic() + clock.period)
        return [Loop("diagnostics", lambda index: self._report_free(), clock, priority=9)]

    def timer(self) -> None:
        """Free-running, for a node without loops of its own (the recorder): the reports on an
        rclpy timer of the host clock instead."""
        if self.timing == "free" and self.health.enabled:
            self.node.create_timer(self.health.options.diagnostics_period_s, self._report_free)

    def _report_free(self) -> None:
        self.pub.publish(M.diagnostic_array(host_ns(), [self.health.status()]))
