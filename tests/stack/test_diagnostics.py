"""A node's health report (``graph.diagnostics``, ROS-free): levels against the declared
thresholds, what a window counts, when a lockstep report is due, and the standard message."""

from __future__ import annotations

import pytest

from msgs_schema import messages as M
from tiltrotor_ros.graph.diagnostics import ERROR, OK, WARN, Finding, Health, judge_loop
from tiltrotor_ros.graph.loop import LoopClock, Recent
from tiltrotor_ros.graph.parameters import DiagnosticsOptions

OPTIONS = DiagnosticsOptions()
MS = 1e-3


def _window(periods: list[float], executions: list[float], missed: int = 0) -> Recent:
    w = Recent(missed=missed)
    for p in periods:
        w.periodicity.add(p)
    for e in executions:
        w.execution.add(e)
    return w


def _levels(findings: list[Finding]) -> list[int]:
    return [f.level for f in findings]


@pytest.mark.parametrize(
    ("mean_ms", "level"), [(1.04, OK), (1.06, WARN), (1.11, ERROR), (0.89, ERROR)]
)
def test_the_mean_period_is_judged_against_ros2_controls_thresholds(mean_ms, level):
    found = judge_loop("plant", 1 * MS, _window([mean_ms * MS] * 10, [0.1 * MS]), OPTIONS)
    assert max(_levels(found), default=OK) == level, found
    if level:
        assert found[0].text.startswith("plant: mean period off by ")


def test_jitter_execution_time_and_skipped_cycles_each_raise_the_level():
    jitter = [0.9 * MS, 1.1 * MS] * 10  # mean on time, std ~10.3 % of the period: ERROR
    assert _levels(judge_loop("l", MS, _window(jitter, [0.1 * MS]), OPTIONS)) == [ERROR]
    slow = judge_loop("l", MS, _window([MS] * 5, [0.85 * MS] * 5), OPTIONS)
    assert _levels(slow) == [WARN] and "mean execution 85 % of its period" in slow[0].text
    assert _levels(judge_loop("l", MS, _window([MS] * 5, [1.2 * MS] * 5), OPTIONS)) == [ERROR]
    skipped = judge_loop("l", MS, _window([MS] * 5, [0.1 * MS] * 5, missed=3), OPTIONS)
    assert [(f.level, f.text) for f in skipped] == [(WARN, "l: 3 cycle(s) skipped")]


def test_a_lockstep_step_has_no_period_to_miss():
    assert judge_loop("step", None, _window([50 * MS] * 5, [40 * MS] * 5, missed=2), OPTIONS) == []


def test_declared_thresholds_are_checked():
    with pytest.raises(ValueError, match="periodicity_error_pct must be >="):
        DiagnosticsOptions(periodicity_warn_pct=20.0)
    tight = DiagnosticsOptions(periodicity_warn_pct=1.0, periodicity_error_pct=2.0)
    assert _levels(judge_loop("l", MS, _window([1.015 * MS] * 4, [0.1 * MS]), tight)) == [WARN]


class _Clock:
    def __init__(self) -> None:
        self.t = 100.0

    def __call__(self) -> float:
        return self.t


def test_a_report_counts_its_window_and_takes_its_level_from_the_worst_finding():
    clock = _Clock()
    h = Health("/tiltrotor/controller", "lockstep", OPTIONS, clock=clock)
    probe_says: list[Finding] = []
    h.probes.append(lambda: ([("pending stamps", "3")], list(probe_says)))
    for _ in range(1000):
        h.count_in("/tiltrotor/odom")
        h.step.begin()
        h.step.end()
    h.count_out("/tiltrotor/rotor_cmd")
    clock.t += 2.0
    level, name, message, hw, values = h.status()
    v = dict(values)
    assert (level, name, message, hw) == (OK, "/tiltrotor/controller", "ok", "tiltrotor")
    assert (
        v["in /tiltrotor/odom messages"] == "1000" and v["in /tiltrotor/odom rate [Hz]"] == "500.0"
    )
    assert v["out /tiltrotor/rotor_cmd messages"] == "1" and v["step steps"] == "1000"
    assert v["lifecycle state"] == "unmanaged" and v["report"] == "1" and v["pending stamps"] == "3"
    # the next window: rates over it only; the worst finding first
    probe_says[:] = [Finding(WARN, "a warning"), Finding(ERROR, "an error")]
    for _ in range(10):
        h.count_in("/tiltrotor/odom")
    clock.t += 1.0
    level, _, message, _, values = h.status()
    v = dict(values)
    assert level == ERROR and message == "an error; a warning"
    assert (
        v["in /tiltrotor/odom messages"] == "1010" and v["in /tiltrotor/odom rate [Hz]"] == "10.0"
    )
    assert v["step period mean [ms]"] == "" and v["report"] == "2"  # no step in this window


def test_free_loops_are_reported_and_judged_per_window():
    clock = _Clock()
    loop = LoopClock(1 * MS, clock=clock, name="plant")
    loop.start()
    for _ in range(20):  # every cycle 1.5 periods apart: late, skipping every other one
        clock.t += 1.5 * MS
        loop.begin()
        clock.t += 0.2 * MS
        loop.end()
    h = Health("/tiltrotor/sim_node", "free", OPTIONS, clock=clock)
    h.loops = lambda: [("plant", loop)]
    level, _, message, _, values = h.status()
    v = dict(values)
    assert level == ERROR and "plant: mean period off by" in message and "skipped" in message
    assert float(v["plant period mean [ms]"]) == pytest.approx(1.7, rel=1e-6)
    assert v["plant period target [ms]"] == "1.0000" and int(v["plant skipped cycles"]) > 0
    level, _, message, _, _ = h.status()  # an empty window: nothing to judge
    assert (level, message) == (OK, "ok")


def test_a_lockstep_report_is_due_at_each_whole_period_of_the_stamps():
    h = Health("/n", "lockstep", DiagnosticsOptions(diagnostics_period_s=0.5))
    due = []
    for stamp in range(0, 2_100_000_000, 100_000_000):  # 0 .. 2.0 s every 0.1 s
        if h.due(stamp):
            due.append(stamp)
            h.reported_at(stamp)
    assert due == [0, 500_000_000, 1_000_000_000, 1_500_000_000, 2_000_000_000]
    h.reported_at(2_300_000_000)  # a late report moves the next one to the next whole period
    assert not h.due(2_400_000_000) and h.due(2_500_000_000)
    h.rearm()  # a new flight
    assert h.due(0)
    assert not Health("/n", "lockstep", DiagnosticsOptions(diagnostics_period_s=0.0)).due(0)


def test_the_report_is_a_standard_diagnostic_array():
    rclpy_serialization = pytest.importorskip("rclpy.serialization")
    from diagnostic_msgs.msg import DiagnosticArray

    h = Health("/tiltrotor/gait_scheduler", "lockstep", OPTIONS)
    h.count_out("/tiltrotor/tilt_setpoint")
    data = M.diagnostic_array(3_000_000_000, [h.status()])
    msg = rclpy_serialization.deserialize_message(data, DiagnosticArray)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (3, 0)
    (s,) = msg.status
    assert s.name == "/tiltrotor/gait_scheduler" and s.level == b"\x00" and s.message == "ok"
    assert {kv.key: kv.value for kv in s.values}["out /tiltrotor/tilt_setpoint messages"] == "1"
    stamp, statuses = M.decode_diagnostic_array(data)
    assert stamp == 3_000_000_000 and statuses[0]["values"]["timing"] == "lockstep"
