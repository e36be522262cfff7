"""rclpy nodes: thin wrappers that wire the contract's topics to the core's functions."""

from ..pip_only import require

require("tiltrotor_ros nodes")  # before any module that imports mcap or zstandard
