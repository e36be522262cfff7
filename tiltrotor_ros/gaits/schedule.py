"""alpha(t) and alpha-dot(t) of a gait table, stretched to a period and scaled by 1/n (eq. (16)).

The waveform is one kernel, ``sample_into``, over per-segment polynomial coefficients that
``Gait`` builds once from its table.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..core import jit
from ..core.jit import kernel
from .table import GaitTable

Vec4 = tuple[float, float, float, float]
MIN_PERIOD_S = 1e-3  # one 1 ms step
MAX_PERIOD_S = 1e6


@kernel
def sample_into(t, period, knots, coef, cubic, alpha, rate):
    """alpha(t) [rad] and alpha-dot(t) [rad/s] into ``alpha``, ``rate`` (4 each).

    phase = (t / period) mod 1; ``knots`` [nseg + 1] are the segment starts in phase (the last
    closes the period); ``coef`` [nseg, 4, 2] holds (value, slope per unit phase) of a linear
    table, [nseg, 4, 4] ascending power coefficients of a cubic one."""
    ph = (t / period) % 1.0
    if ph < knots[0]:
        ph += 1.0
    nseg = coef.shape[0]
    i = np.searchsorted(knots, ph, side="right") - 1
    if i > nseg - 1:
        i = nseg - 1
    d = ph - knots[i]
    per = 1.0 / period
    for j in range(4):
        if cubic:
            c0, c1, c2, c3 = coef[i, j, 0], coef[i, j, 1], coef[i, j, 2], coef[i, j, 3]
            alpha[j] = c0 + d * (c1 + d * (c2 + d * c3))
            rate[j] = (c1 + d * (2.0 * c2 + d * 3.0 * c3)) * per
        else:
            a0, sl = coef[i, j, 0], coef[i, j, 1]
            alpha[j] = a0 + sl * d
            rate[j] = sl * per


@dataclass(frozen=True)
class Gait:
    """A gait flown at ``period_s`` [s] with tilt angles scaled by 1/``scale``.

    ``sample(t)`` returns (alpha [rad], alpha_dot [rad/s]) at simulated time t [s]. The
    waveform is periodic with phase = (t / period) mod 1. Linear tables are piecewise linear
    (alpha-dot piecewise constant, taken from the segment that starts at or before the phase);
    cubic tables are a periodic cubic spline through the keyframes (C2). ``knots``, ``coef``
    and ``cubic`` are what the kernel takes (see ``sample_into``).
    """

    table: GaitTable
    period_s: float = 1.0
    scale: int = 1
    knots: np.ndarray = field(init=False, repr=False, compare=False)
    coef: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if not (math.isfinite(self.period_s) and MIN_PERIOD_S <= self.period_s <= MAX_PERIOD_S):
            raise ValueError(
                f"gait period must be > 0 s (between {MIN_PERIOD_S:g} and {MAX_PERIOD_S:g}), got {self.period_s!r}"
            )
        if isinstance(self.scale, bool) or not isinstance(self.scale, int) or self.scale < 1:
            raise ValueError(f"gait scale n (for 1/n) must be an integer >= 1, got {self.scale!r}")
        object.__setattr__(self, "period_s", float(self.period_s))
        knots = np.array((*self.table.phase, self.table.phase[0] + 1.0), dtype=float)
        rows = np.radians(np.array((*self.table.alpha_deg, self.table.alpha_deg[0]), dtype=float))
        rows /= self.scale
        if self.cubic:
            from scipy.interpolate import CubicSpline

            cs = CubicSpline(knots, rows, bc_type="periodic")
            # cs.c[k, seg, j] multiplies (phi - knot_seg)^(3-k); store ascending powers.
            coef = np.ascontiguousarray(np.transpose(cs.c[::-1], (1, 2, 0)), dtype=float)
        else:
            # Per segment and angle: (value at segment start, slope per unit phase).
            slope = np.diff(rows, axis=0) / np.diff(knots)[:, None]
            coef = np.ascontiguousarray(np.stack([rows[:-1], slope], axis=-1), dtype=float)
        knots.setflags(write=False)
        coef.setflags(write=False)
        object.__setattr__(self, "knots", knots)
        object.__setattr__(self, "coef", coef)

    @property
    def name(self) -> str:
        return self.table.name

    @property
    def cubic(self) -> bool:
        return self.table.interpolation == "cubic"

    def phase(self, t: float) -> float:
        return (t / self.period_s) % 1.0

    def sample_into(
        self, t: float, alpha: np.ndarray, rate: np.ndarray, interpreted: bool = False
    ) -> None:
        """The kernel at ``t``; ``interpreted``: its interpreted twin (the same numbers without
        loading numba, for a node that runs no other kernel)."""
        fn = jit.interpreted(sample_into) if interpreted else sample_into
        fn(float(t), self.period_s, self.knots, self.coef, self.cubic, alpha, rate)

    def sample(self, t: float, interpreted: bool = False) -> tuple[Vec4, Vec4]:
        """(alpha_1..4 [rad], alpha-dot_1..4 [rad/s]) at time t."""
        alpha, rate = np.empty(4), np.empty(4)
        self.sample_into(t, alpha, rate, interpreted)
        return tuple(alpha.tolist()), tuple(rate.tolist())  # type: ignore[return-value]

    def sample_period(self, dt: float = 1e-3) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(t, alpha [N, 4], alpha_dot [N, 4]) sampled every ``dt`` over one period."""
        n = max(1, round(self.period_s / dt))
        t = np.arange(n) * dt
        alpha, rate = np.empty((n, 4)), np.empty((n, 4))
        for i, ti in enumerate(t):
            self.sample_into(float(ti), alpha[i], rate[i])
        return t, alpha, rate
