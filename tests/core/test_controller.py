"""Closed-loop behaviour of the feedback-linearization controller and its guard."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.integrate import solve_ivp

from tiltrotor_ros.core.controller import (
    NONFINITE,
    SINGULAR,
    ControllerConfig,
    control_step,
)
from tiltrotor_ros.core.gains import PAPER_GAINS, channel_poles, error_coefficients, is_hurwitz
from tiltrotor_ros.core.params import SPIN, VehicleParams
from tiltrotor_ros.core.plant import Observation, observe, plant_step
from tiltrotor_ros.core.references import HoverReference
from tiltrotor_ros.core.state import initial_state, quat_to_rot, rot_to_euler

P = VehicleParams()
ZERO4 = (0.0,) * 4


def fly_attitude(cfg: ControllerConfig, x, seconds: float, override=None, ref=None):
    """Fly at alpha = 0; return times and (phi, theta, psi, Z) per stamp."""
    ref = ref or HoverReference()
    n = round(seconds / 1e-3)
    out = np.empty((n + 1, 4))
    for k in range(n + 1):
        t = k * 1e-3
        obs = observe(x)
        out[k, :3] = rot_to_euler(quat_to_rot(*obs.orientation))
        out[k, 3] = obs.position[2]
        if k == n or not np.all(np.isfinite(x)) or abs(out[k, 0]) > 1.4:
            return np.arange(k + 1) * 1e-3, out[: k + 1]
        c = control_step(obs, ZERO4, ZERO4, ref.sample(t), cfg, P, attitude_override=override)
        x = plant_step(x, c.rotor_cmd, ZERO4, ZERO4, P)
    return np.arange(n + 1) * 1e-3, out


def linear_error(c, e0: float, t: np.ndarray) -> np.ndarray:
    c2, c1, c0 = c
    sol = solve_ivp(
        lambda _t, z: [z[1], z[2], -c2 * z[2] - c1 * z[1] - c0 * z[0]],
        (0, t[-1]),
        [e0, 0.0, 0.0],
        t_eval=t,
        rtol=1e-10,
        atol=1e-12,
    )
    return sol.y[0]


def test_only_the_cascade_reading_of_the_printed_table_is_hurwitz():
    assert is_hurwitz(PAPER_GAINS, "cascade")
    assert error_coefficients(PAPER_GAINS, "cascade")[2][0] == 500.0
    assert not is_hurwitz(PAPER_GAINS, "literal")  # roll/pitch roots near 1.03 +- 3.91j
    # Reversed keeps the printed yaw gains (1, 1, 1): s^3 + s^2 + s + 1 = (s + 1)(s^2 + 1), a pair
    # on the imaginary axis. A root finder returns its real parts as about -1e-15, which a check
    # without a margin took for stable; marginal is not stable.
    yaw = np.sort_complex(channel_poles(PAPER_GAINS, "reversed")[2])
    assert yaw == pytest.approx([-1.0, -1j, 1j], abs=1e-9)
    assert not is_hurwitz(PAPER_GAINS, "reversed")
    roll_pitch_z = channel_poles(PAPER_GAINS, "reversed")
    assert all(np.all(roll_pitch_z[i].real < -0.05) for i in (0, 1, 3))


@pytest.mark.parametrize("channel", ["roll", "pitch"])
def test_attitude_step_matches_designed_error_dynamics(channel):
    """alpha = 0, hover speeds: a 0.1 rad attitude step follows s^3 + c2 s^2 + c1 s + c0."""
    cfg = ControllerConfig()
    step = 0.1
    axes = [(0.0,) * 4, (0.0,) * 4]
    i = 0 if channel == "roll" else 1
    axes[i] = (step, 0.0, 0.0, 0.0)
    x = initial_state(rotor_speed=P.hover_speed)
    t, y = fly_attitude(cfg, x, 4.0, override=tuple(axes))
    c2, c1, c0 = (v[i] for v in error_coefficients(cfg.gains, cfg.reading))
    expected = step - linear_error((c2, c1, c0), step, t)
    assert np.max(np.abs(y[:, i] - expected)) < 2e-3 * step
    assert y[-1, i] == pytest.approx(step, abs=0.03 * step)


def test_altitude_step_matches_designed_error_dynamics():
    cfg = ControllerConfig()
    x = initial_state(rotor_speed=P.hover_speed)
    t, y = fly_attitude(cfg, x, 6.0, ref=HoverReference(z=0.5))
    c2, c1, c0 = (v[3] for v in error_coefficients(cfg.gains, cfg.reading))
    expected = 0.5 - linear_error((c2, c1, c0), 0.5, t)
    assert np.max(np.abs(y[:, 3] - expected)) < 2e-3 * 0.5  # 1 ms zero-order hold
    assert np.max(np.abs(y[:, :3])) < 1e-9  # attitude undisturbed


def test_printed_gains_read_literally_diverge():
    cfg = ControllerConfig(reading="literal")
    x = initial_state(euler=(0.01, 0.0, 0.0), rotor_speed=P.hover_speed)
    _, y = fly_attitude(cfg, x, 8.0, override=((0.0,) * 4, (0.0,) * 4))
    # e^{1.03 t} growth: from 0.01 rad it leaves a 1 rad band well within 8 s.
    assert np.max(np.abs(y[:, 0])) > 1.0


def test_cascade_reading_holds_the_same_initial_error():
    x = initial_state(euler=(0.01, 0.0, 0.0), rotor_speed=P.hover_speed)
    _, y = fly_attitude(ControllerConfig(), x, 8.0, override=((0.0,) * 4, (0.0,) * 4))
    assert np.max(np.abs(y[:, 0])) <= 0.0101 and abs(y[-1, 0]) < 1e-3


def _obs(euler=(0.0, 0.0, 0.0), speed=361.0, rates=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0)):
    x = initial_state(euler=euler, rotor_speed=speed)
    o = observe(x)
    return Observation(o.position, o.orientation, vel, rates, o.rotor_speeds, o.tilt)


def test_singular_tilt_raises_flag_and_stays_finite():
    # Walk unscaled is singular at zero attitude; find its most singular sampled instant.
    from tiltrotor_ros.core.decoupling import decoupling_det
    from tiltrotor_ros.gaits import Gait, load_gait

    _, alpha, rate = Gait(load_gait("walk"), 1.0, 1).sample_period()
    i = int(np.argmin([abs(decoupling_det(a, 0, 0, P)) for a in alpha]))
    out = control_step(
        _obs(), alpha[i], rate[i], HoverReference().sample(0.0), ControllerConfig(), P
    )
    assert out.status & SINGULAR
    assert all(
        math.isfinite(v) for v in (*out.rotor_cmd, *out.rotor_accel, out.det, out.det_normalized)
    )
    assert abs(out.det_normalized) < ControllerConfig().singular_threshold


def test_nonfinite_observation_holds_rotors():
    o = _obs()
    bad = Observation(
        o.position, o.orientation, (math.nan, 0.0, 0.0), o.rates_body, o.rotor_speeds, o.tilt
    )
    out = control_step(bad, ZERO4, ZERO4, HoverReference().sample(0.0), ControllerConfig(), P)
    assert out.status & NONFINITE
    assert out.rotor_cmd == o.rotor_speeds


finite = st.floats(min_value=-1e3, max_value=1e3, allow_nan=False)
anyfloat = st.floats(allow_nan=True, allow_infinity=True, width=64)


@settings(max_examples=150, deadline=None)
@given(
    euler=st.tuples(*(st.floats(-1.5, 1.5),) * 3),
    rates=st.tuples(*(finite,) * 3),
    vel=st.tuples(*(finite,) * 3),
    speeds=st.tuples(*(st.one_of(st.floats(0.0, 3000.0), anyfloat),) * 4),
    tilt=st.tuples(*(st.floats(-1.6, 1.6),) * 4),
    rate=st.tuples(*(st.one_of(finite, anyfloat),) * 4),
    decoupler=st.sampled_from(["conventional", "modified"]),
)
def test_no_nan_or_inf_ever_leaves_the_controller(euler, rates, vel, speeds, tilt, rate, decoupler):
    o = _obs(euler=euler, rates=rates, vel=vel)
    o = Observation(
        o.position,
        o.orientation,
        o.velocity_body,
        o.rates_body,
        tuple(s * abs(v) if math.isfinite(v) else v for s, v in zip(SPIN, speeds, strict=True)),
        o.tilt,
    )
    cfg = ControllerConfig(decoupler=decoupler, tilt_rate_ff=True)
    out = control_step(o, tilt, rate, HoverReference().sample(0.0), cfg, P)
    values = (
        *out.rotor_cmd,
        *out.rotor_accel,
        out.det,
        out.det_normalized,
        *out.attitude_ref,
        out.z_ref,
        *out.lateral_force,
        *out.accel_cmd,
    )
    assert all(math.isfinite(v) for v in values)
    assert all(
        cfg.omega_min <= s * c <= cfg.omega_max for s, c in zip(SPIN, out.rotor_cmd, strict=True)
    )


def test_config_rejects_unknown_names():
    with pytest.raises(ValueError, match="decoupler"):
        ControllerConfig(decoupler="magic")
    with pytest.raises(ValueError, match="reading"):
        ControllerConfig(reading="sideways")  # type: ignore[arg-type]
