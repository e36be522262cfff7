"""Every tutorial's commands, run as written: each page's shell blocks in order in one bash, in a
scratch folder laid out as a fresh clone after the quick start (``tutorial.scratch``). Each page
must succeed without a traceback, leave what it says it does, and leave no process running. A
page that calls ``ros2`` runs the real ROS 2 command line, and is skipped (saying why) where
there is none."""

from __future__ import annotations

import sys
from pathlib import Path

import pytest

from ..ros2cli import NO_ROS2, ros2_cli
from .pages import shell_blocks, tutorials
from .tutorial import LINGER_S, calls_ros2, run_page, scratch

# Per tutorial: files the page makes, and text its commands print (what the page's text blocks show).
EXPECT: dict[str, tuple[list[str], list[str]]] = {
    "tutorials/first-flight.md": (
        ["bags/first/metadata.yaml", "out/first/path_xy.png", "out/first/error.png"],
        ["tiltrotor 0.1.0", "status ok", "steps", "bags/first", "/tiltrotor/odom"],
    ),
    "tutorials/foxglove.md": (
        ["bags/markers/metadata.yaml", "bags/live/metadata.yaml"],
        [
            "/tiltrotor/vehicle_markers",
            "foxglove_layout.json",
            "paced at 1x real time",
            "published",
        ],
    ),
    "tutorials/ros2-run.md": (
        ["bags/manual/metadata.yaml"],
        ["sup e(t >= 2 s)", "5000 steps"],
    ),
    "tutorials/own-gait.md": (
        ["my_gait.toml", "my_gait.png", "bags/bound/metadata.yaml", "out/bound/path_xy.png"],
        ["invertible at zero attitude", "SINGULAR at zero attitude", "smallest n = 2", "status ok"],
    ),
    "tutorials/own-sweep.md": (
        ["out/my_study/results.csv", "out/my_study_dask/results.csv"],
        ['"runs": 8', "sup e ="],
    ),
    "tutorials/free-running.md": (
        ["bags/free/metadata.yaml", "bags/deployed/metadata.yaml"],
        ["free-running: t = 0 at host time", "command_lost", "late"],
    ),
}


def test_every_tutorial_is_checked_and_runs_something():
    assert set(tutorials()) == set(EXPECT)
    for page in tutorials():
        blocks = shell_blocks(page)
        assert [b for b in blocks if b.not_run is None], page
        assert not any("..." in b.text.replace("...'", "") for b in blocks if b.not_run is None), (
            f"{page}: a command to run must be runnable as written"
        )


@pytest.mark.graph
@pytest.mark.parametrize("page", list(EXPECT))
def test_the_tutorial_runs_as_written(page: str, tmp_path: Path, domain: int):
    pytest.importorskip("rclpy")
    from tiltrotor_ros.orchestrate.executables import package_prefix

    prefix = package_prefix(sys.prefix)
    assert prefix is not None, "tiltrotor_ros must be installed (not editable) to run the tutorials"
    if calls_ros2(page) and ros2_cli() is None:
        pytest.skip(NO_ROS2)
    env = scratch(tmp_path, prefix)
    ran = run_page(page, tmp_path, env, domain=domain)
    tail = ran.output[-6000:]
    assert ran.returncode == 0, tail
    assert "Traceback" not in ran.output, tail
    files, texts = EXPECT[page]
    for f in files:
        assert (tmp_path / f).exists(), (f, tail)
    for t in texts:
        assert t in ran.output, (t, tail)
    # (`kill $(jobs -p)` under the real `ros2 run` ends the wrappers only: before the nodes died
    # with their wrapper, the controller, gait scheduler and reference generator served on.)
    assert not ran.left, f"still running {LINGER_S:.0f} s after the page's shell exited: {ran.left}"
    # (No check that "ROS_DOMAIN_ID=42" is absent from the output: run_page replaced the page's
    # domain with the test's, and `fly` leases a free domain of its own, which may be 42; a full
    # run failed on exactly that.)
