"""Fixed-step explicit Runge-Kutta integrators.

``bs3`` is Bogacki-Shampine, the tableau of MATLAB/Simulink's fixed-step ``ode3`` that the
paper used at 1 ms [paper, Section 5]; ``rk4`` is the classic fourth-order method (option).
Both take f(t, x, u, params) with the input u held constant over the step.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

Derivative = Callable[[float, np.ndarray, np.ndarray, Any], np.ndarray]


def bs3_step(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, h: float, p: Any) -> np.ndarray:
    """One Bogacki-Shampine (ode3) step: third order, three stages."""
    k1 = f(t, x, u, p)
    k2 = f(t + 0.5 * h, x + (0.5 * h) * k1, u, p)
    k3 = f(t + 0.75 * h, x + (0.75 * h) * k2, u, p)
    return x + h * ((2.0 / 9.0) * k1 + (1.0 / 3.0) * k2 + (4.0 / 9.0) * k3)


def rk4_step(f: Derivative, t: float, x: np.ndarray, u: np.ndarray, h: float, p: Any) -> np.ndarray:
    """One classic fourth-order Runge-Kutta step."""
    k1 = f(t, x, u, p)
    k2 = f(t + 0.5 * h, x + (0.5 * h) * k1, u, p)
    k3 = f(t + 0.5 * h, x + (0.5 * h) * k2, u, p)
    k4 = f(t + h, x + h * k3, u, p)
    return x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


INTEGRATORS: dict[str, Callable[..., np.ndarray]] = {"bs3": bs3_step, "rk4": rk4_step}


def get_integrator(name: str) -> Callable[..., np.ndarray]:
    try:
        return INTEGRATORS[name]
    except KeyError:
        raise ValueError(
            f"unknown integrator {name!r}; choose one of {', '.join(INTEGRATORS)}"
        ) from None
