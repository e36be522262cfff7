"""The free-running evaluation's count of messages that never arrived (``bag.free_eval``)."""

from __future__ import annotations

import numpy as np

from tiltrotor_ros.bag.free_eval import _grid_missing

T0, MS = 1_000_000_000_000, 1_000_000


def _stamps(ks: list[int]) -> np.ndarray:
    return np.array([T0 + k * MS for k in ks], dtype=np.int64)


def test_a_lost_first_message_counts_a_lost_tail_of_a_cut_flight_does_not():
    """Reported (test_free, 10 % injected odometry loss): odom(t0) dropped, and the count, which
    began at the first stamp that arrived, was one short of the plant's dropped count."""
    end = 10 * MS
    assert _grid_missing(_stamps(list(range(10))), MS, T0, end) == 0
    assert _grid_missing(_stamps(list(range(1, 10))), MS, T0, end) == 1  # odom(t0) lost
    assert _grid_missing(_stamps([0, 1, 3, 4]), MS, T0, end) == 1  # a gap; the tail: cut short
    assert _grid_missing(_stamps([2, 5, 12]), MS, T0, end) == 4  # 0, 1, 3, 4; 12: after the end
    off_grid = np.array([T0 + MS // 2], dtype=np.int64)  # a stamp off the grid is not this topic's
    assert _grid_missing(off_grid, MS, T0, end) == 0
