"""The in-process loop, one kernel: per step, the same core kernels in the same order as the
node graph runs them (gait and reference at t_k, the plant's observation, the controller, the
plant's step), with every value a message of the contract carries kept in history arrays."""

from __future__ import annotations

import math

import numpy as np

from ..core.controller import OUT_CMD0, control
from ..core.jit import kernel
from ..core.plant import observe_into, step
from ..core.references import sample_into as reference_into
from ..core.state import POS0, ROTORS0, STATE_SIZE
from ..gaits.schedule import sample_into as gait_into


@kernel
def fly(x, n, dt_ns, plant_p, ctl_p, k, period, knots, coef, cubic, ref_kind, rp, method, limit,
        t, obs, omega, alpha, alpha_dot, ref, ctl):  # fmt: skip
    """Fly up to ``n`` steps from state ``x`` (overwritten).

    ``plant_p``/``ctl_p``: the plant's vehicle and the controller's model of it (``Vehicle``);
    ``k``: the controller (``Controller``); the gait's period, knots, coef, cubic
    (``gaits.schedule``); the reference's kind and parameters (``core.references``); the
    integrator code. Row i of the histories holds stamp t_i: time [s], observation [13], rotor
    speeds [4], tilt set point and rate [4 + 4], reference [4, 4], controller output [19].
    Returns (rows, diverged): diverged when the state leaves the box |X|, |Y|, |Z| < ``limit``
    or stops being finite (the rows then end with the step that left)."""
    dt = dt_ns / 1e9
    x1 = np.empty(STATE_SIZE)
    for i in range(n):
        stamp = i * dt_ns
        tk = stamp / 1e9
        t[i] = tk
        gait_into(tk, period, knots, coef, cubic, alpha[i], alpha_dot[i])
        reference_into(ref_kind, rp, tk, ref[i])
        observe_into(x, obs[i])
        for j in range(4):
            omega[i, j] = x[ROTORS0 + j]
        control(obs[i], omega[i], alpha[i], alpha_dot[i], ref[i], ctl_p, k, ctl[i])
        step(x, ctl[i, OUT_CMD0 : OUT_CMD0 + 4], alpha[i], alpha_dot[i], plant_p, dt, method, x1)
        for j in range(STATE_SIZE):
            x[j] = x1[j]
        ok = True
        big = 0.0
        for j in range(STATE_SIZE):
            ok = ok and math.isfinite(x[j])
        for j in range(3):
            big = max(big, abs(x[POS0 + j]))
        if not (ok and big < limit):
            return i + 1, True
    return n, False
