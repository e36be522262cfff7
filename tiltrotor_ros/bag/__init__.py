"""Bags: rosbag2-layout MCAP writing (recorder node and in-process engine) and reading (eval).

``read(path)`` gives every topic of a bag as named, unit-suffixed column arrays (``tables``)::

    from tiltrotor_ros import bag
    b = bag.read("bags/sample_trot_line_3s")
    odom = b["odom"].to_pandas()          # log_time_s, stamp_s, x_m, y_m, ..., wz_body_rad_s

(imported when first used: importing a submodule, the writer say, does not load the reader).
"""

from __future__ import annotations

from typing import Any

__all__ = ["read"]


def __getattr__(name: str) -> Any:
    if name == "read":
        from .tables import read

        return read
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
