"""The nodes' executor: subscriptions served straight from one rcl wait set.

rclpy's ``SingleThreadedExecutor`` rebuilds its wait set, allocates a timeout timer and wraps each
callback in a task on every ``spin_once``, and runs one callback per wake-up. At 1 kHz lockstep
with ~14 message takes per step that bookkeeping, not the model or the middleware, is where the
graph's time went (measured: ~0.8 ms of CPU per step in the gait scheduler, whose own work is
a few tens of microseconds). ``DirectExecutor`` keeps rclpy's semantics for everything but
subscriptions:

- each ``spin_once`` waits on the nodes' subscriptions and the executor's and SIGINT guard
  conditions, then takes every message that is ready (in arrival order per topic) and calls the
  subscription's callback with it, as rclpy would (raw subscriptions get the serialized bytes);
- services (parameters), timers and QoS events still go through rclpy's own path, served at
  least every ``SERVICE_PERIOD_S`` wall seconds, so ``ros2 param`` and friends keep working;
- the subscription list is refreshed on ``add_node``, at each of those passes, and when a
  subscription turns out destroyed (one created later waits at most that period; its messages
  queue meanwhile).

Selectable: ``TILTROTOR_EXECUTOR=direct`` (default) or ``single`` (rclpy's
SingleThreadedExecutor). (rclpy's experimental EventsExecutor left raw subscriptions unserved
here, so it is not offered.) Callbacks are the same functions in every case, so results do not
depend on the choice.

The DirectExecutor uses rclpy internals (``RCLPY_INTERNALS``), tested with rclpy 7.1 (Jazzy);
pyproject.toml pins that range, and ``check_internals`` refuses to start, naming what is
missing, on an rclpy without them (``TILTROTOR_EXECUTOR=single`` still works there).
"""

from __future__ import annotations

import time
from typing import Any

from rclpy.exceptions import InvalidHandle
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
from rclpy.subscription import Subscription

from ..graph.parameters import EXECUTORS

MAX_TAKES_PER_WAKE = 64  # per subscription, so one busy topic cannot starve the others
TESTED_RCLPY = "7.1"
# What DirectExecutor reaches into (checked by check_internals before it starts; a
# subscription's private _callback_type when it is first served).
RCLPY_INTERNALS = (
    "rclpy_implementation.WaitSet", "Executor._context", "Executor._guard", "Executor._sigint_gc",
    "Executor._is_shutdown", "Context.handle", "Subscription._callback_type",
)  # fmt: skip


def check_internals(executor: Any) -> None:
    """Raise RuntimeError naming every rclpy internal the DirectExecutor needs and lacks."""
    import rclpy

    missing = [f"Executor.{a}" for a in ("_context", "_guard", "_sigint_gc", "_is_shutdown")
               if not hasattr(executor, a)]  # fmt: skip
    if hasattr(executor, "_context") and not hasattr(executor._context, "handle"):
        missing.append("Context.handle")
    if not hasattr(_rclpy, "WaitSet"):
        missing.append("rclpy_implementation.WaitSet")
    if not hasattr(getattr(Subscription, "CallbackType", None), "WithMessageInfo"):
        missing.append("Subscription.CallbackType.WithMessageInfo")
    if missing:
        raise RuntimeError(
            f"rclpy {getattr(rclpy, '__version__', '?')} lacks what the direct executor uses "
            f"({', '.join(missing)}); it was tested with rclpy {TESTED_RCLPY}: use "
            "TILTROTOR_EXECUTOR=single (fly --executor single)"
        )


def _callback_type(s: Any) -> Any:
    try:
        return s._callback_type
    except AttributeError:
        raise RuntimeError(
            f"this rclpy's Subscription has no _callback_type (the direct executor was tested with "
            f"rclpy {TESTED_RCLPY}): use TILTROTOR_EXECUTOR=single"
        ) from None


class DirectExecutor(SingleThreadedExecutor):
    SERVICE_PERIOD_S = 0.1
    drains = True  # each spin_once takes what is queued, up to MAX_TAKES_PER_WAKE per subscription

    def __init__(self, *, context: Any = None, takes: int = MAX_TAKES_PER_WAKE) -> None:
        """``takes``: messages taken per ready subscription and wake-up; 1 suits a lockstep
        (the wait set is level-triggered: what stays queued makes the next wait return at once,
        and no take comes back empty), more suits a node that wakes for batches."""
        super().__init__(context=context)
        check_internals(self)
        self.takes = takes
        self._key: tuple[int, ...] | None = None
        self._wait_set: Any = None
        self._subs: list[tuple[Any, Any, bool, Any, bool]] = []
        self._by_pointer: dict[int, tuple[Any, Any, bool, Any, bool]] = {}
        self._next_service = 0.0

    def add_node(self, node: Any) -> bool:
        added = super().add_node(node)
        self._refresh()
        return added

    def _refresh(self) -> None:
        subs = [s for n in self.get_nodes() for s in n.subscriptions]
        key = tuple(id(s) for s in subs)
        if key == self._key:
            return
        self._key = key
        self._subs = [
            (
                s.handle,
                s.msg_type,
                s.raw,
                s.callback,
                _callback_type(s) is Subscription.CallbackType.WithMessageInfo,
            )
            for s in subs
        ]
        self._by_pointer = {e[0].pointer: e for e in self._subs}
        self._wait_set = _rclpy.WaitSet(len(subs), 2, 0, 0, 0, 0, self._context.handle)

    def _fill(self) -> Any:
        ws = self._wait_set
        ws.clear_entities()
        for handle, *_ in self._subs:
            ws.add_subscription(handle)
        ws.add_guard_condition(self._guard.handle)
        ws.add_guard_condition(self._sigint_gc.handle)
        return ws

    def spin_once(self, timeout_sec: float | None = None) -> None:
        now = time.monotonic()
        if now >= self._next_service:
            self._next_service = now + self.SERVICE_PERIOD_S
            super().spin_once(timeout_sec=0)  # services, timers, events: rclpy's own path
            self._refresh()  # a node created or destroyed a subscription
        if timeout_sec is None or timeout_sec < 0 or timeout_sec > self.SERVICE_PERIOD_S:
            timeout_sec = self.SERVICE_PERIOD_S
        try:
            ws = self._fill()
        except (InvalidHandle, _rclpy.RCLError):  # a subscription destroyed since the refresh
            self._key = None
            self._refresh()
            ws = self._fill()
        ws.wait(int(timeout_sec * 1e9))
        if self._is_shutdown:
            return
        if not self._context.ok():
            raise ExternalShutdownException()
        for pointer in ws.get_ready_entities("subscription"):
            handle, msg_type, raw, callback, with_info = self._by_pointer[pointer]
            for _ in range(self.takes):
                got = handle.take_message(msg_type, raw)
                if got is None:
                    break
                if with_info:
                    callback(*got)
                else:
                    callback(got[0])


def make_executor(kind: str) -> Any:
    """An executor by name (one of ``EXECUTORS``)."""
    if kind not in EXECUTORS:
        raise ValueError(f"executor {kind!r}: must be one of {', '.join(EXECUTORS)}")
    if kind == "single":
        return SingleThreadedExecutor()
    return DirectExecutor()
