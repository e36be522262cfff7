"""The engine's controller-plant link (``TransportParams``): delay, loss and measured feedback,
the study axis that places a free-running flight's measured latency."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from tiltrotor_ros.core.controller import OUT_CMD0
from tiltrotor_ros.core.params import TransportParams
from tiltrotor_ros.core.plant import APPLIED_SPEED0
from tiltrotor_ros.engine import RunConfig, simulate

BASE = RunConfig(gait="walk", reference="line", duration_s=2.0)


def _with(**kw) -> RunConfig:
    return dataclasses.replace(BASE, transport=TransportParams(**kw))


def test_the_ideal_link_and_measured_feedback_without_delay_fly_the_lockstep_numbers():
    """With ideal rotors the plant's speed at t_k is the command of step k-1 exactly."""
    a, b = simulate(BASE), simulate(_with(rotor_feedback="measured"))
    assert np.array_equal(a.history.obs, b.history.obs)
    assert np.array_equal(a.history.control, b.history.control)


@pytest.mark.parametrize("d", [1, 3, 10])
def test_a_delay_applies_each_command_d_steps_late(d):
    r = simulate(_with(command_delay_steps=d, rotor_feedback="measured"))
    cmd = r.history.control[:, OUT_CMD0 : OUT_CMD0 + 4]
    speed = r.history.applied[:, APPLIED_SPEED0 : APPLIED_SPEED0 + 4]  # at t_k: what k-1 applied
    # the speed at t_{k+1} is the command applied over [t_k, t_k+1): command k - d
    assert np.array_equal(speed[d + 1 :], cmd[: -d - 1])
    # before the first arrives the plant holds its initial speeds
    assert np.all(np.abs(speed[: d + 1]) == BASE.initial_rotor_speed)


def test_a_lost_command_is_replaced_by_the_newest_that_arrived_and_loss_is_seeded():
    cfg = _with(command_loss=0.3, command_loss_seed=7, rotor_feedback="measured")
    r = simulate(cfg)
    lost = cfg.transport.loss_mask(cfg.steps)
    assert 0.25 < lost.mean() < 0.35
    cmd = r.history.control[:, OUT_CMD0 : OUT_CMD0 + 4]
    speed = r.history.applied[:, APPLIED_SPEED0 : APPLIED_SPEED0 + 4]
    held = np.abs(np.full(4, BASE.initial_rotor_speed))
    for k in range(200):
        if not lost[k]:
            held = cmd[k]
        assert np.array_equal(np.abs(speed[k + 1]), np.abs(held)), k
    again = simulate(cfg)
    assert np.array_equal(again.history.obs, r.history.obs)
    other = simulate(_with(command_loss=0.3, command_loss_seed=8, rotor_feedback="measured"))
    assert not np.array_equal(other.history.obs, r.history.obs)


def test_compiled_and_interpreted_agree_with_a_link():
    cfg = _with(command_delay_steps=2, command_loss=0.1, rotor_feedback="measured")
    cfg = dataclasses.replace(cfg, duration_s=0.2)
    a, b = simulate(cfg), simulate(cfg, backend="python")
    assert np.array_equal(a.history.obs, b.history.obs)


def test_the_graph_refuses_a_modelled_link_and_the_engine_free_timing():
    from tiltrotor_ros.orchestrate.flight import FlightError, fly

    with pytest.raises(FlightError, match="the graph's link is real"):
        fly(_with(command_delay_steps=2), "/nonexistent/never/used")
    with pytest.raises(ValueError, match="node graph's mode"):
        simulate(RunConfig(duration_s=0.1, timing="free"))
