"""The controller free-running (``timing: free``): once per new odometry, with the newest inputs.

Per odom(t) it takes the newest tilt set point and reference stamped at or before t, and the
rotor speeds the vehicle applied (``rotor_state``: the newest record before t, whose ramp ends at
velocity + effort * dt: what a flight stack reads from its ESCs, not its own last command, which
may have been late or lost), runs the core's ``control`` kernel and publishes the command
stamped t. A watchdog loop (every ``state_timeout_s / 4``) runs the fail-safe ladder
(``graph.failsafe``) on the inputs' ages: stale odometry -> HOLD (hover speeds of the current
tilts, level), lost odometry -> STOP (minimum speeds); a stale reference -> position hold; a stale
tilt set point -> held with zero rate. Each change is one log line and a bit in the status.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from msgs_schema import contract as C
from msgs_schema import messages as M
from msgs_schema.cdr import CdrError

from ..config import RunConfig
from ..core import controller as ctl
from ..core.decouplers import hover_speeds_into
from ..core.params import SPIN
from ..core.plant import OBS_SIZE
from ..graph import messages as G
from ..graph.diagnostics import ERROR, OK, WARN, Finding, KeyValues
from ..graph.failsafe import (
    CONTROLLER_BITS,
    HOLD,
    REFERENCE_HOLD,
    STOP,
    TILT_HOLD,
    WAITING,
    FailsafeLimits,
    Ladder,
)
from ..graph.latest import Held
from ..graph.loop import LoopClock
from .free import Loop, host_ns

KEEP = 64


class FreeController:
    """The free-running controller's inputs, ladder and step; the node owns the endpoints."""

    def __init__(self, node: Any, cfg: RunConfig, publish: Any) -> None:
        self.node = node
        self.cfg = cfg
        self.publish = publish  # publish(stamp, out, bits)
        self.params = (cfg.controller_vehicle.kernel, cfg.controller.kernel)
        self.dt = cfg.dt_ns / 1e9
        ft = cfg.free
        self.ladder = Ladder(FailsafeLimits(ft.state_timeout_s, ft.state_lost_s,
                                            ft.reference_timeout_s, ft.tilt_timeout_s))  # fmt: skip
        self.omega0 = np.array([s * cfg.initial_rotor_speed for s in SPIN])
        self.obs = np.empty(OBS_SIZE)
        self.out = np.empty(ctl.OUT_SIZE)
        self.out[:] = 0.0
        self.odom: tuple[int, bytes] | None = None
        self.fresh = False
        self.tilts = Held(KEEP)
        self.refs = Held(KEEP)
        self.states = Held(KEEP)  # the rotor speeds at the end of each record of rotor_state
        self.steps = 0
        self.failsafe_commands = 0
        clock = LoopClock(ft.state_timeout_s / 4, warn=node.get_logger().warning,
                          name="controller watchdog")  # fmt: skip
        self.loops = [Loop("watchdog", self.watchdog, clock)]
        clock.start()

    def reset(self) -> None:
        """A new flight: no inputs held, back to waiting."""
        self.odom, self.fresh = None, False
        self.tilts.clear()
        self.refs.clear()
        self.states.clear()
        self.ladder.update(0.0, math.inf, math.inf, math.inf)

    # -- inputs ---------------------------------------------------------------------------
    def _stamp(self, topic: str, data: bytes) -> int:
        try:
            return M.stamp_of(data)
        except CdrError:
            self.node.get_logger().warning(f"dropped an undecodable message on {topic}")
            return -1

    def on_odom(self, data: bytes) -> None:
        stamp = self._stamp(C.ODOM, data)
        if stamp >= 0 and (self.odom is None or stamp > self.odom[0]):
            self.odom, self.fresh = (stamp, bytes(data)), True

    def on_tilt(self, data: bytes) -> None:
        try:
            stamp, alpha, rate = M.decode_tilt_setpoint(data)
        except CdrError:
            return
        self.tilts.put(stamp, (np.array(alpha), np.array(rate)))

    def on_reference(self, data: bytes) -> None:
        try:
            stamp, axes = M.decode_reference(data)
        except CdrError:
            return
        self.refs.put(stamp, np.array(axes))

    def on_rotor_state(self, data: bytes) -> None:
        try:
            stamp, speed, accel, _, _ = M.decode_applied(data)
        except CdrError:
            return
        # The ramp of [t, t + dt) ends at speed + accel * dt: the speed at the next stamp.
        self.states.put(stamp, np.array(speed) + np.array(accel) * self.dt)

    # -- stepping -------------------------------------------------------------------------
    def _ages(self, now: int) -> tuple[float, float, float]:
        def age(buf: Held) -> float:
            newest = buf.newest()
            return (now - newest[0]) / 1e9 if newest else math.inf

        state = (now - self.odom[0]) / 1e9 if self.odom else math.inf
        return state, age(self.refs), age(self.tilts)

    def _ladder(self, now: int) -> None:
        for ev in self.ladder.update((now / 1e9), *self._ages(now)):
            if ev.entered:  # (rclpy wants one severity per call site)
                self.node.get_logger().warning(ev.line())
            else:
                self.node.get_logger().info(ev.line())

    def after_messages(self) -> None:
        if not self.fresh or self.odom is None:
            return
        self.fresh = False
        self._ladder(host_ns())
        if not self.ladder.commanding:
            return
        t, data = self.odom
        bits = self.ladder.bits
        tilt = self.tilts.at(t)
        assert tilt is not None  # not waiting: there is one
        alpha, rate = tilt[1]
        if bits & TILT_HOLD:
            rate = np.zeros(4)
        ref = self.refs.at(t)
        assert ref is not None
        axes = ref[1]
        if bits & REFERENCE_HOLD:  # hold the last position: no motion along the reference
            axes = axes.copy()
            axes[:, 1:] = 0.0
        state = self.states.before(t)
        omega = state[1] if state else self.omega0
        G.obs_vector_from_odom(data, self.obs)
        ctl.control(self.obs, omega, alpha, rate, axes, *self.params, self.out)
        self.steps += 1
        self.publish(t, self.out, bits)

    def watchdog(self, index: int) -> None:
        now = host_ns()
        self._ladder(now)
        bits = self.ladder.bits
        if not bits & (HOLD | STOP):
            return
        out = self.out
        if bits & STOP:
            k = self.params[1]
            for i in range(4):
                out[ctl.OUT_CMD0 + i] = SPIN[i] * k.omega_min
        else:
            newest = self.tilts.newest()
            tilt = newest[1][0] if newest else np.zeros(4)
            speeds = np.empty(4)
            k = self.params[1]
            hover_speeds_into(tilt, self.params[0], k.omega_min, k.omega_max, speeds)
            out[ctl.OUT_CMD0 : ctl.OUT_CMD0 + 4] = speeds
        out[ctl.OUT_ACCEL0 : ctl.OUT_ACCEL0 + 4] = 0.0
        out[ctl.OUT_STATUS] = 0.0
        self.failsafe_commands += 1
        self.publish(now, out, bits)


