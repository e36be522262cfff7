"""The compiled kernel against the pure-Python core: the optimization changes no number."""

from __future__ import annotations

import numpy as np
import pytest

from tiltrotor_ros.core.controller import ControllerConfig, PositionGains
from tiltrotor_ros.engine import RunConfig, fast, simulate

pytestmark = pytest.mark.skipif(not fast.available(), reason="numba not installed")

FIELDS = ("t", "position", "orientation", "velocity_body", "rates_body", "rotor_speeds", "tilt", "ref_xy",
          "rotor_cmd", "attitude_ref", "det_normalized", "status_bits")  # fmt: skip

CASES = [
    RunConfig(gait="walk", reference="circle", duration_s=2.5),
    RunConfig(gait="trot", reference="line", duration_s=2.0,
              controller=ControllerConfig(decoupler="conventional", attitude_ff="none")),
    RunConfig(gait="rotary_gallop", reference="hover", duration_s=1.5, integrator="rk4",
              controller=ControllerConfig(tilt_rate_ff=True, position=PositionGains(0.3, 1.1))),
    RunConfig(gait="transverse_gallop", scale=1, reference="line", duration_s=1.5),  # singular: guard
    RunConfig(gait="run", period_s=3.0, reference="line", duration_s=2.0,
              controller=ControllerConfig(reading="literal")),
]  # fmt: skip


@pytest.mark.parametrize(
    "cfg", CASES, ids=lambda c: f"{c.gait}-{c.reference}-{c.controller.decoupler}"
)
def test_kernel_reproduces_the_python_core_bit_for_bit(cfg):
    a = simulate(cfg, backend="python")
    b = simulate(cfg, backend="numba")
    assert a.status == b.status and a.steps == b.steps and a.flags == b.flags
    for name in FIELDS:
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_singular_case_exercises_the_guard():
    r = simulate(CASES[3], backend="numba")
    assert r.flags["singular"] > 0
