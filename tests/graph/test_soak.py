"""A soak: short flights in a row and 3 at once leave no process, held domain lock or temporary
file behind. (Long series, 100 flights per layout idle and loaded, are ``bench/startup.py``'s,
which makes the same checks; a leak shows from the first flights on.)"""

from __future__ import annotations

import os
import subprocess
import tempfile
import threading

import pytest

from tiltrotor_ros.config import RunConfig
from tiltrotor_ros.orchestrate import fly
from tiltrotor_ros.orchestrate.domains import LOCK_DIR, held

pytestmark = [pytest.mark.graph, pytest.mark.serial]
CFG = RunConfig(gait="walk", reference="line", duration_s=0.3)
IN_A_ROW = 3


def _tiltrotor_temp() -> set[str]:
    return {
        n
        for n in os.listdir(tempfile.gettempdir())
        if n.startswith("tiltrotor") and n != LOCK_DIR.name
    }


def _children() -> list[str]:
    return subprocess.run(
        ["pgrep", "-P", str(os.getpid())], capture_output=True, text=True
    ).stdout.split()


def test_flights_in_a_row_and_three_at_once_leave_nothing_behind(tmp_path, monkeypatch):
    monkeypatch.setenv("ROS_LOG_DIR", str(tmp_path / "log"))
    temp_before = _tiltrotor_temp()
    pids: list[int] = []
    domains: set[int] = set()
    for i in range(IN_A_ROW):
        r = fly(
            CFG, tmp_path / f"seq{i}", on_started=lambda p: pids.extend(c.pid for c in p.values())
        )
        assert r.status == "ok", r.message
        domains.add(r.domain_id)
    results: dict[int, str] = {}

    def one(i: int) -> None:
        r = fly(
            CFG, tmp_path / f"par{i}", on_started=lambda p: pids.extend(c.pid for c in p.values())
        )
        results[i] = r.status if r.status == "ok" else f"{r.status}: {r.message}"
        domains.add(r.domain_id)

    threads = [threading.Thread(target=one, args=(i,)) for i in range(3)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=300)
    assert results == {0: "ok", 1: "ok", 2: "ok"}
    assert len(pids) == (IN_A_ROW + 3) * 6  # five nodes and their lifecycle manager per flight
    assert not _children()  # every node was our child: none is left, not even a zombie
    assert not held(domains, by=os.getpid())  # (another run on the machine may lease one since)
    assert _tiltrotor_temp() <= temp_before
