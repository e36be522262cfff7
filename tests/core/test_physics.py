"""Physics identities of the plant, eqs. (1)-(6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_ros.core.model import body_wrench, derivative
from tiltrotor_ros.core.params import SPIN, VehicleParams
from tiltrotor_ros.core.plant import PlantInputError, observe, plant_step
from tiltrotor_ros.core.state import POS, QUAT, VEL, initial_state, quat_to_rot

P = VehicleParams()


def fly_open_loop(x, rotor_cmd, steps, integrator="bs3"):
    for k in range(steps):
        x = plant_step(x, k * 1e-3, rotor_cmd, (0.0,) * 4, (0.0,) * 4, P, 1e-3, integrator)
    return x


@pytest.mark.parametrize("integrator", ["bs3", "rk4"])
def test_free_fall_follows_minus_half_g_t_squared(integrator):
    x = initial_state(rotor_speed=0.0)
    x = fly_open_loop(x, (0.0,) * 4, 1500, integrator)
    t = 1.5
    assert x[2] == pytest.approx(-0.5 * P.gravity * t * t, abs=1e-10)
    assert x[5] == pytest.approx(-P.gravity * t, abs=1e-10)
    assert np.allclose(x[0:2], 0.0) and np.allclose(x[3:5], 0.0)


def test_hover_speed_value_and_hover_holds():
    w = P.hover_speed
    assert w == pytest.approx(math.sqrt(0.429 * 9.8 / (4 * 8.048e-6)))
    assert w == pytest.approx(361.4, abs=0.05)
    x0 = initial_state(rotor_speed=w)
    x = fly_open_loop(x0.copy(), tuple(s * w for s in SPIN), 10_000)
    assert np.max(np.abs(x[POS])) < 1e-9
    assert np.max(np.abs(x[VEL])) < 1e-9
    assert np.max(np.abs(x[QUAT] - x0[QUAT])) < 1e-12


def _single_rotor(i: int, alpha_i: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
    omega = [0.0] * 4
    omega[i] = SPIN[i] * 300.0
    alpha = [0.0] * 4
    alpha[i] = alpha_i
    return body_wrench(alpha, omega, P)


@pytest.mark.parametrize(
    ("rotor", "axis", "sign"),
    [(0, 1, -1.0), (1, 0, 1.0), (2, 1, 1.0), (3, 0, -1.0)],
)
def test_small_tilt_force_directions(rotor, axis, sign):
    """Rotor 1 [0, -s, c], rotor 2 [s, 0, c], rotor 3 [0, s, c], rotor 4 [-s, 0, c] (notes 1)."""
    f, _ = _single_rotor(rotor, 0.05)
    thrust = P.kf * 300.0**2
    assert f[axis] == pytest.approx(sign * thrust * math.sin(0.05), rel=1e-12)
    assert f[2] == pytest.approx(thrust * math.cos(0.05), rel=1e-12)
    assert f[1 - axis] == 0.0


@pytest.mark.parametrize("rotor", range(4))
def test_yaw_reaction_opposes_spin(rotor):
    """Rotors 1, 3 spin clockwise (omega < 0): their drag reaction yaws the body +z; 2, 4: -z."""
    _, tau = _single_rotor(rotor, 0.0)
    assert math.copysign(1.0, tau[2]) == -SPIN[rotor]
    assert abs(tau[2]) == pytest.approx(P.km * 300.0**2, rel=1e-12)


def test_lever_arm_torques():
    """Thrust at +x pitches nose down (tau_y < 0); thrust at +y rolls right side down (tau_x > 0)."""
    _, t1 = _single_rotor(0, 0.0)
    _, t2 = _single_rotor(1, 0.0)
    assert t1[1] == pytest.approx(-P.arm_m * P.kf * 300.0**2)
    assert t2[0] == pytest.approx(P.arm_m * P.kf * 300.0**2)


def test_opposite_equal_tilts_give_yaw_not_force_and_opposite_give_force():
    omega = tuple(s * 360.0 for s in SPIN)
    f_eq, t_eq = body_wrench((0.2, 0.0, 0.2, 0.0), omega, P)
    f_op, _ = body_wrench((0.2, 0.0, -0.2, 0.0), omega, P)
    assert abs(f_eq[1]) < 1e-15 and abs(t_eq[2]) > 1e-3
    assert f_op[1] == pytest.approx(-2 * P.kf * 360.0**2 * math.sin(0.2))


def test_derivative_is_pure_and_time_invariant(rng):
    x = initial_state(euler=(0.1, -0.2, 0.3), rotor_speed=350.0, tilt=(0.1, -0.1, 0.2, 0.05))
    u = rng.normal(size=8)
    a = derivative(0.0, x.copy(), u, P)
    b = derivative(123.4, x.copy(), u, P)
    assert np.array_equal(a, b)


def test_gyroscopic_option_changes_only_rates():
    x = initial_state(rotor_speed=360.0)
    x[10:13] = (1.0, 2.0, 3.0)
    a = derivative(0.0, x, np.zeros(8), P)
    b = derivative(0.0, x, np.zeros(8), VehicleParams(gyroscopic=True))
    assert np.array_equal(a[:10], b[:10]) and not np.array_equal(a[10:13], b[10:13])


def test_plant_rejects_bad_commands():
    x = initial_state()
    with pytest.raises(PlantInputError, match="expected 4"):
        plant_step(x, 0.0, (1.0, 2.0, 3.0), (0.0,) * 4, (0.0,) * 4, P)
    with pytest.raises(PlantInputError, match="non-finite"):
        plant_step(x, 0.0, (1.0, math.nan, 3.0, 4.0), (0.0,) * 4, (0.0,) * 4, P)
    with pytest.raises(PlantInputError, match="tilt"):
        plant_step(x, 0.0, (1.0,) * 4, (0.0, math.inf, 0.0, 0.0), (0.0,) * 4, P)


def test_rotor_ramp_reaches_command_exactly():
    x = initial_state()
    cmd = (-310.0, 305.0, -299.0, 301.5)
    x1 = plant_step(x, 0.0, cmd, (0.0,) * 4, (0.0,) * 4, P)
    assert tuple(x1[13:17]) == cmd


def test_observation_body_velocity_round_trip(rng):
    x = initial_state(euler=(0.3, -0.4, 2.0))
    x[VEL] = rng.normal(size=3)
    obs = observe(x)
    R = np.array(quat_to_rot(*obs.orientation)).reshape(3, 3)
    assert np.allclose(R @ np.array(obs.velocity_body), x[VEL], atol=1e-14)
