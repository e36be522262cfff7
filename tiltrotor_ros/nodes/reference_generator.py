"""Reference generator node: answers each step's odom with the reference at that stamp."""

from __future__ import annotations

from rclpy.node import Node

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.references import make_reference
from ..core.timebase import time_of
from .common import (
    Batching,
    contract_publisher,
    contract_subscription,
    declare_parameters,
    lookahead_from,
    run_node,
    wait_acked,
)
from .convert import reference_axes


class ReferenceGenerator(Node):
    def __init__(self) -> None:
        super().__init__("reference_generator")
        p = declare_parameters(self, "reference_generator")
        self.ref = make_reference(p["reference"])
        self.lookahead = lookahead_from(p)
        self.batching = Batching(p)
        self.pub = contract_publisher(self, C.REFERENCE)
        contract_subscription(self, C.ODOM, self.on_odom)
        self.get_logger().info(f"reference {self.ref.name}")

    def on_odom(self, data: bytes) -> None:
        for stamp in self.lookahead.stamps(M.stamp_of(data)):
            self.pub.publish(M.reference(stamp, reference_axes(self.ref, time_of(stamp))))

    def close(self) -> None:
        wait_acked([self.pub])


def main(args: list[str] | None = None) -> int:
    return run_node(ReferenceGenerator, spin=lambda n: n.batching.spin(n), args=args)


if __name__ == "__main__":
    raise SystemExit(main())
