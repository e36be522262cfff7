"""The core, gaits, configuration, engine, the graph's ROS-free parts and the bag tools import no
ROS: they run with rclpy made unimportable (import-linter holds the same as a contract)."""

from __future__ import annotations

import pathlib
import re
import subprocess
import sys

ROOT = pathlib.Path(__file__).resolve().parents[2]
ROS_NAMES = (
    "rclpy",
    "rosidl_runtime_py",
    "rosgraph_msgs",
    "nav_msgs",
    "sensor_msgs",
    "std_msgs",
    "builtin_interfaces",
)

SCRIPT = f"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in {ROS_NAMES!r}:
            raise ImportError('ROS blocked in this test: ' + name)
        return None
sys.meta_path.insert(0, Block())
from tiltrotor_ros.cli.main import main
import tiltrotor_ros.graph.messages, tiltrotor_ros.graph.parameters, tiltrotor_ros.bag.engine_bag
assert main(['sim', '--gait', 'walk', '--duration', '0.5', '--json']) == 0
assert main(['gait', 'analyze', 'walk', '--scale', '3', '--json']) == 0
loaded = [m for m in sys.modules if m.split('.')[0] in {ROS_NAMES!r}]
assert not loaded, loaded
print('NO-ROS-OK')
"""


def test_engine_runs_with_rclpy_unimportable():
    out = subprocess.run(
        [sys.executable, "-c", SCRIPT], capture_output=True, text=True, timeout=120
    )
    assert out.returncode == 0, out.stderr
    assert "NO-ROS-OK" in out.stdout


def test_core_sources_have_no_ros_import():
    pattern = re.compile(r"^\s*(import|from)\s+(" + "|".join(ROS_NAMES) + r")\b", re.M)
    for folder in ("core", "gaits", "config", "engine", "graph", "bag"):
        for path in (ROOT / "tiltrotor_ros" / folder).rglob("*.py"):
            assert not pattern.search(path.read_text()), path
