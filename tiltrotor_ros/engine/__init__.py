"""The in-process engine: flies one run of the core without ROS."""

from .config import RunConfig
from .run import RunResult, simulate

__all__ = ["RunConfig", "RunResult", "simulate"]
