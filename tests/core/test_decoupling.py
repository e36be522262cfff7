"""The decoupling matrix Dbar and drift Ma of eq. (9) against the plant and against eq. (11)."""

from __future__ import annotations

import numpy as np
import pytest

from tiltrotor_ros.core.controller import output_dynamics
from tiltrotor_ros.core.decoupling import decoupling_det, decoupling_matrix, eq11
from tiltrotor_ros.core.integrators import rk4
from tiltrotor_ros.core.linalg4 import det, hadamard_normalized_det, solve_det
from tiltrotor_ros.core.model import U_RAMP0, U_SIZE, U_TILT_RATE0, state_derivative
from tiltrotor_ros.core.params import SPIN, ActuatorParams, VehicleParams
from tiltrotor_ros.core.plant import observe
from tiltrotor_ros.core.state import initial_state, quat_to_rot

P = VehicleParams()


def test_det_at_zero_attitude_is_eq11_times_one_positive_constant(rng):
    ratios = []
    for _ in range(200):
        a = rng.uniform(-1.2, 1.2, 4)
        e = eq11(a)
        if abs(e) < 0.05:  # the printed coefficients have 4 digits; avoid dividing near a root
            continue
        ratios.append(decoupling_det(a, 0.0, 0.0, P) / e)
    ratios = np.array(ratios)
    assert len(ratios) > 150
    assert np.all(ratios > 0)
    assert np.ptp(ratios) / np.mean(ratios) < 1e-2  # printed coefficients have 4 digits


def _eq11_basis(a):
    s1, s2, s3, s4 = np.sin(a)
    c1, c2, c3, c4 = np.cos(a)
    return [
        c1 * c2 * c3 * c4,
        c1 * c2 * c3 * s4 - c1 * c2 * s3 * c4 + c1 * s2 * c3 * c4 - s1 * c2 * c3 * c4,
        c1 * c2 * s3 * s4 + c1 * s2 * s3 * c4 + s1 * c2 * c3 * s4 + s1 * s2 * c3 * c4,
        -c1 * s2 * c3 * s4 - s1 * c2 * s3 * c4,
        -c1 * s2 * s3 * s4 + s1 * c2 * s3 * s4 - s1 * s2 * c3 * s4 + s1 * s2 * s3 * c4,
    ]


def test_eq11_coefficients_are_recovered_from_the_model(rng):
    """det A(alpha, 0, 0) lies exactly in the span of eq. (11)'s five terms; scaled so the first
    coefficient is 4.000, the others come out as printed (4.000, 5.592, 0.9716, 2.000, 0.1687)."""
    alphas = rng.uniform(-1.5, 1.5, (60, 4))
    B = np.array([_eq11_basis(a) for a in alphas])
    d = np.array([decoupling_det(a, 0.0, 0.0, P) for a in alphas])
    c, *_ = np.linalg.lstsq(B, d, rcond=None)
    assert np.max(np.abs(B @ c - d)) < 1e-9 * np.max(np.abs(d))
    c *= 4.0 / c[0]
    assert c == pytest.approx([4.000, 5.592, 0.9716, 2.000, 0.1687], abs=6e-4)
    assert c[4] == pytest.approx(P.km / (P.arm_m * P.kf), rel=1e-9)


def test_det_does_not_depend_on_yaw_and_matches_rotor_speed_factor(rng):
    a = rng.uniform(-0.5, 0.5, 4)
    omega = (-310.0, 320.0, -330.0, 340.0)
    for psi in (0.0, 1.0, -2.5):
        R = quat_to_rot(*initial_state(euler=(0.2, -0.1, psi))[6:10])
        D = decoupling_matrix(a, (R[6], R[7], R[8]), omega, P)
        expect = decoupling_det(a, 0.2, -0.1, P) * np.prod([2 * abs(o) for o in omega])
        assert det(D) == pytest.approx(expect, rel=1e-10)


def test_normalized_det_is_one_at_zero_tilt():
    D = decoupling_matrix((0.0,) * 4, (0.0, 0.0, 1.0), tuple(s * 361.0 for s in SPIN), P)
    assert abs(hadamard_normalized_det(D, det(D))) == pytest.approx(1.0, abs=1e-12)


def test_solve_det_matches_numpy(rng):
    for _ in range(50):
        A = rng.normal(size=(4, 4))
        b = rng.normal(size=4)
        x, d = solve_det(A.tolist(), b.tolist())
        assert np.allclose(x, np.linalg.solve(A, b), rtol=1e-10, atol=1e-12)
        assert d == pytest.approx(np.linalg.det(A), rel=1e-10)


def _wdot_and_zddot(x: np.ndarray, u: np.ndarray) -> np.ndarray:
    d = state_derivative(x, u, P)
    return np.array([d[10], d[11], d[12], d[5]])


def _flow(x: np.ndarray, rates: np.ndarray, h: float) -> np.ndarray:
    """The plant's exact flow (classic RK4, a tiny step) with ideal actuators at ``rates``."""
    u = np.zeros(U_SIZE)
    u[U_RAMP0 : U_RAMP0 + 4], u[U_TILT_RATE0 : U_TILT_RATE0 + 4] = rates[0:4], rates[4:8]
    out = np.empty_like(x)
    rk4(x, u, P.kernel, ActuatorParams().kernel, h, out)
    return out


@pytest.mark.parametrize("seed", range(6))
def test_dbar_and_ma_match_finite_differences_of_the_plant(seed):
    """y''' = Dbar U + Ma, as the controller computes them (``output_dynamics``), against central
    differences of the plant's flow with the tilts moving at alpha-dot: the attitude rows as the
    paper reads them (d^2 omega_B / dt^2), the altitude row exactly (Z''')."""
    rng = np.random.default_rng(seed)
    x = initial_state(
        euler=tuple(rng.uniform(-0.4, 0.4, 3)),
        rotor_speed=1.0,
        tilt=tuple(rng.uniform(-0.4, 0.4, 4)),
    )
    x[3:6] = rng.normal(size=3)
    x[10:13] = rng.normal(scale=0.5, size=3)
    x[13:17] = [s * rng.uniform(250, 450) for s in SPIN]
    U = rng.normal(scale=500.0, size=4)
    alpha_dot = rng.normal(scale=2.0, size=4)
    u = np.concatenate([U, alpha_dot])
    h = 1e-5
    fd = (_wdot_and_zddot(_flow(x, u, h), u) - _wdot_and_zddot(_flow(x, u, -h), u)) / (2 * h)
    obs = observe(x)
    D, ma = output_dynamics(obs, obs.tilt, alpha_dot, P, tilt_rate_ff=True)
    model = D @ U + ma
    assert np.allclose(fd, model, rtol=1e-6, atol=1e-6 * np.max(np.abs(model)))
    # Without the alpha-dot terms (the paper's eq. (8)) the same moving tilts are not matched.
    D0, ma0 = output_dynamics(obs, obs.tilt, alpha_dot, P, tilt_rate_ff=False)
    assert np.array_equal(D0, D)
    assert not np.allclose(fd, D0 @ U + ma0, rtol=1e-3, atol=1e-3 * np.max(np.abs(model)))
