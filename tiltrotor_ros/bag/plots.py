"""PNG plots of a recorded flight (needs matplotlib): path, error, attitude, rotor speeds, tilts."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..core.metrics import position_error
from ..core.state import quat_to_rot, rot_to_euler
from .reader import Flight

ROTORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_flight(f: Flight, out: str | Path, t_start: float = 20.0) -> list[Path]:
    plt = _plt()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    t = f.t
    ref = f.reference
    written: list[Path] = []

    def save(fig, name: str) -> None:
        fig.tight_layout()
        p = out / name
        fig.savefig(p)
        plt.close(fig)
        written.append(p)

    title = f.path.parent.name if f.path.parent.name else f.path.name
    # 1. XY path against the reference.
    fig, ax = plt.subplots(figsize=(6, 5.5), dpi=110)
    ax.plot(ref[:, 0, 0], ref[:, 1, 0], "k--", lw=1.2, label="reference")
    ax.plot(f.position[:, 0], f.position[:, 1], color="tab:blue", lw=1.4, label="flight")
    m = t >= t_start
    if m.any():
        ax.plot(
            f.position[m, 0],
            f.position[m, 1],
            color="tab:red",
            lw=1.6,
            label=f"flight, t >= {t_start:g} s",
        )
    ax.plot(*f.position[0, :2], "go", label="start")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("X [m]")
    ax.set_ylabel("Y [m]")
    ax.set_title(f"XY path: {title}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "path_xy.png")
    # 2. Position error over time (eq. 22) with the supremum window.
    e = position_error(f.position[:, 0], f.position[:, 1], ref[:, 0, 0], ref[:, 1, 0])
    fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
    ax.plot(t, e, color="tab:blue", lw=1.2, label="e(t)")
    ax.plot(t, np.abs(f.position[:, 2] - ref[:, 2, 0]), color="0.5", lw=0.9, label="|Z - Z_r|")
    if m.any():
        i = int(np.nanargmax(np.where(m, e, -np.inf)))
        ax.axvspan(
            t_start, t[-1], color="tab:red", alpha=0.08, label=f"sup window t >= {t_start:g} s"
        )
        ax.plot(t[i], e[i], "r^", label=f"sup = {e[i]:.3f} m")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("error [m]")
    ax.set_title("position error")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    save(fig, "error.png")
    # 3. Attitude against its references.
    eul = np.array([rot_to_euler(quat_to_rot(*q)) for q in f.orientation])
    fig, axes = plt.subplots(3, 1, figsize=(7, 6), dpi=110, sharex=True)
    for i, (name, key) in enumerate(
        (("roll", "phi_ref"), ("pitch", "theta_ref"), ("yaw", "psi_ref"))
    ):
        axes[i].plot(t, np.degrees(eul[:, i]), color="tab:blue", lw=1.0, label=name)
        axes[i].plot(t, np.degrees(f.status[key]), color="k", lw=0.8, ls="--", label="reference")
        axes[i].set_ylabel(f"{name} [deg]")
        axes[i].grid(alpha=0.3)
        axes[i].legend(fontsize=7, loc="upper right")
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title("attitude and its references")
    save(fig, "attitude.png")
    # 4-5. Rotor speeds and tilt angles, one line per rotor.
    for values, symbol, ylabel, title, name, dashed in (
        (f.rotor_speed, "omega", "rotor speed [rad/s]", "rotor speeds (1, 3 clockwise)", "rotor_speeds.png", False),
        (np.degrees(f.tilt), "alpha", "tilt [deg]", "tilt angles (gait)", "tilt.png", True),
    ):  # fmt: skip
        fig, ax = plt.subplots(figsize=(7, 3.6), dpi=110)
        for i in range(4):
            ax.plot(t, values[:, i], color=ROTORS[i], lw=1.0, ls="--" if dashed and i >= 2 else "-",
                    label=f"$\\{symbol}_{i + 1}$")  # fmt: skip
        ax.set_xlabel("t [s]")
        ax.set_ylabel(ylabel)
        ax.set_title(title)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, ncol=4)
        save(fig, name)
    return written
