"""Reference trajectories with analytic derivatives.

A reference sample holds, for each of X, Y, Z and yaw, the value and its first three time
derivatives (the PD law (A1) needs up to the third for Z and yaw; the outer position loop
uses up to the third for X and Y when the attitude feed-forward is on).

* ``line``   : X_r = Y_r = 1.5 t, Z_r = 0, psi_r = 0 **[paper]** eq. (19)
* ``circle`` : X_r = 5 cos(0.1 t), Y_r = 5 sin(0.1 t), Z_r = 0, psi_r = 0 **[paper]** eq. (20)
* ``hover``  : a fixed set point (default the origin), as in the trot paper's set-point test.

The formulas are one kernel, ``sample_into(kind, params, t, out)``; each reference class holds
its kind and parameters and samples through it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar, Protocol

import numpy as np

from . import jit
from .jit import kernel

# One axis: (value, first, second, third derivative).
Axis = tuple[float, float, float, float]

REFERENCES: tuple[str, ...] = ("line", "circle", "hover")
LINE, CIRCLE, HOVER = 0, 1, 2  # kernel codes, the index in REFERENCES


@kernel
def sample_into(kind, rp, t, out):
    """The reference of ``kind`` with parameters ``rp`` at time ``t`` [s] into ``out`` [4, 4]:
    rows (x, y, z, yaw), columns (value, first, second, third derivative)."""
    for a in range(4):
        for j in range(4):
            out[a, j] = 0.0
    if kind == LINE:
        vx, vy, x0, y0, z = rp[0], rp[1], rp[2], rp[3], rp[4]
        out[0, 0], out[0, 1] = x0 + vx * t, vx
        out[1, 0], out[1, 1] = y0 + vy * t, vy
        out[2, 0] = z
    elif kind == CIRCLE:
        r, w, z = rp[0], rp[1], rp[2]
        c, s = math.cos(w * t), math.sin(w * t)
        out[0, 0], out[0, 1], out[0, 2], out[0, 3] = (
            r * c,
            -r * w * s,
            -r * w * w * c,
            r * w * w * w * s,
        )
        out[1, 0], out[1, 1], out[1, 2], out[1, 3] = (
            r * s,
            r * w * c,
            -r * w * w * s,
            -r * w * w * w * c,
        )
        out[2, 0] = z
    else:
        out[0, 0], out[1, 0], out[2, 0], out[3, 0] = rp[0], rp[1], rp[2], rp[3]


@dataclass(frozen=True)
class RefSample:
    """Reference at one instant: x, y, z [m, m/s, m/s^2, m/s^3] and yaw [rad, rad/s, ...]."""

    x: Axis
    y: Axis
    z: Axis
    yaw: Axis

    def array(self) -> np.ndarray:
        """[4, 4]: rows (x, y, z, yaw), columns (value and three derivatives)."""
        return np.array((self.x, self.y, self.z, self.yaw), dtype=float)

    @classmethod
    def from_array(cls, a: np.ndarray) -> RefSample:
        x, y, z, yaw = (tuple(row) for row in a.tolist())
        return cls(x, y, z, yaw)  # type: ignore[arg-type]


class Reference(Protocol):
    name: str
    kind: ClassVar[int]

    def params(self) -> np.ndarray: ...

    def sample(self, t: float) -> RefSample: ...


class _Sampled:
    """Sampling through the kernel (shared by the reference classes)."""

    def params(self) -> np.ndarray:
        raise NotImplementedError

    def sample_array(self, t: float, interpreted: bool = False) -> np.ndarray:
        """[4, 4] rows x, y, z, yaw, columns value and three derivatives; ``interpreted``: the
        kernel's interpreted twin (the same numbers without loading numba)."""
        out = np.empty((4, 4))
        fn = jit.interpreted(sample_into) if interpreted else sample_into
        fn(self.kind, self.params(), float(t), out)  # type: ignore[attr-defined]
        return out

    def sample(self, t: float) -> RefSample:
        return RefSample.from_array(self.sample_array(t))


@dataclass(frozen=True)
class LineReference(_Sampled):
    """Uniform rectilinear motion, eq. (19): X = vx t + x0, Y = vy t + y0 [m, m/s]."""

    vx: float = 1.5
    vy: float = 1.5
    x0: float = 0.0
    y0: float = 0.0
    z: float = 0.0
    name: str = "line"
    kind: ClassVar[int] = LINE

    def params(self) -> np.ndarray:
        return np.array([self.vx, self.vy, self.x0, self.y0, self.z], dtype=float)


@dataclass(frozen=True)
class CircleReference(_Sampled):
    """Uniform circular motion, eq. (20): X = r cos(w t), Y = r sin(w t) [m, rad/s]."""

    radius: float = 5.0
    rate: float = 0.1
    z: float = 0.0
    name: str = "circle"
    kind: ClassVar[int] = CIRCLE

    def params(self) -> np.ndarray:
        return np.array([self.radius, self.rate, self.z], dtype=float)


@dataclass(frozen=True)
class HoverReference(_Sampled):
    """A fixed set point (x, y, z) [m] with yaw [rad]."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    name: str = "hover"
    kind: ClassVar[int] = HOVER

    def params(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z, self.yaw], dtype=float)


def make_reference(name: str) -> Reference:
    """The paper's reference of that name (``line``, ``circle``) or the origin set point."""
    if name == "line":
        return LineReference()
    if name == "circle":
        return CircleReference()
    if name == "hover":
        return HoverReference()
    raise ValueError(f"unknown reference {name!r}; choose one of {', '.join(REFERENCES)}")
