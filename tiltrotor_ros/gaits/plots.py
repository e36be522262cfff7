"""Figures of the gaits in the paper's style (needs matplotlib, the ``plot`` extra).

* ``plot_waveform``: the four tilt angles over one period (Figs. 2-8).
* ``plot_singular_curves``: singular curves of scales 1, 1/2, 1/3 in one roll-pitch diagram
  (Figs. 9-11), each scale's family of curves over the period in one colour, with the circle of
  its robustness distance.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..core.params import VehicleParams
from .schedule import Gait
from .singularity import analyze, det_coefficients, singular_curve

SCALE_COLOURS = {1: "tab:blue", 2: "tab:green", 3: "tab:brown", 6: "tab:purple"}
ROTOR_COLOURS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def _pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError as exc:  # pragma: no cover - depends on the environment
        raise RuntimeError("plotting needs matplotlib: pip install 'tiltrotor_ros[plot]'") from exc
    return plt


def plot_waveform(gait: Gait, path: str | Path, ax=None) -> Path:
    """Tilt angles [deg] over one period."""
    plt = _pyplot()
    t, alpha, _ = gait.sample_period()
    own = ax is None
    if own:
        fig, ax = plt.subplots(figsize=(6.4, 3.4), dpi=120)
    for i in range(4):
        ax.plot(
            t,
            np.degrees(alpha[:, i]),
            color=ROTOR_COLOURS[i],
            lw=1.8,
            ls="-" if i < 2 else "--",
            label=f"$\\alpha_{i + 1}$",
        )
    scale = "" if gait.scale == 1 else f", scaled 1/{gait.scale}"
    ax.set_title(f"{gait.name.replace('_', ' ')} gait{scale}, period {gait.period_s:g} s")
    ax.set_xlabel("time in the period [s]")
    ax.set_ylabel("tilt angle [deg]")
    ax.axhline(0.0, color="0.6", lw=0.6)
    ax.set_xlim(0.0, gait.period_s)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8, loc="upper left", bbox_to_anchor=(1.0, 1.0))
    if own:
        fig.tight_layout()
        fig.savefig(path)
        plt.close(fig)
    return Path(path)


def plot_singular_curves(
    gait: Gait,
    path: str | Path,
    scales: Sequence[int] = (1, 2, 3),
    curves_per_period: int = 60,
    p: VehicleParams | None = None,
) -> Path:
    """Roll-pitch diagram: singular curves over the period for each 1/n scale."""
    plt = _pyplot()
    p = p or VehicleParams()
    fig, ax = plt.subplots(figsize=(5.6, 5.2), dpi=120)
    phi = np.linspace(-math.pi / 2 + 1e-6, math.pi / 2 - 1e-6, 721)
    for n in scales:
        g = Gait(gait.table, gait.period_s, n)
        t, alpha, _ = g.sample_period()
        k_all = det_coefficients(alpha, p)
        # Evenly spaced instants plus those where det at zero attitude changes sign or is smallest,
        # so a singular gait's curves through (0, 0) are always drawn.
        kz = k_all[:, 2]
        crossings = np.nonzero(np.sign(kz) != np.sign(np.roll(kz, -1)))[0]
        idx = np.unique(np.concatenate([np.linspace(0, len(t) - 1, curves_per_period).astype(int),
                                        crossings, [int(np.argmin(np.abs(kz)))]]))  # fmt: skip
        k = k_all[idx]
        colour = SCALE_COLOURS.get(n)
        for j, kk in enumerate(k):
            th = singular_curve(kk, phi)
            ax.plot(
                np.degrees(phi),
                np.degrees(th),
                color=colour,
                lw=0.6,
                alpha=0.5,
                label=(f"scale 1/{n}" if n > 1 else "unscaled") if j == 0 else None,
            )
        a = analyze(g, p)
        r = math.degrees(a.min_singular_distance_rad)
        if r > 0:
            circ = np.linspace(0, 2 * math.pi, 200)
            ax.plot(r * np.cos(circ), r * np.sin(circ), color=colour, lw=1.2, ls="--")
        note = "singular at (0, 0)" if a.singular_at_zero_attitude else f"margin {r:.1f} deg"
        ax.plot([], [], " ", label=f"  1/{n}: {note}")
    ax.plot(0, 0, "k+", ms=10)
    ax.set_xlim(-90, 90)
    ax.set_ylim(-90, 90)
    ax.set_aspect("equal")
    ax.set_xlabel("roll $\\phi$ [deg]")
    ax.set_ylabel("pitch $\\theta$ [deg]")
    ax.set_title(f"Singular attitudes: {gait.name.replace('_', ' ')}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7, loc="lower left", framealpha=0.9)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return Path(path)


def write_readme_figures(out: str | Path) -> list[Path]:
    """The README's gait figures: every waveform at scale 1 and at the paper's scale, and the
    singular curves (1, 1/2, 1/3) of each gait."""
    from .table import GAIT_NAMES, load_gait

    plt = _pyplot()
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    fig, axes = plt.subplots(len(GAIT_NAMES), 2, figsize=(11, 2.5 * len(GAIT_NAMES)), dpi=90)
    for row, name in enumerate(GAIT_NAMES):
        table = load_gait(name)
        plot_waveform(Gait(table, 1.0, 1), "", ax=axes[row, 0])
        plot_waveform(Gait(table, 1.0, max(table.default_scale, 3)), "", ax=axes[row, 1])
    fig.tight_layout()
    written.append(out / "gait_waveforms.png")
    fig.savefig(written[-1])
    plt.close(fig)
    for name in GAIT_NAMES:
        written.append(
            plot_singular_curves(Gait(load_gait(name), 1.0, 1), out / f"singular_{name}.png")
        )
    return written
