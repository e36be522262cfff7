"""The newest values of each input a free-running node holds, for a zero-order hold (ROS-free).

A flight-stack loop does not wait for a message matched by stamp: it uses the newest value it
has of each input and watches its age. Values are kept by stamp (best-effort transports may
reorder; a stamp held already is ignored), so a consumer takes the newest value stamped at or
before the time it needs (``at``) and judges its age on the message's stamp against its clock (as
PX4 judges offboard set points): every stamp of a free-running flight comes from one clock
(docs: Explanation, *Free-running timing*).
"""

from __future__ import annotations

import bisect
from typing import Any


class Held:
    """The newest ``keep`` values of one input by stamp, for a zero-order hold: ``at(t)`` is the
    newest stamped at or before t (else the oldest, newer than wanted; None when empty)."""

    def __init__(self, keep: int = 64) -> None:
        self.keep = keep
        self.stamps: list[int] = []
        self.values: list[Any] = []

    def put(self, stamp: int, value: Any) -> bool:
        """Add a value (a stamp held already is ignored); False when it was."""
        st = self.stamps
        if st and stamp <= st[-1]:
            i = bisect.bisect_left(st, stamp)
            if i < len(st) and st[i] == stamp:
                return False
            st.insert(i, stamp)
            self.values.insert(i, value)
        else:
            st.append(stamp)
            self.values.append(value)
        if len(st) > self.keep:
            del st[0], self.values[0]
        return True

    def at(self, t_ns: int) -> tuple[int, Any] | None:
        st = self.stamps
        if not st:
            return None
        i = bisect.bisect_right(st, t_ns) - 1
        i = max(i, 0)
        return st[i], self.values[i]

    def before(self, t_ns: int) -> tuple[int, Any] | None:
        """The newest stamped strictly before ``t_ns`` (None when there is none)."""
        i = bisect.bisect_left(self.stamps, t_ns) - 1
        return (self.stamps[i], self.values[i]) if i >= 0 else None

    def newest(self) -> tuple[int, Any] | None:
        return (self.stamps[-1], self.values[-1]) if self.stamps else None

    def clear(self) -> None:
        self.stamps.clear()
        self.values.clear()

    def __len__(self) -> int:
        return len(self.stamps)
