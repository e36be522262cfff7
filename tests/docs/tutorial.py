"""Run a docs page's shell blocks as written, as a newcomer would after the quick start: in a
scratch folder holding what a fresh clone has (``examples/``, ``studies/``, the sample bag) and
``.venv``, the environment the tests run in (the quick start's ``./dev.sh`` builds it). The
ROS 2 command line is not on PyPI: without it, ``ros2`` on PATH is a small script that does what
``ros2 run`` does (find the package in the ament index of AMENT_PREFIX_PATH, run
``<prefix>/lib/PKG/EXE``). A page's ``ROS_DOMAIN_ID=42`` becomes the test's leased domain."""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .pages import ROOT, script, split_output

# What `ros2 run PKG EXE ARGS` does (ros2run): find PKG in the ament index of AMENT_PREFIX_PATH and
# run <prefix>/lib/PKG/EXE (here by exec, so the PID a script holds is the node's own).
ROS2_RUN = """#!/bin/sh
[ "$1" = run ] || { echo "ros2: only 'ros2 run' is available without a ROS 2 install" >&2; exit 2; }
pkg=$2; exe=$3; shift 3
for p in $(echo "$AMENT_PREFIX_PATH" | tr : ' '); do
  [ -f "$p/share/ament_index/resource_index/packages/$pkg" ] && exec "$p/lib/$pkg/$exe" "$@"
done
echo "ros2 run: package '$pkg' not found" >&2
exit 1
"""
CLONE = ("examples", "studies", "config", "bags/sample_trot_line_3s")
DOCS_DOMAIN = "ROS_DOMAIN_ID=42"


@dataclass
class Ran:
    returncode: int
    output: str  # stdout and stderr, as a terminal shows them

    def by_block(self) -> dict[int, str]:
        return split_output(self.output)


def scratch(tmp: Path, prefix: str) -> dict[str, str]:
    """Lay out ``tmp`` as a fresh clone after the quick start; the environment to run in."""
    for part in CLONE:
        src = ROOT / part
        if src.is_dir():
            shutil.copytree(src, tmp / part)
    (tmp / ".venv").symlink_to(prefix)
    env = {k: v for k, v in os.environ.items() if k not in ("VIRTUAL_ENV", "ROS_DOMAIN_ID")}
    # localhost-only discovery whatever the page does (the pages set it too, as a reader must)
    env.update(
        ROS_LOG_DIR=str(tmp / "log"), MPLBACKEND="Agg", ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST"
    )
    if shutil.which("ros2") is None:
        bindir = tmp / "_bin"
        bindir.mkdir()
        (bindir / "ros2").write_text(ROS2_RUN)
        (bindir / "ros2").chmod(0o755)
        env["PATH"] = f"{bindir}:{env.get('PATH', '')}"
    return env


def run_page(page: str, tmp: Path, env: dict[str, str], domain: int | None = None,
             timeout: float = 600.0) -> Ran:  # fmt: skip
    """Every shell block of ``page`` (not marked not to run), in order, in one bash."""
    text = script(page)
    if domain is not None:
        text = text.replace(DOCS_DOMAIN, f"ROS_DOMAIN_ID={domain}")
    proc = subprocess.Popen(["bash", "-c", text], cwd=tmp, env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)  # fmt: skip
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, _ = proc.communicate()
        out += f"\n(timed out after {timeout} s)"
    finally:
        with contextlib.suppress(ProcessLookupError):  # whatever a page left running
            os.killpg(proc.pid, signal.SIGTERM)
    return Ran(proc.returncode, out)
