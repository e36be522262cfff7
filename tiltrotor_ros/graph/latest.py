"""The latest value of each input a free-running node holds, and how old it is (ROS-free).

A flight-stack loop does not wait for a message matched by stamp: it uses the newest value it
has of each input and watches its age. Age is judged on the message's stamp against the node's
clock (as PX4 judges offboard set points), which works because every stamp of a free-running
flight comes from one clock (README, *Free-running timing*). An older message arriving after a
newer one (best-effort transports may reorder) is counted and dropped.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any


@dataclass
class Latest:
    """One input: the newest value, its stamp and when it arrived [ns, the node's clock]."""

    name: str
    value: Any = None
    stamp_ns: int | None = None
    received_ns: int | None = None
    count: int = 0  # values taken
    reordered: int = 0  # values dropped for arriving after a newer one
    fresh: bool = False  # a value arrived since the last ``take``

    def put(self, value: Any, stamp_ns: int, received_ns: int) -> bool:
        """Keep ``value`` unless it is older than the one held; True when kept."""
        if self.stamp_ns is not None and stamp_ns < self.stamp_ns:
            self.reordered += 1
            return False
        self.value, self.stamp_ns, self.received_ns = value, stamp_ns, received_ns
        self.count += 1
        self.fresh = True
        return True

    def take(self) -> Any:
        """The value, marking it seen (``fresh`` goes False until the next ``put``)."""
        self.fresh = False
        return self.value

    def age_s(self, now_ns: int) -> float:
        """Seconds from its stamp to ``now_ns`` (inf while there is none)."""
        return math.inf if self.stamp_ns is None else (now_ns - self.stamp_ns) / 1e9

    def clear(self) -> None:
        self.value = self.stamp_ns = self.received_ns = None
        self.fresh = False
