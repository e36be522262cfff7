"""Singularity analysis of the roll-pitch diagram (Section 4) and the paper's claims about it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from tiltrotor_ros.core.decoupling import decoupling_det
from tiltrotor_ros.core.params import VehicleParams
from tiltrotor_ros.gaits import Gait, load_gait
from tiltrotor_ros.gaits.singularity import analyze, det_coefficients, det_on_grid, find_scale

P = VehicleParams()
PAPER_SCALED = ("walk", "transverse_gallop", "rotary_gallop")


def an(name: str, n: int):
    return analyze(Gait(load_gait(name), 1.0, n))


@pytest.mark.parametrize("name", PAPER_SCALED)
def test_walk_and_gallops_singular_unscaled_not_at_one_third(name):
    assert an(name, 1).singular_at_zero_attitude
    assert not an(name, 3).singular_at_zero_attitude


@pytest.mark.parametrize("name", PAPER_SCALED)
def test_robustness_grows_with_scaling(name):
    d = [an(name, n).min_singular_distance_rad for n in (1, 2, 3)]
    assert d[0] < d[1] < d[2]


@pytest.mark.parametrize("name", ["run", "trot"])
def test_run_and_trot_not_singular_unscaled(name):
    a = an(name, 1)
    assert not a.singular_at_zero_attitude and a.min_singular_distance_rad > 0.5


def test_max_tilt_differs_between_the_four_paper_gaits_at_their_scale():
    tilts = [
        an(g, load_gait(g).default_scale).max_tilt_deg
        for g in ("walk", "run", "transverse_gallop", "rotary_gallop")
    ]
    assert len({round(v, 6) for v in tilts}) == 4


@pytest.mark.parametrize("name", ["walk", "run", "transverse_gallop", "rotary_gallop"])
def test_paper_scale_is_thrust_feasible(name):
    """Every rotor's hover thrust stays positive at the scale the paper flies (project check)."""
    assert an(name, load_gait(name).default_scale).min_hover_thrust_margin > 0.2


def test_det_coefficients_reproduce_the_determinant(rng):
    alpha = rng.uniform(-0.6, 0.6, (5, 4))
    k = det_coefficients(alpha, P)
    for a, kk in zip(alpha, k, strict=True):
        for phi, theta in rng.uniform(-1.2, 1.2, (4, 2)):
            assert det_on_grid(kk, phi, theta) == pytest.approx(
                decoupling_det(a, phi, theta, P), rel=1e-9, abs=1e-12
            )


@pytest.mark.parametrize(("name", "n"), [("walk", 2), ("transverse_gallop", 2), ("trot", 1)])
def test_robustness_distance_against_brute_force_grid(name, n):
    """Independent check: on a 0.25 deg (phi, theta) grid, the nearest attitude whose det has the
    other sign than at (0, 0) lies within one grid cell of the analytic distance."""
    g = Gait(load_gait(name), 1.0, n)
    a = analyze(g)
    t, alpha, _ = g.sample_period()
    step = math.radians(0.25)
    ax = np.arange(-math.pi / 2 + step / 2, math.pi / 2, step)
    PHI, THETA = np.meshgrid(ax, ax)
    R = np.hypot(PHI, THETA)
    idx = sorted(set(np.linspace(0, len(t) - 1, 40).astype(int)) | {round(a.nearest_time_s / 1e-3)})
    best = math.inf
    for i in idx:
        k = det_coefficients(alpha[i : i + 1], P)[0]
        d = det_on_grid(k, PHI, THETA)
        other = np.sign(d) != np.sign(k[2])
        if other.any():
            best = min(best, float(R[other].min()))
    assert best == pytest.approx(a.min_singular_distance_rad, abs=1.5 * step)


def test_find_scale_is_smallest(rng):
    g = Gait(load_gait("walk"), 1.0, 1)
    margin = math.radians(85.0)
    n, a = find_scale(g, margin)
    assert a.min_singular_distance_rad >= margin
    assert an("walk", n - 1).min_singular_distance_rad < margin
    with pytest.raises(ValueError):
        find_scale(g, math.radians(89.99), max_n=3)
