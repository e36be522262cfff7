"""Gaits: tilt-angle tables over one normalized period, shipped as TOML data files.

``table`` loads and validates a gait file; ``schedule`` turns a table, a period and a 1/n scale
into alpha(t) and alpha-dot(t); ``singularity`` analyses det Dbar over the roll-pitch plane.
"""

from .schedule import Gait
from .table import GAIT_NAMES, GaitFileError, GaitTable, load_gait, load_gait_file

__all__ = ["GAIT_NAMES", "Gait", "GaitFileError", "GaitTable", "load_gait", "load_gait_file"]
