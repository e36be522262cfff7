"""Tracking metric of the paper, eqs. (21)-(22), and companions.

e(t) = sqrt((X - X_r)^2 + (Y - Y_r)^2) at every sample; the score is sup over t >= t_start of
e(t), with t_start = 20 s **[paper]** as the default.
"""

from __future__ import annotations

import numpy as np

SUP_START_S = 20.0


def position_error(x: np.ndarray, y: np.ndarray, xr: np.ndarray, yr: np.ndarray) -> np.ndarray:
    """e(t) of eq. (22) [m], elementwise."""
    return np.hypot(np.asarray(x) - xr, np.asarray(y) - yr)


def sup_error(t: np.ndarray, e: np.ndarray, t_start: float = SUP_START_S) -> float:
    """max over t >= t_start of e(t), eq. (21). NaN when no sample is at or after t_start."""
    t = np.asarray(t)
    mask = t >= t_start - 1e-12
    if not mask.any():
        return float("nan")
    return float(np.max(np.asarray(e)[mask]))


def rms_error(t: np.ndarray, e: np.ndarray, t_start: float = SUP_START_S) -> float:
    """Root mean square of e(t) over t >= t_start."""
    t = np.asarray(t)
    mask = t >= t_start - 1e-12
    if not mask.any():
        return float("nan")
    return float(np.sqrt(np.mean(np.asarray(e)[mask] ** 2)))
