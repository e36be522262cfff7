"""Free-running nodes on SCHED_FIFO (``nodes.free.realtime``): every thread of the process while
the loops run, each thread's own policy back afterwards, one warning where it is not allowed.
Run in a child process: the policy is the process's."""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import pytest

pytestmark = pytest.mark.graph

PROG = textwrap.dedent("""
    import json, os, threading
    from tiltrotor_ros.nodes import free
    deny = {deny}
    if deny:
        def refuse(*a):
            raise PermissionError(1, "Operation not permitted")
        os.sched_setscheduler = refuse
    gate = threading.Event()
    before = threading.Thread(target=gate.wait); before.start()
    policies = lambda: sorted({{os.sched_getscheduler(int(t)) for t in os.listdir("/proc/self/task")}})
    warned = []
    with free.realtime(7, warned.append) as applied:
        inside = policies()
        seen = []
        started = threading.Thread(target=lambda: seen.append(os.sched_getscheduler(0)))
        started.start(); started.join()
        priority = os.sched_getparam(0).sched_priority
    after = policies()
    gate.set(); before.join()
    print(json.dumps(dict(applied=applied, inside=inside, started=seen, priority=priority,
                          after=after, warned=warned)))
""")


def _run(deny: bool) -> dict:
    out = subprocess.run([sys.executable, "-c", PROG.format(deny=deny)], capture_output=True,
                         text=True, timeout=120, check=True)  # fmt: skip
    return json.loads(out.stdout.strip().splitlines()[-1])


def _allowed() -> bool:
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, os.sched_param(1))
    except OSError:
        return False
    os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    return True


@pytest.mark.skipif(not _allowed(), reason="this user may not use SCHED_FIFO (CAP_SYS_NICE or "
                    "ulimit -r); the refused case is tested below")  # fmt: skip
def test_every_thread_runs_fifo_inside_and_gets_its_own_policy_back():
    r = _run(deny=False)
    assert r["applied"] and r["warned"] == []
    assert r["inside"] == [os.SCHED_FIFO] and r["priority"] == 7
    assert r["started"] == [os.SCHED_FIFO]  # a thread started inside inherits it
    assert r["after"] == [os.SCHED_OTHER]


def test_refused_it_warns_once_and_changes_nothing():
    r = _run(deny=True)
    assert not r["applied"] and r["inside"] == [os.SCHED_OTHER] == r["after"]
    assert len(r["warned"]) == 1
    assert r["warned"][0].startswith("realtime_priority 7: SCHED_FIFO refused (Operation not "
                                     "permitted; it needs CAP_SYS_NICE"), r["warned"]  # fmt: skip
