"""package.xml (colcon, rosdep) names every dependency pyproject.toml has: the two lists are kept
apart (rosdep keys are not PyPI names), so a test keeps them in step."""

from __future__ import annotations

import re
import tomllib
import xml.etree.ElementTree as ET
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
# ros-jazzy-common-interfaces is a bundle; the contract's message packages are its parts we use
BUNDLES = {"ros-jazzy-common-interfaces": {"std_msgs", "geometry_msgs", "nav_msgs", "sensor_msgs",
                                           "trajectory_msgs", "rosgraph_msgs", "visualization_msgs"}}  # fmt: skip


def _name(requirement: str) -> str:
    return re.split(r"[\[<>=!~; ]", requirement, maxsplit=1)[0].lower().replace("_", "-")


def _keys(xml: ET.Element, *tags: str) -> set[str]:
    return {e.text.strip() for t in tags for e in xml.iter(t) if e.text}


def _covered(name: str, keys: set[str]) -> bool:
    if name in BUNDLES:
        return BUNDLES[name] <= keys
    return bool({f"python3-{name}", f"python3-{name}-pip", name.removeprefix("ros-jazzy-")} & keys)


def test_every_pyproject_dependency_is_in_package_xml():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
    xml = ET.parse(ROOT / "package.xml").getroot()
    run = _keys(xml, "exec_depend", "depend")
    test = _keys(xml, "test_depend", "depend") | _keys(xml, "buildtool_depend")
    extras = project["optional-dependencies"]
    missing = [r for r in project["dependencies"] + extras["ros"] if not _covered(_name(r), run)]
    missing += [r for r in extras["test"] if not _covered(_name(r), test)]
    assert not missing, f"not in package.xml: {missing}"
    assert xml.findtext("version") == project["version"]
    assert xml.find("export/build_type").text == "ament_python"
