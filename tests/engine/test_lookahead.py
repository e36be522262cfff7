"""The time-only nodes' lookahead: each stamp once, W steps ahead, never past the flight."""

from __future__ import annotations

import pytest
from hypothesis import given
from hypothesis import strategies as st

from tiltrotor_ros.graph.lookahead import Lookahead


def test_one_step_ahead_publishes_each_stamp_once_and_stops_at_the_end():
    la = Lookahead({"lookahead_steps": 1, "step_ns": 10, "steps": 4})
    got = [la.stamps(s) for s in (0, 10, 20, 30)]
    assert got == [[0, 10], [20], [30], []]


def test_without_lookahead_the_step_is_answered_as_is():
    la = Lookahead({"lookahead_steps": 0, "step_ns": 10, "steps": 4})
    assert [la.stamps(s) for s in (0, 777, 5)] == [[0], [777], [5]]


def test_negative_lookahead_zero_step_or_negative_steps_are_refused():
    with pytest.raises(ValueError, match="lookahead_steps"):
        Lookahead({"lookahead_steps": -1, "step_ns": 10, "steps": 4})
    with pytest.raises(ValueError, match="step_ns"):
        Lookahead({"lookahead_steps": 3, "step_ns": 0, "steps": 4})
    with pytest.raises(ValueError, match="steps"):
        Lookahead({"lookahead_steps": 3, "step_ns": 10, "steps": -1})


@given(
    ahead=st.integers(1, 50),
    steps=st.integers(1, 300),
    seen=st.lists(st.booleans(), min_size=300, max_size=300),
)
def test_every_stamp_exactly_once_in_order_and_ahead_of_its_step(ahead, steps, seen):
    """Whichever odoms the node happens to handle (the last step's always arrives), the union of
    its answers is every stamp of the flight once, in order, each answered no later than its step."""
    la = Lookahead({"lookahead_steps": ahead, "step_ns": 10, "steps": steps})
    out: list[int] = []
    for k in range(steps):
        if seen[k] or k == steps - 1 or k == 0:
            got = la.stamps(10 * k)
            assert all(s <= 10 * (k + ahead) for s in got)
            out += got
            assert 10 * k in out  # the step's own message is out by the time it is handled
    assert out == [10 * k for k in range(steps)]
