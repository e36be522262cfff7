"""Graph-test fixtures: every ROS process here is localhost-only on a domain of its own."""

from __future__ import annotations

import os
import subprocess
import threading
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import IO

import pytest

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"  # before anything imports rclpy

rclpy = pytest.importorskip("rclpy", reason="ROS 2 (rclpy) is not installed: pip install '.[ros]'")

from tiltrotor_ros.graph.parameters import params_yaml, values  # noqa: E402
from tiltrotor_ros.orchestrate.domains import DomainLease  # noqa: E402
from tiltrotor_ros.orchestrate.executables import command  # noqa: E402
from tiltrotor_ros.orchestrate.flight import child_env  # noqa: E402

NS = "/tiltrotor"


class Lines:
    """The lines a process writes to a pipe, read as they come (a thread), so a test can wait for
    an event ("ready") instead of sleeping a wall-clock budget a slow host may miss."""

    def __init__(self, stream: IO[bytes] | IO[str]) -> None:
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self._done = False
        threading.Thread(target=self._read, args=(stream,), daemon=True).start()

    def _read(self, stream: IO[bytes] | IO[str]) -> None:
        for line in stream:
            text = line.decode(errors="replace") if isinstance(line, bytes) else line
            with self._cond:
                self.lines.append(text.rstrip("\n"))
                self._cond.notify_all()
        with self._cond:
            self._done = True
            self._cond.notify_all()

    def wait_for(self, text: str, timeout: float = 120.0) -> bool:
        """True once a line contains ``text``; False when the stream ends or ``timeout`` passes."""
        end = time.monotonic() + timeout
        with self._cond:
            while not any(text in ln for ln in self.lines):
                left = end - time.monotonic()
                if self._done or left <= 0:
                    return False
                self._cond.wait(left)
            return True

    def wait_closed(self, timeout: float = 30.0) -> str:
        end = time.monotonic() + timeout
        with self._cond:
            while not self._done and time.monotonic() < end:
                self._cond.wait(end - time.monotonic())
            return "\n".join(self.lines)


@pytest.fixture
def domain() -> Iterator[int]:
    with DomainLease() as d:
        yield d.id


class Peer:
    """An in-test rclpy context on the test's domain, for fake peers."""

    def __init__(self, domain_id: int) -> None:
        from rclpy.executors import SingleThreadedExecutor

        self.context = rclpy.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node("fake_peer", namespace=NS, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)

    def spin_until(self, cond: Callable[[], bool], timeout: float = 120.0) -> bool:
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return True
            self.executor.spin_once(timeout_sec=0.02)
        return cond()

    def close(self) -> None:
        self.node.destroy_node()
        rclpy.shutdown(context=self.context)


@pytest.fixture
def peer(domain: int) -> Iterator[Peer]:
    p = Peer(domain)
    yield p
    p.close()


@pytest.fixture
def start_node(domain: int, tmp_path: Path) -> Iterator[Callable[..., subprocess.Popen]]:
    """start_node(kind, **params) -> the node's process, started as ros2 run would."""
    procs: list[subprocess.Popen] = []

    def start(kind: str, **params) -> subprocess.Popen:
        f = tmp_path / f"{kind}.yaml"
        f.write_text(params_yaml({kind: values(kind, params)}, NS))
        argv = [*command(kind), "--ros-args", "-r", f"__ns:={NS}", "--params-file", str(f)]
        p = subprocess.Popen(
            argv, env=child_env(domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE
        )
        procs.append(p)
        return p

    yield start
    for p in procs:
        if p.poll() is None:
            p.terminate()
            try:
                p.wait(timeout=5)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait()
