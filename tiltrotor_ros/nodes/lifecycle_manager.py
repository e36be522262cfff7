"""The lifecycle manager (``tiltrotor fly``'s default, ``--managed``): brings the flight's nodes up in order
through the standard lifecycle services and down in reverse, as Nav2's lifecycle manager does.

Started last, with the nodes started unconfigured (``autostart:=false``): it waits for each
node's services, then asks every node in ``managed_nodes`` (recorder, controller, gait
scheduler, reference generator, plant) to configure, all at once (each configures in its own
process; none publishes before it is active), judging the answers in that order, then activates
them one after the other in that order, each transition given ``transition_timeout_s``; a node
that fails one ends the manager with one line naming it and the transition (exit status 1; the
node's own log says why), and ``fly`` ends the flight. Activation loses no first message: a
node's first publication of a flight still waits for its writers to match the readers the
flight has for them (the start-up handshake), and the recorder, active first, says when its
readers are matched.

Once every node is active it reports ``managed`` to its supervisor and serves until SIGINT or
SIGTERM; then each node still there is deactivated and shut down, in reverse order, before it
exits (the nodes are then stopped as processes).
"""

from __future__ import annotations

import signal
import time
from typing import Any

from lifecycle_msgs.msg import Transition
from lifecycle_msgs.srv import ChangeState, GetState
from rclpy.node import Node

from ..graph import status
from ..graph.parameters import options_from
from .common import (
    EXIT_FAILURE,
    EXIT_WATCHDOG,
    NodeFailure,
    declare_parameters,
    run_node,
    stop_on_sigterm,
)

DOWN_TIMEOUT_S = 2.0  # per call on the way down (within the supervisor's SIGINT grace)


class LifecycleManager(Node):
    def __init__(self) -> None:
        super().__init__("lifecycle_manager")
        o = options_from("lifecycle_manager", declare_parameters(self, "lifecycle_manager"))
        self.order = o.order
        self.timeout_s = o.transition_timeout_s
        ns = self.get_namespace().rstrip("/")
        self.clients_ = {n: (self.create_client(ChangeState, f"{ns}/{n}/change_state"),
                             self.create_client(GetState, f"{ns}/{n}/get_state"))
                         for n in self.order}  # fmt: skip

    def _spin_until(self, done: Any, timeout_s: float, stop: Any = None) -> bool:
        end = time.monotonic() + timeout_s
        while not done():
            if time.monotonic() > end or (stop is not None and stop()):
                return False
            self.executor.spin_once(timeout_sec=0.05)
        return True

    def _call(self, client: Any, request: Any, timeout_s: float, stop: Any = None) -> Any:
        future = client.call_async(request)
        if not self._spin_until(future.done, timeout_s, stop):
            client.remove_pending_request(future)
            return None
        return future.result()

    def transition(self, name: str, label: str, timeout_s: float, stop: Any = None) -> bool | None:
        """True: done; False: the node refused or failed it; None: no answer in time (or
        ``stop()`` first)."""
        r = self._call(self.clients_[name][0], ChangeState.Request(transition=Transition(label=label)),
                       timeout_s, stop)  # fmt: skip
        return None if r is None else bool(r.success)

    def transitions(self, names: list[str], label: str, timeout_s: float,
                    stop: Any = None) -> dict[str, bool | None]:
        """``transition`` of several nodes at once (the requests sent together)."""
        req = ChangeState.Request(transition=Transition(label=label))
        futures = {n: self.clients_[n][0].call_async(req) for n in names}
        self._spin_until(lambda: all(f.done() for f in futures.values()), timeout_s, stop)
        out: dict[str, bool | None] = {}
        for n, f in futures.items():
            if f.done():
                out[n] = bool(f.result().success)
            else:
                self.clients_[n][0].remove_pending_request(f)
                out[n] = None
        return out

    def _judge(self, name: str, label: str, ok: bool | None) -> None:
        if not ok:
            why = f"no answer within {self.timeout_s:g} s" if ok is None else "it failed"
            raise NodeFailure(f"{name} did not {label} ({why}; its log says why)", EXIT_FAILURE)

    def state(self, name: str, timeout_s: float) -> str | None:
        r = self._call(self.clients_[name][1], GetState.Request(), timeout_s)
        return None if r is None else str(r.current_state.label)

    def up(self, stop: Any) -> None:
        t0 = time.monotonic()
        for name in self.order:
            if not self._spin_until(self.clients_[name][0].service_is_ready, self.timeout_s, stop):
                if stop():
                    return
                raise NodeFailure(f"{name}: no lifecycle service within {self.timeout_s:g} s",
                                  EXIT_WATCHDOG)  # fmt: skip
        # Configure: asked of every node at once (each loads its kernels and makes its endpoints
        # in its own process: the slowest, not the sum, decides; nothing is published yet), the
        # answers judged in order. Activate: one node after the other, in order.
        answers = self.transitions(self.order, "configure", self.timeout_s, stop)
        for name in self.order:
            if stop():
                return
            self._judge(name, "configure", answers[name])
        for name in self.order:
            if stop():
                return
            ok = self.transition(name, "activate", self.timeout_s, stop)
            if stop():
                return
            self._judge(name, "activate", ok)
        took = time.monotonic() - t0
        self.get_logger().info(f"active: {', '.join(self.order)} ({took:.2f} s)")
        status.report("managed", nodes=list(self.order), up_s=round(took, 3))

    def down(self) -> None:
        """Each node still there, in reverse order: deactivated (if active), then shut down."""
        for name in reversed(self.order):
            if not self.clients_[name][0].service_is_ready():
                continue
            st = self.state(name, DOWN_TIMEOUT_S)
            if st == "active":
                self.transition(name, "deactivate", DOWN_TIMEOUT_S)
                st = "inactive"
            if st in ("inactive", "unconfigured"):
                self.transition(name, "shutdown", DOWN_TIMEOUT_S)
        self.get_logger().info(f"down: {', '.join(reversed(self.order))}")


def spin(node: LifecycleManager) -> int:
    stop = stop_on_sigterm()  # SIGINT too: the way down needs the context (rclpy's would end it)
    signal.signal(signal.SIGINT, lambda signum, frame: setattr(stop, "signum", signum))
    node.up(lambda: bool(stop))
    while not stop:
        node.executor.spin_once(timeout_sec=0.1)
    node.down()
    return 0


def main(args: list[str] | None = None) -> int:
    return run_node(LifecycleManager, spin=spin, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
