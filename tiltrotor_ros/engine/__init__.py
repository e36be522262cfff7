"""The in-process engine: flies one run of the core's kernels without ROS."""

from ..config import RunConfig
from .run import History, RunResult, simulate, warm_up

__all__ = ["History", "RunConfig", "RunResult", "simulate", "warm_up"]
