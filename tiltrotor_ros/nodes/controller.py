"""Controller node: for each stamp, once odom, tilt set point and reference of that stamp are in,
publish the core controller's rotor command and its status.

The node keeps the dynamic extension's state, the rotor speeds Omega_k, as its previous command
(the plant reaches each command exactly at the next stamp; Omega_0 = the ``initial_rotor_speed``
parameter with the paper's spin signs). Everything else is the stateless core function.
"""

from __future__ import annotations

from rclpy.node import Node

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.controller import control_step
from ..core.params import SPIN
from ..core.references import RefSample
from .common import (
    contract_publisher,
    contract_subscription,
    declare_parameters,
    run_node,
    wait_acked,
)
from .convert import observation_from_odom, status_values
from .parameters import controller_from, vehicle_from


class Controller(Node):
    def __init__(self) -> None:
        super().__init__("controller")
        p = declare_parameters(self, "controller")
        self.cfg = controller_from(p)
        self.vehicle = vehicle_from(p)
        self.omega = tuple(s * float(p["initial_rotor_speed"]) for s in SPIN)
        self.pending: dict[int, dict[str, bytes]] = {}
        self.pub_cmd = contract_publisher(self, C.ROTOR_CMD)
        self.pub_status = contract_publisher(self, C.CONTROLLER_STATUS)
        for topic in (C.ODOM, C.TILT_SETPOINT, C.REFERENCE):
            contract_subscription(
                self, topic, lambda data, topic=topic: self.on_message(topic, data)
            )
        self.get_logger().info(f"{self.cfg.decoupler} decoupler, gains read as {self.cfg.reading}")

    def on_message(self, topic: str, data: bytes) -> None:
        stamp = M.stamp_of(data)
        box = self.pending.setdefault(stamp, {})
        box[topic] = data
        if len(box) == 3:
            del self.pending[stamp]
            self.step(stamp, box)

    def step(self, stamp: int, box: dict[str, bytes]) -> None:
        _, alpha, rate = M.decode_tilt_setpoint(box[C.TILT_SETPOINT])
        _, axes = M.decode_reference(box[C.REFERENCE])
        _, obs = observation_from_odom(box[C.ODOM], self.omega, alpha)
        out = control_step(obs, alpha, rate, RefSample(*axes), self.cfg, self.vehicle)
        self.pub_cmd.publish(M.rotor_cmd(stamp, out.rotor_cmd, out.rotor_accel))
        self.pub_status.publish(M.controller_status(stamp, status_values(out)))
        self.omega = out.rotor_cmd

    def close(self) -> None:
        wait_acked([self.pub_cmd, self.pub_status])


def main(args: list[str] | None = None) -> int:
    return run_node(Controller, args=args)


if __name__ == "__main__":
    raise SystemExit(main())
