"""The time-only nodes' lookahead: each stamp once, one step ahead, never past the flight."""

from __future__ import annotations

from tiltrotor_ros.nodes.lookahead import Lookahead


def test_lookahead_publishes_each_stamp_once_and_stops_at_the_end():
    la = Lookahead({"lookahead": True, "step_ns": 10, "steps": 4})
    got = [la.stamps(s) for s in (0, 10, 20, 30)]
    assert got == [[0, 10], [20], [30], []]
    flat = [s for g in got for s in g]
    assert flat == [0, 10, 20, 30]  # N messages for N steps


def test_without_lookahead_the_step_is_answered_as_is():
    la = Lookahead({"lookahead": False, "step_ns": 10, "steps": 4})
    assert [la.stamps(s) for s in (0, 777, 5)] == [[0], [777], [5]]
