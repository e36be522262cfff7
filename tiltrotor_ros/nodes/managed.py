"""The nodes' lifecycle (``rclpy.lifecycle``): made in ``configure``, running while ``active``.

Every node is a managed node. Its constructor makes only the lifecycle's services and reads
``autostart``; the work its constructor used to do (declare and validate its parameters,
compile or load its kernels, make its endpoints) is ``configure``; ``activate`` lets it publish
(its loop or its answers start), ``deactivate`` stops every publication of the contract's (an
inactive node publishes nothing but its health), ``cleanup`` destroys what ``configure`` made
(and ``release``s what the node holds, a recorder's bag), ``shutdown`` ends it. A failure in a
transition is a failed transition with one log line naming the node, never a traceback.

With ``autostart`` (the default) the node configures and activates itself at start, so
``ros2 run tiltrotor_ros <node>`` behaves as an unmanaged node does; a configure that fails
then ends the process with the failure's exit status, as before. With ``autostart:=false`` the
node waits, unconfigured, for a lifecycle manager (``ros2 lifecycle set <node> configure``).
"""

from __future__ import annotations

from typing import Any

from rclpy.lifecycle import LifecycleNode, LifecycleState, TransitionCallbackReturn

from .common import EXIT_BAD_INPUT, EXIT_FAILURE, NodeFailure, declare_parameters

SUCCESS = TransitionCallbackReturn.SUCCESS
FAILURE = TransitionCallbackReturn.FAILURE
_ENTITIES = ("_publishers", "_subscriptions", "_clients", "_services", "_timers", "_guards")


class ManagedNode(LifecycleNode):
    """A node of the graph with its lifecycle; its parameters are those of its name in
    ``graph.parameters.NODES``. Subclasses implement ``configure`` (what they make), and may
    implement ``release`` (cleanup) and ``finish`` (the end of the process, configured: flush,
    wait for acknowledgements)."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.active = False
        self.configured = False
        self.loops: list[Any] = []  # free-running loops (made by configure)
        self._failure: NodeFailure | None = None
        self._made: dict[str, set[int]] = {}
        self.autostart = bool(declare_parameters(self, name, only=("autostart",))["autostart"])
        if self.autostart:
            self.start()

    # -- for subclasses -------------------------------------------------------------------
    def configure(self) -> None:
        raise NotImplementedError

    def release(self) -> None:
        """What cleanup releases besides the endpoints (nothing by default)."""

    def finish(self) -> None:
        """At the process's end, when configured (nothing by default)."""

    def after_messages(self) -> None:
        """Free-running: what a batch of messages brought (``nodes.free.FreeRunner``)."""

    # -- the transitions --------------------------------------------------------------------
    def start(self) -> None:
        """Configure and activate now; a failure raises its NodeFailure (its exit status)."""
        for label, trigger in (("configure", self.trigger_configure), ("activate", self.trigger_activate)):
            if trigger() != SUCCESS:
                raise self._failure or NodeFailure(f"{label} failed", EXIT_FAILURE)

    def wait_configured(self, stop: Any = None) -> bool:
        """Serve the lifecycle's services until the node is configured (at once when it
        autostarted); False when the process is shutting down (or ``stop()``) first."""
        return self._serve_until(lambda: self.configured, stop)

    def wait_active(self) -> bool:
        """Likewise until the node is active."""
        return self._serve_until(lambda: self.active)

    def _serve_until(self, done: Any, stop: Any = None) -> bool:
        import rclpy

        while not done():
            if not rclpy.ok() or (stop is not None and stop()):
                return False
            self.executor.spin_once(timeout_sec=0.1)
        return True

    def _snapshot(self) -> dict[str, set[int]]:
        return {k: {id(e) for e in getattr(self, k)} for k in _ENTITIES}

    def _destroy_made(self) -> None:
        """Destroy every endpoint, timer and guard made since configure began."""
        for kind in _ENTITIES:
            made = self._made.get(kind, set())
            for e in [e for e in getattr(self, kind) if id(e) in made]:
                destroy = getattr(self, f"destroy_{kind[1:-1]}" if kind != "_guards" else "destroy_guard_condition")
                destroy(e)
        self._made = {}

    def _fail(self, what: str, exc: BaseException) -> TransitionCallbackReturn:
        code = exc.code if isinstance(exc, NodeFailure) else (
            EXIT_BAD_INPUT if isinstance(exc, (ValueError, TypeError)) else EXIT_FAILURE)
        text = str(exc) if isinstance(exc, NodeFailure) else (
            f"bad parameters: {exc}" if code == EXIT_BAD_INPUT else f"{type(exc).__name__}: {exc}")
        self._failure = NodeFailure(f"{what} of {self.get_name()} failed: {text}", code)
        if not self.autostart:  # (autostarted: run_nodes logs it, once, and exits with it)
            self.get_logger().error(str(self._failure))
        return FAILURE

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        before = self._snapshot()
        try:
            self.configure()
        except Exception as exc:  # a failed transition, not a traceback
            self._made = _since(self._snapshot(), before)
            self._destroy_made()
            return self._fail("configure", exc)
        self._made = _since(self._snapshot(), before)
        self.configured = True
        self._set_health_state("inactive")
        return SUCCESS

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = True
        self._set_health_state("active")
        return SUCCESS

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        self._set_health_state("inactive")
        return SUCCESS

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        try:
            self.release()
        except Exception as exc:
            return self._fail("cleanup", exc)
        self._destroy_made()
        self.configured = False
        self.loops = []
        return SUCCESS

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        return SUCCESS

    def on_error(self, state: LifecycleState) -> TransitionCallbackReturn:
        self.active = False
        return SUCCESS

    def _set_health_state(self, label: str) -> None:
        monitor = getattr(self, "monitor", None)
        if monitor is not None:
            monitor.health.state = label
            monitor.active = label == "active"

    def close(self) -> None:
        """The process's end (``run_nodes``): ``finish`` when configured."""
        if self.configured:
            self.finish()


def _since(now: dict[str, set[int]], before: dict[str, set[int]]) -> dict[str, set[int]]:
    """The entities made between two snapshots, per kind."""
    return {k: now[k] - before[k] for k in now}
