"""The README's examples, run as written: every ``tiltrotor`` line of *Using it*, in order, in a
scratch folder holding what the lines name (``examples/``), through the command a user runs.
Each exits 0 without a traceback, and a ``--json`` line prints one JSON document."""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def readme_commands(section: str = "## Using it") -> list[list[str]]:
    text = (ROOT / "README.md").read_text()
    block = re.search(re.escape(section) + r"\n+```bash\n(.*?)```", text, re.S)
    assert block, f"README has no bash block under {section!r}"
    lines = [ln.split("  #")[0].strip() for ln in block.group(1).splitlines()]
    return [shlex.split(ln) for ln in lines if ln.startswith("tiltrotor ")]


def test_the_block_is_what_this_test_runs():
    cmds = readme_commands()
    assert len(cmds) >= 15 and {c[1] for c in cmds} >= {
        "sim",
        "fly",
        "eval",
        "replay",
        "bag",
        "gait",
    }
    assert not [c for c in cmds if "..." in c], "a README example must be runnable as written"


@pytest.mark.graph
def test_every_readme_example_runs_as_written(tmp_path):
    pytest.importorskip("rclpy")
    shutil.copytree(ROOT / "examples", tmp_path / "examples")
    env = {**os.environ, "ROS_LOG_DIR": str(tmp_path / "log"), "MPLBACKEND": "Agg"}
    for cmd in readme_commands():
        r = subprocess.run([sys.executable, "-m", "tiltrotor_ros.cli.main", *cmd[1:]], cwd=tmp_path,
                           env=env, capture_output=True, text=True, timeout=300)  # fmt: skip
        shown = " ".join(cmd)
        assert r.returncode == 0, (shown, r.stdout[-2000:], r.stderr[-2000:])
        assert "Traceback" not in r.stderr, (shown, r.stderr)
        if "--json" in cmd:
            json.loads(r.stdout)
    assert (tmp_path / "bags" / "x" / "metadata.yaml").is_file()
    assert (tmp_path / "out" / "x" / "path_xy.png").is_file() and (tmp_path / "tg.png").is_file()


# What `ros2 run PKG EXE ARGS` does (ros2run): find PKG in the ament index of AMENT_PREFIX_PATH and
# run <prefix>/lib/PKG/EXE (here by exec, so the PID a script holds is the node's own).
ROS2_RUN = """#!/bin/sh
[ "$1" = run ] || exit 2
pkg=$2; exe=$3; shift 3
for p in $(echo "$AMENT_PREFIX_PATH" | tr : ' '); do
  [ -f "$p/share/ament_index/resource_index/packages/$pkg" ] && exec "$p/lib/$pkg/$exe" "$@"
done
echo "ros2 run: package '$pkg' not found" >&2
exit 1
"""


def readme_block(marker: str) -> str:
    text = (ROOT / "README.md").read_text()
    i = text.index(marker)
    return text[text.rindex("```bash\n", 0, i) + 8 : text.index("```", i)]


@pytest.mark.graph
def test_the_readme_ros2_run_block_flies_as_written(tmp_path, domain):
    """The five nodes as the README starts them with ``ros2 run`` (the ROS 2 command line is not on
    PyPI: a small script does what it does, through AMENT_PREFIX_PATH and the ament index),
    the flight's length set once, then ``tiltrotor eval`` of the bag."""
    pytest.importorskip("rclpy")
    from tiltrotor_ros.orchestrate.executables import package_prefix

    prefix = package_prefix(sys.prefix)
    if prefix is None:
        pytest.skip("tiltrotor_ros is not installed (editable installs lay no ament index marker)")
    block = readme_block("ros2 run tiltrotor_ros recorder")
    assert "ROS_DOMAIN_ID=42" in block and "tiltrotor eval bags/manual" in block
    (tmp_path / ".venv").symlink_to(prefix)
    bindir = tmp_path / "bin"
    bindir.mkdir()
    (bindir / "ros2").write_text(ROS2_RUN)
    (bindir / "ros2").chmod(0o755)
    script = block.replace("ROS_DOMAIN_ID=42", f"ROS_DOMAIN_ID={domain}").replace(
        "tiltrotor eval", f"{sys.executable} -m tiltrotor_ros.cli.main eval"
    )
    env = {
        **os.environ,
        "ROS_LOG_DIR": str(tmp_path / "log"),
        "PATH": f"{bindir}:{os.environ['PATH']}",
    }
    r = subprocess.run(["bash", "-c", "set -e\n" + script], cwd=tmp_path, env=env,
                       capture_output=True, text=True, timeout=240)  # fmt: skip
    assert r.returncode == 0, (r.stdout[-3000:], r.stderr[-3000:])
    assert "sup e(t >= 2 s)" in r.stdout and "5000 steps" in r.stdout, r.stdout
