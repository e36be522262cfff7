"""Which stamps a time-only node (gait scheduler, reference generator) answers a step with."""

from __future__ import annotations

from typing import Any


class Lookahead:
    """With ``lookahead_steps`` = 0: the step's own stamp. With W > 0: every stamp not answered
    yet up to W steps after the step's, never past the flight's last step, so the controller and
    the plant find these messages already waiting when their step begins. Each stamp is answered
    once, in order, with no gaps (a node that handles only some steps still answers them all);
    ``reset`` (when the plant goes away) prepares for a new flight from t = 0."""

    def __init__(self, p: dict[str, Any]) -> None:
        self.ahead = int(p["lookahead_steps"])
        if self.ahead < 0:
            raise ValueError(f"lookahead_steps={self.ahead}: must be >= 0")
        self.step = int(p["step_ns"])
        if self.ahead and self.step <= 0:
            raise ValueError(f"step_ns={self.step}: must be > 0 with lookahead_steps > 0")
        if int(p["steps"]) < 0:
            raise ValueError(f"steps={p['steps']}: must be >= 0 (0: unbounded)")
        self.end = int(p["steps"]) * self.step  # first stamp not flown (0: unbounded)
        self.last: int | None = None

    def reset(self) -> None:
        """Forget what was answered: a new flight (the plant restarted) starts at t = 0."""
        self.last = None

    def stamps(self, stamp: int) -> list[int]:
        if not self.ahead:
            return [stamp]
        first = stamp if self.last is None else self.last + self.step
        stop = stamp + self.ahead * self.step
        if self.end:
            stop = min(stop, self.end - self.step)
        out = list(range(first, stop + 1, self.step))
        if out:
            self.last = out[-1]
        return out
