"""Resolve the node executables exactly as ``ros2 run tiltrotor_ros <exe>`` does: the ament index
marker ``share/ament_index/resource_index/packages/tiltrotor_ros`` under a prefix of
AMENT_PREFIX_PATH, then ``<prefix>/lib/tiltrotor_ros/<exe>``."""

from __future__ import annotations

import os
import sys
from pathlib import Path

PACKAGE = "tiltrotor_ros"
EXECUTABLES = {
    "sim_node": "sim_node",
    "gait_scheduler": "tiltrotor_ros.nodes.gait_scheduler",
    "reference_generator": "tiltrotor_ros.nodes.reference_generator",
    "controller": "tiltrotor_ros.nodes.controller",
    "recorder": "tiltrotor_ros.nodes.recorder",
    "container": "tiltrotor_ros.composition.container",
    "lifecycle_manager": "tiltrotor_ros.nodes.lifecycle_manager",
}


def ament_prefix_path() -> str:
    """AMENT_PREFIX_PATH with this interpreter's prefix (the venv a ROS setup.bash would add)."""
    parts = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    if sys.prefix not in parts:
        parts.append(sys.prefix)
    return os.pathsep.join(parts)


def package_prefix(prefix_path: str | None = None) -> Path | None:
    for p in (prefix_path or ament_prefix_path()).split(os.pathsep):
        if (
            p
            and (
                Path(p) / "share" / "ament_index" / "resource_index" / "packages" / PACKAGE
            ).is_file()
        ):
            return Path(p)
    return None


def command(exe: str, prefix_path: str | None = None) -> list[str]:
    """argv that starts ``exe``: the installed ``lib/tiltrotor_ros/<exe>`` when the package is in
    the ament index, else ``python -m <module>`` (a source checkout)."""
    prefix = package_prefix(prefix_path)
    if prefix is not None:
        path = prefix / "lib" / PACKAGE / exe
        if path.is_file() and os.access(path, os.X_OK):
            return [str(path)]
    return [sys.executable, "-m", EXECUTABLES[exe]]
