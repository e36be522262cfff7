"""Gait scheduler node: answers each step's odom with the gait's tilt set point at that stamp."""

from __future__ import annotations

from rclpy.node import Node

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.timebase import time_of
from ..gaits import Gait, GaitFileError, load_gait, load_gait_file
from .common import (
    EXIT_BAD_INPUT,
    Batching,
    NodeFailure,
    contract_publisher,
    contract_subscription,
    declare_parameters,
    lookahead_from,
    run_node,
    wait_acked,
)


def make_gait(p: dict) -> Gait:
    try:
        table = load_gait_file(p["gait_file"]) if p["gait_file"] else load_gait(p["gait"])
        return Gait(table, float(p["period_s"]), int(p["scale"]) or table.default_scale)
    except (GaitFileError, ValueError) as exc:
        raise NodeFailure(str(exc), EXIT_BAD_INPUT) from None


class GaitScheduler(Node):
    def __init__(self) -> None:
        super().__init__("gait_scheduler")
        p = declare_parameters(self, "gait_scheduler")
        self.gait = make_gait(p)
        self.lookahead = lookahead_from(p)
        self.batching = Batching(p)
        self.pub = contract_publisher(self, C.TILT_SETPOINT)
        contract_subscription(self, C.ODOM, self.on_odom)
        self.get_logger().info(
            f"gait {self.gait.name} 1/{self.gait.scale}, period {self.gait.period_s:g} s"
        )

    def on_odom(self, data: bytes) -> None:
        for stamp in self.lookahead.stamps(M.stamp_of(data)):
            alpha, rate = self.gait.sample(time_of(stamp))
            self.pub.publish(M.tilt_setpoint(stamp, alpha, rate))

    def close(self) -> None:
        wait_acked([self.pub])


def main(args: list[str] | None = None) -> int:
    return run_node(GaitScheduler, spin=lambda n: n.batching.spin(n), args=args)


if __name__ == "__main__":
    raise SystemExit(main())
