"""Free-running timing (``timing: free``): who triggers a step when no node waits for another.

In lockstep a node steps when its stamp-matched inputs are in; here each node has loops on the
steady clock (``graph.loop.LoopClock``: ``next += period``, missed cycles skipped and counted)
and callbacks that only keep the newest value of each input. ``FreeRunner`` runs the loops of
the nodes it hosts (one in a process of its own, all of them in the container) on their shared
executor: it waits on the executor until the earliest deadline, so messages are taken as they
arrive, lets each node react to what a batch of messages brought (``after_messages``: the
controller computes once per new odometry), and runs each loop's cycle when it is due. The
nodes' lockstep paths are untouched: the difference per node is this one place.

Time: stamps come from the host's clock (``host_ns``: ROS time without sim time, the system
clock every node on the machine shares); loops sleep on the steady clock. The flight's t = 0 is
announced by the plant (``flight_start``) on the host clock; ``steady_of`` converts it.
"""

from __future__ import annotations

import contextlib
import ctypes
import gc
import math
import os
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from typing import Any, Protocol

import rclpy

from ..graph.loop import LoopClock

PR_SET_TIMERSLACK = 29
TIMER_SLACK_NS = 1000  # wake within ~1 us of a deadline, not the kernel's default 50 us


def host_ns() -> int:
    """The host clock [ns]: the time base of a free-running flight's stamps."""
    return time.time_ns()


def steady_of(host_t_ns: int) -> float:
    """The steady clock's reading [s] at host time ``host_t_ns``."""
    return time.monotonic() + (host_t_ns - time.time_ns()) / 1e9


# Fast DDS's shared-memory transport blocks a sender while a stopped (SIGSTOP) or frozen peer's
# port is health-checked (seen here: a controller stalled up to 1 s while the reference
# generator was stopped; eProsima/Fast-DDS#6535). A free-running node must not wait for a peer,
# so the orchestrator runs them on UDP (loopback) only; a node started by hand is told so.
TRANSPORTS_ENV = "FASTDDS_BUILTIN_TRANSPORTS"
FREE_TRANSPORTS = "UDPv4"


def warn_shared_memory(node: Any) -> None:
    """One warning when a free-running node runs on Fast DDS with shared memory enabled."""
    rmw = os.environ.get("RMW_IMPLEMENTATION", "rmw_fastrtps_cpp")
    if "fastrtps" in rmw and os.environ.get(TRANSPORTS_ENV, "") != FREE_TRANSPORTS:
        node.get_logger().warning(
            f"free-running on Fast DDS with its shared-memory transport: a stopped or frozen peer "
            f"can stall this node's sends; set {TRANSPORTS_ENV}={FREE_TRANSPORTS} (tiltrotor fly "
            f"--timing free does)"
        )


def tighten_timer_slack() -> None:
    """Ask Linux for 1 us timer slack (a loop at 1 kHz wakes late by the slack, 50 us by default)."""
    with contextlib.suppress(OSError, AttributeError):
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_TIMERSLACK, TIMER_SLACK_NS, 0, 0, 0)


def freeze_heap() -> None:
    """Collect once, then move every object alive into the collector's permanent generation
    (``gc.freeze``), so that no later collection walks them. A node's start-up leaves ~130,000
    objects (numba, LLVM, rclpy); a full collection of them takes 23-77 ms here (measured at
    start-up), which during a flight would be 23-77 cycles of a 1 kHz loop lost at once. What the
    loops allocate afterwards is still collected as usual, in a heap a small fraction of that
    size."""
    gc.collect()
    gc.freeze()


def _threads() -> list[int]:
    try:
        return [int(t) for t in os.listdir("/proc/self/task")]
    except OSError:  # not Linux
        return []


