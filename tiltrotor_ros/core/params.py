"""Vehicle parameters of Ryll's tilt-rotor as used by Shen & Tsuchiya (2022).

Every default is **[paper]** (Section 2 and eqs. (3)-(5)) unless marked otherwise.
Units: SI throughout (kg, m, s, rad, N).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

# Spin direction of each rotor: rotors 1 and 3 turn clockwise (omega < 0), 2 and 4
# counter-clockwise (omega > 0). [paper] Section 2.
SPIN: tuple[float, float, float, float] = (-1.0, 1.0, -1.0, 1.0)

# Initial rotor speed magnitude, rad/s. [paper] Section 5: "The absolute value of each
# initial angular velocity was 300 (rad/s)".
INITIAL_ROTOR_SPEED = 300.0


@dataclass(frozen=True)
class VehicleParams:
    """Physical parameters.

    mass_kg: total mass m [kg]; arm_m: arm length L [m]; gravity: g [m/s^2];
    kf: thrust coefficient K_f [N s^2/rad^2]; km: drag-torque coefficient K_m [N m s^2/rad^2];
    inertia: diagonal of I_B [kg m^2] in the FLU body frame.
    gyroscopic: add the rigid-body term -I^-1 (omega x I omega) to eq. (4). The paper's eq. (4)
    (and the author's own model) omits it, so the default is False.
    """

    mass_kg: float = 0.429
    arm_m: float = 0.1785
    gravity: float = 9.8
    kf: float = 8.048e-6
    km: float = 2.423e-7
    inertia: tuple[float, float, float] = (2.24e-3, 2.99e-3, 4.80e-3)
    gyroscopic: bool = False

    def __post_init__(self) -> None:
        for name in ("mass_kg", "arm_m", "gravity", "kf", "km"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"VehicleParams.{name} must be finite and > 0, got {value!r}")
        if len(self.inertia) != 3 or not all(math.isfinite(v) and v > 0 for v in self.inertia):
            raise ValueError(
                f"VehicleParams.inertia must be three positive values, got {self.inertia!r}"
            )

    @property
    def hover_speed(self) -> float:
        """|omega| at which four untilted rotors carry the weight: sqrt(m g / (4 K_f)) [rad/s]."""
        return math.sqrt(self.mass_kg * self.gravity / (4.0 * self.kf))


# The author's public parameter file has the unrounded inertia; selectable, not the default.
AUTHOR_INERTIA: tuple[float, float, float] = (2.237568e-3, 2.985236e-3, 4.80374e-3)
