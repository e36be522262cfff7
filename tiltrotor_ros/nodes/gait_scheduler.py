"""Gait scheduler node: answers each step's odom with the gait's tilt set point at that stamp."""

from __future__ import annotations

from typing import Any

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.timebase import time_of
from ..gaits import Gait, GaitFileError, load_gait, load_gait_file
from .common import EXIT_BAD_INPUT, NodeFailure
from .time_only import TimeOnlyNode


def make_gait(p: dict) -> Gait:
    try:
        table = load_gait_file(p["gait_file"]) if p["gait_file"] else load_gait(p["gait"])
        return Gait(table, float(p["period_s"]), int(p["scale"]) or table.default_scale)
    except (GaitFileError, ValueError) as exc:
        raise NodeFailure(str(exc), EXIT_BAD_INPUT) from None


class GaitScheduler(TimeOnlyNode):
    NAME = "gait_scheduler"
    TOPIC = C.TILT_SETPOINT

    def setup(self, p: dict[str, Any]) -> None:
        self.gait = make_gait(p)
        self.get_logger().info(
            f"gait {self.gait.name} 1/{self.gait.scale}, period {self.gait.period_s:g} s"
        )

    def message(self, stamp: int) -> bytes:
        alpha, rate = self.gait.sample(time_of(stamp))
        return M.tilt_setpoint(stamp, alpha, rate)


def main(args: list[str] | None = None) -> int:
    return GaitScheduler.main(args)


if __name__ == "__main__":
    raise SystemExit(main())
