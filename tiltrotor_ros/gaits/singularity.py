"""Singularity analysis of the decoupling matrix over a gait (Section 4 of the paper).

**[derived]** det Dbar = det A(alpha, R) * prod 2|Omega_i|, and A depends on the attitude only
through its last row e3^T R F(alpha) / m, with e3^T R = n(phi, theta) = (-s theta, s phi c theta,
c phi c theta). det is linear in that row, so for each tilt vector alpha there is a vector
k(alpha) = (k_x, k_y, k_z) with::

    det A(alpha, phi, theta) = n(phi, theta) . k(alpha)

(the structure of the paper's eq. (15)). At zero attitude det = k_z (eq. (11) up to a positive
constant). The singular set in the roll-pitch plane is one curve per instant, the graph
theta(phi) = atan((k_y s phi + k_z c phi) / k_x) for phi in (-pi/2, pi/2) (a vertical line
phi = atan(-k_z / k_y) when k_x = 0). A gait's robustness figure is the smallest distance from
(0, 0) to that curve over the period; it is 0 when the gait is singular at zero attitude
(k_z changes sign over the period).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize_scalar

from ..core.decouplers import hover_input
from ..core.decoupling import output_matrix
from ..core.params import SPIN, VehicleParams
from .schedule import Gait

HALF_PI = 0.5 * math.pi


def det_coefficients(alpha: np.ndarray, p: VehicleParams) -> np.ndarray:
    """k(alpha) for tilt vectors ``alpha`` [N, 4] (rad) -> [N, 3] (see the module docstring)."""
    alpha = np.atleast_2d(alpha)
    out = np.empty((alpha.shape[0], 3))
    for n, a in enumerate(alpha):
        # Row j of A for e3^T R = e_j is (I_B^-1 tau rows; F row j / m): det is linear in the last
        # row, so k_j = det of A with the last row F_j / m (the cofactor expansion along it).
        T = output_matrix(a, (0.0, 0.0, 1.0), p)[:3]
        cof = np.array(
            [(-1.0) ** (3 + j) * np.linalg.det(np.delete(T, j, axis=1)) for j in range(4)]
        )
        F = np.array(
            [output_matrix(a, e, p)[3] for e in ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))]
        )
        out[n] = F @ cof
    return out


def det_on_grid(k: np.ndarray, phi: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """det A at attitudes (phi, theta) (broadcast) for one coefficient vector k."""
    return (
        -np.sin(theta) * k[0]
        + np.sin(phi) * np.cos(theta) * k[1]
        + np.cos(phi) * np.cos(theta) * k[2]
    )


def singular_curve(k: np.ndarray, phi: np.ndarray) -> np.ndarray:
    """theta(phi) [rad] on the singular curve of one instant (NaN where undefined)."""
    num = k[1] * np.sin(phi) + k[2] * np.cos(phi)
    if abs(k[0]) < 1e-300:
        return np.full_like(phi, np.nan)
    return np.arctan(num / k[0])


def curve_distance(k: np.ndarray, samples: int = 721) -> tuple[float, float, float]:
    """(distance, phi, theta) of the point of one instant's singular curve nearest (0, 0)."""
    kx, ky, kz = (float(v) for v in k)
    if abs(kx) < 1e-12 * max(abs(ky), abs(kz), 1e-300):
        phi0 = math.atan2(-kz, ky)  # b s phi + c c phi = 0
        phi0 = (phi0 + HALF_PI) % math.pi - HALF_PI
        return abs(phi0), phi0, 0.0
    lim = HALF_PI - 1e-9

    def dist2(ph: float) -> float:
        th = math.atan((ky * math.sin(ph) + kz * math.cos(ph)) / kx)
        return ph * ph + th * th

    grid = np.linspace(-lim, lim, samples)
    th = np.arctan((ky * np.sin(grid) + kz * np.cos(grid)) / kx)
    i = int(np.argmin(grid * grid + th * th))
    lo, hi = grid[max(i - 1, 0)], grid[min(i + 1, samples - 1)]
    res = minimize_scalar(dist2, bounds=(lo, hi), method="bounded", options={"xatol": 1e-12})
    ph = float(res.x)
    th1 = math.atan((ky * math.sin(ph) + kz * math.cos(ph)) / kx)
    return math.sqrt(ph * ph + th1 * th1), ph, th1


