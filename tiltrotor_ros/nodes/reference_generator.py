"""Reference generator node: answers each step's odom with the reference at that stamp."""

from __future__ import annotations

from typing import Any

from msgs_schema import contract as C
from msgs_schema import messages as M

from ..core.references import make_reference
from ..core.timebase import time_of
from .convert import reference_axes
from .time_only import TimeOnlyNode


class ReferenceGenerator(TimeOnlyNode):
    NAME = "reference_generator"
    TOPIC = C.REFERENCE

    def setup(self, p: dict[str, Any]) -> None:
        self.ref = make_reference(p["reference"])
        self.get_logger().info(f"reference {self.ref.name}")

    def message(self, stamp: int) -> bytes:
        return M.reference(stamp, reference_axes(self.ref, time_of(stamp)))


def main(args: list[str] | None = None) -> int:
    return ReferenceGenerator.main(args)


if __name__ == "__main__":
    raise SystemExit(main())
