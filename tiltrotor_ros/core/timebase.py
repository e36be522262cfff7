"""Simulated time. Stamps are integer nanoseconds (as on the wire); every float time used in the
data path is derived from them by the same function, so the engine and the node graph compute
bit-identical times."""

from __future__ import annotations

DEFAULT_DT_NS = 1_000_000  # 1 ms: the paper's ode3 step [paper, Section 5]


def time_of(stamp_ns: int) -> float:
    """Seconds of an integer-nanosecond stamp."""
    return stamp_ns / 1e9


def stamp_of_step(k: int, dt_ns: int = DEFAULT_DT_NS) -> int:
    """Stamp [ns] of step k."""
    return k * dt_ns


def steps_for(duration_s: float, dt_ns: int = DEFAULT_DT_NS) -> int:
    """Number of steps that cover ``duration_s`` (rounded to the nearest step)."""
    return round(duration_s * 1e9 / dt_ns)
