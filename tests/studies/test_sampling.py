"""Sampling: grid, random, Latin hypercube (seeded, stratified), one at a time."""

from __future__ import annotations

import numpy as np

from tiltrotor_ros.studies import parse_study
from tiltrotor_ros.studies.sampling import draw

AXES = """
[axes]
kp = { range = [0.1, 1.0], log = true, points = 4 }
kd = { range = [1.0, 2.0], points = 3, baseline = 1.5 }
"walk.signs" = { values = ["notes", "mirrored"] }
"""


def study(sampling: str, extra: str = ""):
    samples = "samples = 50\nseed = 11\n" if sampling in ("random", "lhs") else ""
    return parse_study(f'[study]\nsampling = "{sampling}"\n{samples}{extra}\n{AXES}', "s.toml")


def test_grid_is_the_product_of_the_axes():
    s = draw(study("grid"))
    assert len(s) == 4 * 3 * 2
    assert {x["kd"] for x in s} == {1.0, 1.5, 2.0}
    assert len({tuple(sorted(x.items())) for x in s}) == len(s)


def test_lhs_is_seeded_and_stratified_on_every_axis():
    a, b = draw(study("lhs")), draw(study("lhs"))
    assert a == b
    kp = np.array([x["kp"] for x in a])
    assert kp.min() >= 0.1 and kp.max() <= 1.0
    # one sample per stratum of the log range
    strata = np.floor(np.log10(kp / 0.1) / np.log10(10.0) * 50).clip(0, 49)
    assert len(set(strata.astype(int))) >= 48  # (6-digit rounding may move one across a boundary)
    signs = [x["walk.signs"] for x in a]
    assert signs.count("notes") == 25 and signs.count("mirrored") == 25
    other = parse_study(f'[study]\nsampling = "lhs"\nsamples = 50\nseed = 12\n{AXES}', "s.toml")
    assert draw(other) != a


def test_random_draws_in_range_and_keeps_six_digits():
    s = draw(study("random"))
    assert len(s) == 50
    for x in s:
        assert 1.0 <= x["kd"] <= 2.0
        assert x["kd"] == float(f"{x['kd']:.6g}")


def test_oat_moves_one_axis_at_a_time_from_the_baseline():
    s = draw(study("oat"))
    base = s[0]
    assert base == {"kp": 0.25, "kd": 1.5, "walk.signs": None}
    for x in s[1:]:
        assert sum(x[k] != base[k] for k in base) == 1
    assert len(s) == 1 + 4 + 2 + 2  # kd's 1.5 is the baseline itself: not repeated


def test_baseline_sample_comes_first_when_asked():
    s = draw(study("lhs", "baseline = true"))
    assert len(s) == 51 and s[0] == {"kp": 0.25, "kd": 1.5, "walk.signs": None}
