"""Where the tests find the real ROS 2 command line (``ros2``, ros2cli), and why they skip
without one: it is not on PyPI. ``./dev.sh`` installs it into the environment from
``../shared/ros2cli`` (or ``TILTROTOR_ROS2CLI``) when that folder is there; a system ROS 2
(``source /opt/ros/jazzy/setup.bash``) has it on PATH."""

from __future__ import annotations

import os
import shutil
import sys
from pathlib import Path

NO_ROS2 = (
    "no ros2 command line (ROS 2's ros2cli is not on PyPI): source /opt/ros/jazzy/setup.bash, or "
    "let ./dev.sh install it into the environment from ../shared/ros2cli (or TILTROTOR_ROS2CLI)"
)


def ros2_cli() -> str | None:
    """The real ``ros2``: the test environment's (``./dev.sh`` installs it there), else PATH's."""
    mine = Path(sys.prefix) / "bin" / "ros2"
    if mine.is_file() and os.access(mine, os.X_OK):
        return str(mine)
    return shutil.which("ros2")