# Each fail-safe's level in a health report: a stop is an ERROR, a hold a WARN, waiting for a
# flight's first inputs none.
FAILSAFE_LEVELS = {STOP: ERROR, HOLD: WARN, REFERENCE_HOLD: WARN, TILT_HOLD: WARN, WAITING: OK}


def failsafe_report(free: FreeController) -> tuple[KeyValues, list[Finding]]:
    """The inputs' ages [ms] (the newest of each, against the host clock) and the fail-safe
    state, for the controller's health report."""
    state, ref, tilt = free._ages(host_ns())
    bits = free.ladder.bits
    on = [name for bit, name in CONTROLLER_BITS.items() if bits & bit]
    values = [(f"age {what} [ms]", "" if math.isinf(age) else f"{age * 1e3:.2f}")
              for what, age in (("odom", state), ("reference", ref), ("tilt_setpoint", tilt))]  # fmt: skip
    values += [("fail-safe", ",".join(on) or "none"),
               ("fail-safe commands", str(free.failsafe_commands)), ("steps", str(free.steps))]  # fmt: skip
    found = [Finding(FAILSAFE_LEVELS[bit], f"fail-safe {name} engaged")
             for bit, name in CONTROLLER_BITS.items() if bits & bit and FAILSAFE_LEVELS[bit]]  # fmt: skip
    return values, found
