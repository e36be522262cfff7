"""What the gait scheduler and the reference generator share: a node whose output depends on
time only. It answers each step's ``odom`` with its message at that stamp (and, with
``lookahead_steps``, the stamps ahead) and spins batched, off the lockstep's critical path."""

from __future__ import annotations

from rclpy.node import Node

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..config import RunConfig
from ..graph.parameters import options_from, run_config_from
from .common import (
    Batching,
    PlantWatch,
    contract_publisher,
    contract_subscription,
    declare_parameters,
    lookahead_from,
    run_node,
    wait_acked,
)


class TimeOnlyNode(Node):
    """Subclasses set ``NAME`` and ``TOPIC``, build their model from their part of the run in
    ``setup(cfg)`` and encode one stamp's message in ``message(stamp)``."""

    NAME = ""
    TOPIC = ""

    def __init__(self) -> None:
        super().__init__(self.NAME)
        p = declare_parameters(self, self.NAME)
        options_from(self.NAME, p)  # validates them
        self.setup(run_config_from(self.NAME, p))
        self.message(0)  # compile the model (or load it from the cache) before any endpoint exists
        self.lookahead = lookahead_from(p)
        self.watch = PlantWatch(self, on_gone=self.lookahead.reset)
        self.batching = Batching(p)
        self.pub = contract_publisher(self, self.TOPIC)
        contract_subscription(self, C.ODOM, self.on_odom)

    def setup(self, cfg: RunConfig) -> None:
        raise NotImplementedError

    def message(self, stamp: int) -> bytes:
        raise NotImplementedError

    def on_odom(self, data: bytes) -> None:
        for stamp in self.lookahead.stamps(M.stamp_of(data)):
            self.pub.publish(self.message(stamp))

    def close(self) -> None:
        wait_acked([self.pub])

    @classmethod
    def main(cls, args: list[str] | None = None) -> int:
        return run_node(cls, spin=lambda n: n.batching.spin(n), args=args)
