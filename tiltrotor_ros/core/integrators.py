"""Fixed-step explicit Runge-Kutta integration of the model (``model.derivative``).

``bs3`` is Bogacki-Shampine, the tableau of MATLAB/Simulink's fixed-step ``ode3`` that the
paper used at 1 ms [paper, Section 5]; ``rk4`` is the classic fourth-order method (option).
The input u is held constant over the step.
"""

from __future__ import annotations

import numpy as np

from .jit import kernel
from .model import derivative

INTEGRATORS: tuple[str, ...] = ("bs3", "rk4")
BS3, RK4 = 0, 1  # kernel codes, the index in INTEGRATORS


@kernel
def bs3(x, u, p, a, h, out):
    """One Bogacki-Shampine (ode3) step of length ``h`` from ``x`` into ``out`` (``u``, ``p``,
    ``a``: see ``model.derivative``; stages at 0, h/2, 3h/4)."""
    n = x.shape[0]
    k1, k2, k3, xs = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    derivative(x, u, p, a, 0.0, k1)
    for i in range(n):
        xs[i] = x[i] + (0.5 * h) * k1[i]
    derivative(xs, u, p, a, 0.5 * h, k2)
    for i in range(n):
        xs[i] = x[i] + (0.75 * h) * k2[i]
    derivative(xs, u, p, a, 0.75 * h, k3)
    for i in range(n):
        out[i] = x[i] + h * ((2.0 / 9.0) * k1[i] + (1.0 / 3.0) * k2[i] + (4.0 / 9.0) * k3[i])


@kernel
def rk4(x, u, p, a, h, out):
    """One classic fourth-order Runge-Kutta step of length ``h`` from ``x`` into ``out``."""
    n = x.shape[0]
    k1, k2, k3, k4, xs = np.empty(n), np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    derivative(x, u, p, a, 0.0, k1)
    for i in range(n):
        xs[i] = x[i] + (0.5 * h) * k1[i]
    derivative(xs, u, p, a, 0.5 * h, k2)
    for i in range(n):
        xs[i] = x[i] + (0.5 * h) * k2[i]
    derivative(xs, u, p, a, 0.5 * h, k3)
    for i in range(n):
        xs[i] = x[i] + h * k3[i]
    derivative(xs, u, p, a, h, k4)
    for i in range(n):
        out[i] = x[i] + (h / 6.0) * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def integrator_code(name: str) -> int:
    try:
        return INTEGRATORS.index(name)
    except ValueError:
        raise ValueError(
            f"unknown integrator {name!r}; choose one of {', '.join(INTEGRATORS)}"
        ) from None
