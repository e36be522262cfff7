"""Closed-loop flights in the in-process engine: the issue's acceptance numbers."""

from __future__ import annotations

import json
import subprocess
import sys

import numpy as np
import pytest

from tiltrotor_ros.core.state import quat_to_rot
from tiltrotor_ros.engine import RunConfig, simulate


@pytest.fixture(scope="module")
def circle_run():
    return simulate(RunConfig(gait="trot", period_s=1.0, reference="circle", duration_s=90.0))


@pytest.mark.slow
def test_attitude_stays_a_rotation_over_a_90_s_flight(circle_run):
    worst = 0.0
    for q in circle_run.orientation[::97]:
        R = np.array(quat_to_rot(*q)).reshape(3, 3)
        worst = max(worst, float(np.max(np.abs(R.T @ R - np.eye(3)))))
    assert worst < 1e-9
    norms = np.linalg.norm(circle_run.orientation, axis=1)
    assert np.max(np.abs(norms - 1.0)) < 1e-12


@pytest.mark.slow
def test_trot_circle_modified_tracks_below_1_m(circle_run):
    s = circle_run.summary()
    assert circle_run.steps == 90_000 and s["status"] == "ok"
    assert 0.0 < s["sup_error_m"] < 1.0


@pytest.mark.slow
def test_cli_trot_line_modified_40_s_json():
    cmd = [
        sys.executable,
        "-m",
        "tiltrotor_ros.cli.main",
        "sim",
        "--gait",
        "trot",
        "--period",
        "1",
        "--reference",
        "line",
        "--decoupler",
        "modified",
        "--duration",
        "40",
        "--json",
    ]
    out = subprocess.run(cmd, capture_output=True, text=True, check=True, timeout=300)
    s = json.loads(out.stdout)
    for key in ("sup_error_m", "steps", "sim_time_s", "wall_time_s", "status"):
        assert key in s
    assert s["steps"] == 40_000 and s["sim_time_s"] == pytest.approx(40.0)
    assert s["status"] == "ok"
    assert 0.0 < s["sup_error_m"] < 1.0


def test_same_run_twice_is_bit_identical():
    cfg = RunConfig(
        gait="walk",
        period_s=2.0,
        reference="circle",
        duration_s=2.0,
        controller=RunConfig().controller,
    )
    a, b = simulate(cfg), simulate(cfg)
    assert np.array_equal(a.position, b.position)
    assert np.array_equal(a.rotor_cmd, b.rotor_cmd)
    assert np.array_equal(a.orientation, b.orientation)


def test_metric_window_and_steps():
    r = simulate(RunConfig(duration_s=1.0, sup_start_s=0.5))
    # N steps: the state and command at stamps t_0 .. t_{N-1}, as the graph's bag holds them.
    assert r.steps == 1000 and len(r.t) == 1000 and r.t[-1] == pytest.approx(0.999)
    assert r.sim_time_s == pytest.approx(1.0)
    e = r.error
    assert r.summary()["sup_error_m"] == pytest.approx(float(np.max(e[r.t >= 0.5 - 1e-12])))


def test_bs3_agrees_with_rk4_on_a_short_flight():
    a = simulate(RunConfig(gait="walk", duration_s=3.0))
    b = simulate(RunConfig(gait="walk", duration_s=3.0, integrator="rk4"))
    assert np.max(np.abs(a.position - b.position)) < 1e-6


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"period_s": 0.0}, "period"),
        ({"period_s": -1.0}, "period"),
        ({"scale": 0}, "scale"),
        ({"duration_s": 0.0}, "duration"),
        ({"reference": "spiral"}, "reference"),
        ({"integrator": "euler"}, "integrator"),
    ],
)
def test_run_config_rejects_bad_values(kwargs, match):
    with pytest.raises(ValueError, match=match):
        RunConfig(**kwargs)