@contextlib.contextmanager
def realtime(priority: int, warn: Callable[[str], None]) -> Iterator[bool]:
    """While the block runs, every thread of the process on ``SCHED_FIFO`` at ``priority``
    (1-99; 0: unchanged), as ros2_control's controller manager (priority 50) and PX4 run their
    loops: the loop wakes at its deadline and the middleware's receive threads hand a message
    over as it arrives, ahead of any ordinary process. (Measured, 30 s flights under a 60 %
    stress-ng load on both cores, ``bench/deploy.py``: the process layout's plant kept 93.5 % of
    its cycles on time without, 100 % with; the container's 95.5 % and 99.75 %.) Threads started
    inside the block inherit it. Afterwards every thread is put back on the policy it had (new
    ones on the default scheduler): the teardown runs as any process's. Without the right
    (CAP_SYS_NICE or an rtprio limit) one ``warn`` line and the default scheduler. Yields whether
    it took effect."""
    if priority <= 0 or not hasattr(os, "sched_setscheduler"):
        yield False
        return
    saved: dict[int, tuple[int, os.sched_param]] = {}
    applied = True
    try:
        for tid in _threads():
            with contextlib.suppress(ProcessLookupError):  # (a thread that ended meanwhile)
                saved[tid] = (os.sched_getscheduler(tid), os.sched_getparam(tid))
                os.sched_setscheduler(tid, os.SCHED_FIFO, os.sched_param(priority))
    except OSError as exc:
        applied = False
        warn(f"realtime_priority {priority}: SCHED_FIFO refused ({exc.strerror}; it needs "
             "CAP_SYS_NICE or an rtprio limit, ulimit -r): the loops run on the default scheduler")
    try:
        yield applied
    finally:
        for tid in _threads():
            policy, param = saved.get(tid, (os.SCHED_OTHER, os.sched_param(0)))
            with contextlib.suppress(OSError):
                os.sched_setscheduler(tid, policy, param)


def _warn(text: str) -> None:
    print(f"[WARN] {text}", file=sys.stderr, flush=True)


@dataclass
class Loop:
    """One fixed-rate loop of a node: its clock (None until it starts: a time-only node starts
    when the flight's t = 0 is known) and what a cycle does (``tick(index)``). With ``drain``,
    the messages waiting are taken just before each cycle (the plant applies the newest
    command)."""

    name: str
    tick: Callable[[int], None]
    clock: LoopClock | None = None
    drain: bool = False
    priority: int = 1  # of loops due at once, the lowest runs first (the plant: 0)


class FreeNode(Protocol):
    loops: list[Loop]

    def after_messages(self) -> None: ...


@dataclass
class FreeRunner:
    """Runs the loops of ``nodes`` on ``executor`` until ``until()`` (or shutdown): waits on the
    executor for messages (each callback keeps the newest value) until the earliest deadline
    (with 1 us timer slack), then runs the due loops' cycles, the plant's first (a loop with
    ``drain`` takes what arrived since the last wake-up first); after every wake-up each node's
    ``after_messages``."""

    executor: Any
    nodes: list[Any]
    warn: Callable[[str], None] = _warn
    max_wait_s: float = 0.05
    drain_after_s: float = 50e-6  # a drain before a cycle unless messages were taken this recently
    wakeups: int = field(default=0)
    _taken: float = field(default=-math.inf)

    def _take(self, timeout_s: float) -> None:
        self.executor.spin_once(timeout_sec=timeout_s)
        self.wakeups += 1
        self._taken = time.monotonic()
        for node in self.nodes:
            node.after_messages()

    def _next(self) -> tuple[Loop | None, float]:
        due: Loop | None = None
        wait = math.inf
        for node in self.nodes:
            for loop in node.loops:
                if loop.clock is None:
                    continue
                r = loop.clock.remaining()
                if due is None or r < wait - 1e-9 or (
                    abs(r - wait) <= 1e-9 and loop.priority < due.priority
                ):
                    due, wait = loop, r
        return due, wait

    def run(self, until: Callable[[], bool]) -> None:
        """The loops until ``until()``, on ``SCHED_FIFO`` when a hosted node asks for it (its
        ``realtime_priority``; the highest of them)."""
        tighten_timer_slack()
        freeze_heap()
        priority = max((int(getattr(n, "realtime_priority", 0)) for n in self.nodes), default=0)
        with realtime(priority, self.warn):
            self._run(until)

    def _run(self, until: Callable[[], bool]) -> None:
        self._taken = -math.inf
        while rclpy.ok() and not until():
            due, wait = self._next()
            if due is None or wait > 0:
                # each wake-up costs a wait set (~50-200 us here): wait for messages up to the
                # deadline itself, not to a margin before it
                self._take(min(wait, self.max_wait_s) if due else self.max_wait_s)
                continue
            # every loop due now, by priority (the plant first), each once
            ready = sorted((lp for n in self.nodes for lp in n.loops
                            if lp.clock is not None and lp.clock.remaining() <= 0),
                           key=lambda lp: lp.priority)  # fmt: skip
            for loop in ready:
                clock = loop.clock
                if clock is None or clock.remaining() > 0:
                    continue
                index = clock.begin()  # the cycle begins: its lateness is measured here
                if loop.drain and time.monotonic() - self._taken > self.drain_after_s:
                    self._take(0.0)  # what arrived since the last wake-up (the newest command)
                loop.tick(index)
                clock.end()
