"""Physics identities of the plant, eqs. (1)-(6)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_ros.core.model import body_wrench, state_derivative
from tiltrotor_ros.core.params import SPIN, VehicleParams
from tiltrotor_ros.core.plant import PlantInputError, observe, plant_step
from tiltrotor_ros.core.state import POS, QUAT, RATES, VEL, initial_state, quat_to_rot

P = VehicleParams()


def fly_open_loop(x, rotor_cmd, steps, integrator="bs3"):
    for _ in range(steps):
        x = plant_step(x, rotor_cmd, (0.0,) * 4, (0.0,) * 4, P, 1e-3, integrator)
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


def _rotate(q, v):
    return np.array(quat_to_rot(*q)).reshape(3, 3) @ v


@pytest.mark.parametrize("integrator", ["bs3", "rk4"])
def test_attitude_follows_constant_body_rates(integrator):
    """No torque (rotors off) and no gyroscopic term: omega_B stays constant and
    R(t) = R0 exp(t hat(omega)), eq. (6)."""
    from scipy.spatial.transform import Rotation

    x = initial_state(euler=(0.2, -0.3, 0.4), rotor_speed=0.0)
    w = np.array([0.3, -0.2, 0.5])
    x[RATES] = w
    q0 = x[QUAT].copy()
    x = fly_open_loop(x, (0.0,) * 4, 2000, integrator)
    expect = Rotation.from_quat([*q0[1:], q0[0]]) * Rotation.from_rotvec(w * 2.0)
    got = Rotation.from_quat([*x[QUAT][1:], x[QUAT][0]])
    assert (expect.inv() * got).magnitude() < 1e-9
    assert np.array_equal(x[RATES], w)


def test_gyroscopic_term_conserves_world_angular_momentum():
    """Torque-free rigid body with the full Euler equations: L_world = R I omega is constant
    (a wrong sign of omega x I omega would conserve |L| and the energy, but not L_world)."""
    p = VehicleParams(gyroscopic=True)
    x = initial_state(rotor_speed=0.0)
    x[RATES] = (2.0, -1.0, 3.0)
    inertia = np.array(p.inertia)
    L0 = _rotate(x[QUAT], inertia * x[RATES])
    for _ in range(2000):
        x = plant_step(x, (0.0,) * 4, (0.0,) * 4, (0.0,) * 4, p, 1e-3, "rk4")
    L = _rotate(x[QUAT], inertia * x[RATES])
    assert np.max(np.abs(L - L0)) < 1e-9 * np.linalg.norm(L0)
    assert not np.allclose(x[RATES], (2.0, -1.0, 3.0))  # the body rates did precess


def test_gyroscopic_option_changes_only_rates():
    x = initial_state(rotor_speed=360.0)
    x[10:13] = (1.0, 2.0, 3.0)
    a = state_derivative(x, np.zeros(8), P)
    b = state_derivative(x, np.zeros(8), VehicleParams(gyroscopic=True))
    assert np.array_equal(a[:10], b[:10]) and not np.array_equal(a[10:13], b[10:13])


def test_plant_rejects_bad_commands():
    x = initial_state()
    with pytest.raises(PlantInputError, match="expected 4"):
        plant_step(x, (1.0, 2.0, 3.0), (0.0,) * 4, (0.0,) * 4, P)
    with pytest.raises(PlantInputError, match="non-finite"):
        plant_step(x, (1.0, math.nan, 3.0, 4.0), (0.0,) * 4, (0.0,) * 4, P)
    with pytest.raises(PlantInputError, match="tilt"):
        plant_step(x, (1.0,) * 4, (0.0, math.inf, 0.0, 0.0), (0.0,) * 4, P)


def test_rotors_ramp_linearly_over_the_step():
    """Within a step each rotor ramps from its speed to the command: the vertical velocity gained
    is the integral of 4 K_f (300 + 100 s / dt)^2 / m - g (bs3 integrates this quadratic exactly),
    not that of a speed held at either end."""
    dt = 1e-3
    x = initial_state(rotor_speed=300.0)
    x1 = plant_step(x, tuple(s * 400.0 for s in SPIN), (0.0,) * 4, (0.0,) * 4, P, dt)
    ramp = 4 * P.kf / P.mass_kg * dt * (300.0**2 + 300.0 * 100.0 + 100.0**2 / 3) - P.gravity * dt
    assert x1[5] == pytest.approx(ramp, rel=1e-12)
    held = 4 * P.kf / P.mass_kg * dt * 400.0**2 - P.gravity * dt
    assert abs(x1[5] - held) > 1e-3 * abs(held)
    assert tuple(x1[13:17]) == tuple(s * 400.0 for s in SPIN)


def test_observation_body_velocity_round_trip(rng):
    x = initial_state(euler=(0.3, -0.4, 2.0))
    x[VEL] = rng.normal(size=3)
    obs = observe(x)
    R = np.array(quat_to_rot(*obs.orientation)).reshape(3, 3)
    assert np.allclose(R @ np.array(obs.velocity_body), x[VEL], atol=1e-14)
