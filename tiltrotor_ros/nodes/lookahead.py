"""Which stamps a time-only node (gait scheduler, reference generator) answers a step with."""

from __future__ import annotations

from typing import Any


class Lookahead:
    """With lookahead off: the step's own stamp. On: also the next step's, each stamp once,
    never past the flight's last step."""

    def __init__(self, p: dict[str, Any]) -> None:
        self.on = bool(p["lookahead"])
        self.step = int(p["step_ns"])
        self.end = int(p["steps"]) * self.step  # first stamp not flown (0: unbounded)
        self.last = -1

    def stamps(self, stamp: int) -> list[int]:
        if not self.on:
            return [stamp]
        out = [
            s
            for s in (stamp, stamp + self.step)
            if s > self.last and (self.end == 0 or s < self.end)
        ]
        if out:
            self.last = out[-1]
        return out
