"""Reference trajectories with analytic derivatives.

A reference sample holds, for each of X, Y, Z and yaw, the value and its first three time
derivatives (the PD law (A1) needs up to the third for Z and yaw; the outer position loop
uses up to the third for X and Y when the attitude feed-forward is on).

* ``line``   : X_r = Y_r = 1.5 t, Z_r = 0, psi_r = 0 **[paper]** eq. (19)
* ``circle`` : X_r = 5 cos(0.1 t), Y_r = 5 sin(0.1 t), Z_r = 0, psi_r = 0 **[paper]** eq. (20)
* ``hover``  : a fixed set point (default the origin), as in the trot paper's set-point test.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

# One axis: (value, first, second, third derivative).
Axis = tuple[float, float, float, float]
_ZERO: Axis = (0.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class RefSample:
    """Reference at one instant: x, y, z [m, m/s, m/s^2, m/s^3] and yaw [rad, rad/s, ...]."""

    x: Axis
    y: Axis
    z: Axis
    yaw: Axis


class Reference(Protocol):
    name: str

    def sample(self, t: float) -> RefSample: ...


@dataclass(frozen=True)
class LineReference:
    """Uniform rectilinear motion, eq. (19): X = vx t + x0, Y = vy t + y0."""

    vx: float = 1.5
    vy: float = 1.5
    x0: float = 0.0
    y0: float = 0.0
    z: float = 0.0
    name: str = "line"

    def sample(self, t: float) -> RefSample:
        return RefSample(
            (self.x0 + self.vx * t, self.vx, 0.0, 0.0),
            (self.y0 + self.vy * t, self.vy, 0.0, 0.0),
            (self.z, 0.0, 0.0, 0.0),
            _ZERO,
        )


@dataclass(frozen=True)
class CircleReference:
    """Uniform circular motion, eq. (20): X = r cos(w t), Y = r sin(w t)."""

    radius: float = 5.0
    rate: float = 0.1
    z: float = 0.0
    name: str = "circle"

    def sample(self, t: float) -> RefSample:
        r, w = self.radius, self.rate
        c, s = math.cos(w * t), math.sin(w * t)
        return RefSample(
            (r * c, -r * w * s, -r * w * w * c, r * w * w * w * s),
            (r * s, r * w * c, -r * w * w * s, -r * w * w * w * c),
            (self.z, 0.0, 0.0, 0.0),
            _ZERO,
        )


@dataclass(frozen=True)
class HoverReference:
    """A fixed set point (x, y, z) with zero yaw."""

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    yaw: float = 0.0
    name: str = "hover"

    def sample(self, t: float) -> RefSample:
        return RefSample(
            (self.x, 0.0, 0.0, 0.0), (self.y, 0.0, 0.0, 0.0), (self.z, 0.0, 0.0, 0.0),
            (self.yaw, 0.0, 0.0, 0.0),
        )  # fmt: skip


REFERENCES = ("line", "circle", "hover")


def make_reference(name: str) -> Reference:
    """The paper's reference of that name (``line``, ``circle``) or the origin set point."""
    if name == "line":
        return LineReference()
    if name == "circle":
        return CircleReference()
    if name == "hover":
        return HoverReference()
    raise ValueError(f"unknown reference {name!r}; choose one of {', '.join(REFERENCES)}")
