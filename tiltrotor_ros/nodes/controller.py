"""Controller node: for each stamp, once odom, tilt set point and reference of that stamp are in,
publish the core controller's rotor command and its status.

The node keeps the dynamic extension's state, the rotor speeds Omega_k, as its previous command
(the plant reaches each command exactly at the next stamp; Omega_0 = the ``initial_rotor_speed``
parameter with the paper's spin signs). Everything else is the core's ``control`` kernel,
compiled, the same machine code the in-process engine runs.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..config import RunConfig
from ..core import controller as ctl
from ..core.params import SPIN
from ..core.plant import OBS_SIZE
from ..graph import messages as G
from ..graph.diagnostics import WARN, Finding, KeyValues
from ..graph.parameters import options_from, run_config_from
from .common import (
    PlantWatch,
    PublicationGate,
    contract_publisher,
    contract_subscription,
    declare_parameters,
    run_node,
    wait_acked,
)
from .free import FreeRunner, warn_shared_memory
from .free_controller import FreeController, failsafe_report
from .managed import ManagedNode
from .monitor import Monitor

MAX_PENDING = 1000  # stamps waiting for their other messages (the lookahead is at most 50 ahead)


class Controller(ManagedNode):
    def __init__(self) -> None:
        super().__init__("controller")

    def configure(self) -> None:
        p = declare_parameters(self, "controller")
        cfg = run_config_from("controller", p)
        options = options_from("controller", p)
        self.monitor = Monitor(self, "controller", p, cfg.timing)  # before any endpoint: counted
        self.monitor.health.probes.append(self.probe)
        self.cfg = cfg.controller
        self.params = (cfg.vehicle.kernel, cfg.controller.kernel)
        self.omega = np.array([s * cfg.initial_rotor_speed for s in SPIN])
        self.obs = np.empty(OBS_SIZE)
        self.out = np.empty(ctl.OUT_SIZE)
        # Compile (or load from the cache) before any endpoint exists: no peer waits on it.
        self.obs[:] = 0.0
        self.obs[3] = 1.0
        ctl.control(
            self.obs, self.omega, np.zeros(4), np.zeros(4), np.zeros((4, 4)), *self.params, self.out
        )
        self.pending: dict[int, dict[str, bytes]] = {}
        self.initial_omega = self.omega.copy()
        self.timing = cfg.timing
        if self.timing == "free":
            self._free_endpoints(cfg, options)
            return
        self.watch = PlantWatch(self, on_gone=self.reset)
        self.pub_cmd = contract_publisher(self, C.ROTOR_CMD)
        self.pub_status = contract_publisher(self, C.CONTROLLER_STATUS)
        self.gate = PublicationGate(
            self, {C.ROTOR_CMD: self.pub_cmd, C.CONTROLLER_STATUS: self.pub_status}, options.startup
        )
        for topic in (C.ODOM, C.TILT_SETPOINT, C.REFERENCE):
            contract_subscription(
                self, topic, lambda data, topic=topic: self.on_message(topic, data)
            )
        self.get_logger().info(f"{self.cfg.decoupler} decoupler, gains read as {self.cfg.reading}")

    def _free_endpoints(self, cfg: RunConfig, options: Any) -> None:
        """Free-running timing (``free_controller``): newest inputs, fail-safes, rotor_state."""
        warn_shared_memory(self)
        self.pub_cmd = contract_publisher(self, C.ROTOR_CMD, "free")
        self.pub_status = contract_publisher(self, C.CONTROLLER_STATUS, "free")
        self.gate = PublicationGate(self, {C.ROTOR_CMD: self.pub_cmd,
                                           C.CONTROLLER_STATUS: self.pub_status},
                                    options.startup, "free")  # fmt: skip
        self.free = FreeController(self, cfg, self.publish_free)
        self.loops = self.free.loops + self.monitor.loop()
        self.realtime_priority = cfg.free.realtime_priority  # (nodes.free.FreeRunner)
        self.monitor.health.loops = lambda: [(lp.name, lp.clock) for lp in self.free.loops]
        self.watch = PlantWatch(self, on_gone=self.reset)
        for topic, cb in ((C.ODOM, self.free.on_odom), (C.TILT_SETPOINT, self.free.on_tilt),
                          (C.REFERENCE, self.free.on_reference),
                          (C.ROTOR_STATE, self.free.on_rotor_state)):  # fmt: skip
            contract_subscription(self, topic, cb, "free")
        self.get_logger().info(f"{self.cfg.decoupler} decoupler, gains read as {self.cfg.reading}; "
                               "free-running")  # fmt: skip

    def publish_free(self, stamp: int, out: np.ndarray, bits: int) -> None:
        self.gate.wait()  # a flight's first command: only once the plant and recorder can hear it
        out[ctl.OUT_STATUS] = float(int(out[ctl.OUT_STATUS]) | bits)
        self.pub_cmd.publish(G.rotor_cmd(stamp, out))
        self.pub_status.publish(G.controller_status(stamp, out))

    def after_messages(self) -> None:
        if self.configured:
            self.free.after_messages()

    def reset(self) -> None:
        """A new flight starts from the initial rotor speeds with nothing pending."""
        self.omega = self.initial_omega.copy()
        self.pending.clear()
        self.gate.rearm()
        if self.timing == "free":
            self.free.reset()

    def on_message(self, topic: str, data: bytes) -> None:
        stamp = M.stamp_of(data)
        box = self.pending.setdefault(stamp, {})
        box[topic] = data
        if len(box) == 3:
            del self.pending[stamp]
            self.step(stamp, box)
            # Steps complete in stamp order: an older stamp still pending never will (stray or
            # lost traffic); drop it, so the map stays bounded.
            for s in [s for s in self.pending if s < stamp]:
                del self.pending[s]
        elif len(self.pending) > MAX_PENDING:
            oldest = min(self.pending)
            del self.pending[oldest]
            self.get_logger().warning(
                f"dropped stamp {oldest} ns: more than {MAX_PENDING} steps pending"
            )

    def probe(self) -> tuple[KeyValues, list[Finding]]:
        """For its health report: the stamps pending (lockstep) or the inputs' ages and the
        fail-safe state (free: HOLD, a reference or tilt hold WARN, STOP ERROR)."""
        if self.timing != "free":
            n = len(self.pending)
            found = [Finding(WARN, f"{n} stamps pending (of at most {MAX_PENDING})")] if n > MAX_PENDING // 2 else []
            return [("pending stamps", str(n))], found
        return failsafe_report(self.free)

    def step(self, stamp: int, box: dict[str, bytes]) -> None:
        self.monitor.health.step.begin()
        _, alpha, rate = M.decode_tilt_setpoint(box[C.TILT_SETPOINT])
        _, axes = M.decode_reference(box[C.REFERENCE])
        G.obs_vector_from_odom(box[C.ODOM], self.obs)
        vehicle, k = self.params
        out = self.out
        ctl.control(
            self.obs, self.omega, np.array(alpha), np.array(rate), np.array(axes), vehicle, k, out
        )
        self.gate.wait()  # a flight's first command: only once the plant and recorder can hear it
        self.pub_cmd.publish(G.rotor_cmd(stamp, out))
        self.pub_status.publish(G.controller_status(stamp, out))
        self.omega = out[ctl.OUT_CMD0 : ctl.OUT_CMD0 + 4].copy()
        self.monitor.health.step.end()

    def finish(self) -> None:
        wait_acked([self.pub_cmd, self.pub_status])


def spin(node: Controller) -> int:
    """Lockstep: the executor's callbacks do everything; free: the watchdog loop as well."""
    if not node.wait_configured():
        return 0
    if node.timing == "free":
        FreeRunner(node.executor, [node]).run(until=lambda: False)
        return 0
    node.executor.spin()
    return 0


def main(args: list[str] | None = None) -> int:
    return run_node(Controller, spin=spin, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