def hover_thrust_margin(alpha: np.ndarray, p: VehicleParams) -> np.ndarray:
    """Smallest rotor thrust of the hover input w_h (zero torque, vertical acceleration g at zero
    attitude) relative to the untilted hover thrust, per tilt sample [N]. A value <= 0 means a
    rotor would have to reverse: the gait is not flyable with one-way rotors at that instant."""
    out = np.empty(len(alpha))
    w0 = p.hover_speed**2
    for n, a in enumerate(alpha):
        w = hover_input(a, p, min_normalized_det=0.0)
        out[n] = -math.inf if w is None else min(SPIN[i] * w[i] for i in range(4)) / w0
    return out


@dataclass(frozen=True)
class GaitAnalysis:
    """Result of ``analyze``; angles in rad unless the name says deg."""

    gait: str
    scale: int
    samples: int
    max_tilt_deg: float
    singular_at_zero_attitude: bool
    min_det_zero_attitude: float  # min over the period of det A(alpha, 0, 0) / det A(0, 0, 0)
    min_singular_distance_rad: float
    nearest_time_s: float
    nearest_attitude_rad: tuple[float, float]
    min_hover_thrust_margin: float

    def to_dict(self) -> dict[str, object]:
        return {
            "gait": self.gait,
            "scale": self.scale,
            "samples": self.samples,
            "max_tilt_deg": self.max_tilt_deg,
            "singular_at_zero_attitude": self.singular_at_zero_attitude,
            "min_det_zero_attitude_normalized": self.min_det_zero_attitude,
            "min_singular_distance_rad": self.min_singular_distance_rad,
            "min_singular_distance_deg": math.degrees(self.min_singular_distance_rad),
            "nearest_time_s": self.nearest_time_s,
            "nearest_attitude_rad": list(self.nearest_attitude_rad),
            "min_hover_thrust_margin": self.min_hover_thrust_margin,
        }


def relative_det(k: np.ndarray, p: VehicleParams) -> np.ndarray:
    """det A(alpha, 0, 0) / det A(0, 0, 0) for coefficients ``k`` [N, 3]: the controller's
    ``det_normalized`` at level attitude (``core.decoupling.det_relative``, contract v2)."""
    return k[:, 2] / det_coefficients(np.zeros((1, 4)), p)[0][2]


def zero_attitude_series(
    gait: Gait, p: VehicleParams | None = None, dt: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], det A(alpha(t), 0, 0) / det A(0, 0, 0)) over one period every ``dt``: where its
    magnitude is below the controller's ``singular_threshold`` the guard engages at level
    attitude."""
    p = p or VehicleParams()
    t, alpha, _ = gait.sample_period(dt)
    return t, relative_det(det_coefficients(alpha, p), p)


def analyze(gait: Gait, p: VehicleParams | None = None, dt: float = 1e-3) -> GaitAnalysis:
    """Singularity analysis of one gait at its scale over one period sampled every ``dt``."""
    p = p or VehicleParams()
    t, alpha, _ = gait.sample_period(dt)
    k = det_coefficients(alpha, p)
    rel = relative_det(k, p)
    singular0 = bool(np.min(rel) <= 0.0)
    if singular0:
        i = int(np.argmin(rel))
        dist, att, when = 0.0, (0.0, 0.0), float(t[i])
    else:
        best = (math.inf, 0.0, 0.0, 0.0)
        for ti, ki in zip(t, k, strict=True):
            d, ph, th = curve_distance(ki)
            if d < best[0]:
                best = (d, ph, th, float(ti))
        dist, att, when = best[0], (best[1], best[2]), best[3]
    return GaitAnalysis(
        gait=gait.name,
        scale=gait.scale,
        samples=len(t),
        max_tilt_deg=float(np.degrees(np.max(np.abs(alpha)))),
        singular_at_zero_attitude=singular0,
        min_det_zero_attitude=float(np.min(rel)),
        min_singular_distance_rad=float(dist),
        nearest_time_s=when,
        nearest_attitude_rad=att,
        min_hover_thrust_margin=float(np.min(hover_thrust_margin(alpha, p))),
    )


def find_scale(
    gait: Gait, margin_rad: float, max_n: int = 100, p: VehicleParams | None = None
) -> tuple[int, GaitAnalysis]:
    """Smallest n >= 1 whose 1/n scaling has a robustness distance >= ``margin_rad``
    (Proposition 1 says one exists for any margin below the limit of 4 c phi c theta, i.e. pi/2)."""
    for n in range(1, max_n + 1):
        a = analyze(Gait(gait.table, gait.period_s, n), p)
        if a.min_singular_distance_rad >= margin_rad:
            return n, a
    raise ValueError(
        f"no scale 1/n with n <= {max_n} reaches a margin of {math.degrees(margin_rad):.3g} deg"
    )
