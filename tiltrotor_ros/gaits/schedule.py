"""alpha(t) and alpha-dot(t) of a gait table, stretched to a period and scaled by 1/n (eq. (16))."""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from .table import GaitTable

Vec4 = tuple[float, float, float, float]
MIN_PERIOD_S = 1e-3  # one 1 ms step
MAX_PERIOD_S = 1e6


@dataclass(frozen=True)
class Gait:
    """A gait flown at ``period_s`` [s] with tilt angles scaled by 1/``scale``.

    ``sample(t)`` returns (alpha [rad], alpha_dot [rad/s]) at simulated time t [s]. The
    waveform is periodic with phase = (t / period) mod 1. Linear tables are piecewise linear
    (alpha-dot piecewise constant, taken from the segment that starts at or before the phase);
    cubic tables are a periodic cubic spline through the keyframes (C2).
    """

    table: GaitTable
    period_s: float = 1.0
    scale: int = 1
    _knots: tuple[float, ...] = field(init=False, repr=False)
    _coef: tuple[tuple[tuple[float, ...], ...], ...] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and MIN_PERIOD_S <= self.period_s <= MAX_PERIOD_S):
            raise ValueError(
                f"gait period must be > 0 s (between {MIN_PERIOD_S:g} and {MAX_PERIOD_S:g}), got {self.period_s!r}"
            )
        if isinstance(self.scale, bool) or not isinstance(self.scale, int) or self.scale < 1:
            raise ValueError(f"gait scale n (for 1/n) must be an integer >= 1, got {self.scale!r}")
        knots = (*self.table.phase, self.table.phase[0] + 1.0)
        rows = np.radians(np.array((*self.table.alpha_deg, self.table.alpha_deg[0]), dtype=float))
        rows /= self.scale
        if self.table.interpolation == "linear":
            # Per segment and angle: (value at segment start, slope per unit phase).
            dphi = np.diff(knots)
            slope = np.diff(rows, axis=0) / dphi[:, None]
            coef = [tuple((float(rows[i, j]), float(slope[i, j])) for j in range(4))
                    for i in range(len(dphi))]  # fmt: skip
        else:
            from scipy.interpolate import CubicSpline

            cs = CubicSpline(np.array(knots), rows, bc_type="periodic")
            # cs.c[k, seg, j] multiplies (phi - knot_seg)^(3-k); store ascending powers.
            coef = [tuple(tuple(float(cs.c[3 - k, i, j]) for k in range(4)) for j in range(4))
                    for i in range(len(knots) - 1)]  # fmt: skip
        object.__setattr__(self, "_knots", knots)
        object.__setattr__(self, "_coef", tuple(coef))

    @property
    def name(self) -> str:
        return self.table.name

    def phase(self, t: float) -> float:
        ph = (t / self.period_s) % 1.0
        return ph

    def sample(self, t: float) -> tuple[Vec4, Vec4]:
        """(alpha_1..4 [rad], alpha-dot_1..4 [rad/s]) at time t."""
        ph = self.phase(t)
        knots = self._knots
        if ph < knots[0]:
            ph += 1.0
        i = min(bisect.bisect_right(knots, ph) - 1, len(self._coef) - 1)
        d = ph - knots[i]
        per = 1.0 / self.period_s
        seg = self._coef[i]
        if self.table.interpolation == "linear":
            alpha = tuple(a0 + s * d for a0, s in seg)
            rate = tuple(s * per for _, s in seg)
        else:
            alpha = tuple(c0 + d * (c1 + d * (c2 + d * c3)) for c0, c1, c2, c3 in seg)
            rate = tuple((c1 + d * (2.0 * c2 + d * 3.0 * c3)) * per for _, c1, c2, c3 in seg)
        return alpha, rate  # type: ignore[return-value]

    def sample_period(self, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, alpha [N, 4], alpha_dot [N, 4]) sampled every ``dt`` over one period."""
        n = max(1, round(self.period_s / dt))
        t = np.arange(n) * dt
        vals = [self.sample(float(ti)) for ti in t]
        return t, np.array([v[0] for v in vals]), np.array([v[1] for v in vals])
