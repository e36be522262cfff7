"""The grid's figures in the paper's style: radar charts (Figs. 12-13), rotor-speed histories of
the 1/3 and 1/6 walk (Figs. 14-15), and tracking plots of one cell."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from ..core.controller import ControllerConfig
from ..core.metrics import position_error
from ..engine import RunConfig, simulate
from .grid import LABELS, PAPER_GAITS, PERIODS

CONV, MOD = "tab:blue", "tab:purple"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def radar(rows: list[dict[str, Any]], reference: str, path: Path) -> Path:
    """One radar chart per period, axes W, R, TG, RG; conventional (outer) against modified."""
    plt = _plt()
    index = {
        (r["gait"], r["period_s"], r["decoupler"]): r["sup_error_m"]
        for r in rows
        if r["reference"] == reference
    }
    angles = [
        (math.pi / 2 - k * math.pi / 2) % (2 * math.pi) for k in range(4)
    ]  # W top, then clockwise
    fig, axes = plt.subplots(1, 3, figsize=(13, 4.6), dpi=100, subplot_kw={"projection": "polar"})
    finite = [v for v in index.values() if v is not None and math.isfinite(v) and v > 0]
    vmax, vmin = max(finite, default=1.0), min(finite, default=0.1)
    for ax, T in zip(axes, PERIODS, strict=True):
        for dec, colour in (("conventional", CONV), ("modified", MOD)):
            vals = [index.get((g, T, dec)) for g in PAPER_GAITS]
            vals = [v if v is not None and math.isfinite(v) else np.nan for v in vals]
            ax.fill(angles + angles[:1], vals + vals[:1], color=colour, alpha=0.15)
            ax.plot(
                angles + angles[:1], vals + vals[:1], color=colour, lw=1.8, marker="o", label=dec
            )
            for a, v in zip(angles, vals, strict=True):
                if np.isfinite(v):
                    ax.annotate(f"{v:.2f}", (a, v), textcoords="offset points", xytext=(4, 4),
                                color=colour, fontsize=8, fontweight="bold")  # fmt: skip
        ax.set_xticks(angles)
        ax.set_xticklabels([LABELS[g] for g in PAPER_GAITS])
        ax.set_rscale("log")  # the modified polygon is an order of magnitude smaller
        ax.set_ylim(vmin / 3, vmax * 2.0)
        ax.set_title(f"Period: {T:g} (s)", pad=16)
        ax.tick_params(axis="y", labelsize=7)
    handles, labels = axes[0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="lower center", ncol=2, fontsize=9)
    fig.suptitle(f"sup e(t ≥ 20 s) [m], log radius, {reference} reference: "
                 "W walk 1/3, R run, TG / RG gallops 1/3")  # fmt: skip
    fig.tight_layout(rect=(0, 0.06, 1, 0.93))
    fig.savefig(path)
    plt.close(fig)
    return path


def rotor_speeds(path: Path, base: ControllerConfig | None = None) -> Path:
    """Figs. 14-15: rotor speeds tracking the line with the walk scaled 1/3 and 1/6, T = 3 s."""
    plt = _plt()
    base = base or ControllerConfig()
    fig, axes = plt.subplots(2, 1, figsize=(8, 6), dpi=100, sharex=True, sharey=True)
    for ax, n in zip(axes, (3, 6), strict=True):
        r = simulate(
            RunConfig(
                gait="walk",
                scale=n,
                period_s=3.0,
                reference="line",
                duration_s=40.0,
                controller=base,
            )
        )
        for i, c in enumerate(("tab:blue", "tab:orange", "tab:green", "tab:red")):
            ax.plot(r.t, r.rotor_speeds[:, i], color=c, lw=0.9, label=f"$\\omega_{i + 1}$")
        ax.set_title(
            f"walk scaled 1/{n}, T = 3 s, line (sup e = {r.summary()['sup_error_m']:.3f} m)"
        )
        ax.set_ylabel("rotor speed [rad/s]")
        ax.grid(alpha=0.3)
    axes[0].legend(ncol=4, fontsize=8)
    axes[1].set_xlabel("t [s]")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def tracking(path: Path, gait: str = "walk", period: float = 1.0, reference: str = "line",
             base: ControllerConfig | None = None) -> Path:  # fmt: skip
    """One cell with both decouplers: XY path against the reference and e(t)."""
    plt = _plt()
    base = base or ControllerConfig()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(12, 4.6), dpi=100)
    dur = 40.0 if reference != "circle" else 90.0
    for dec, colour in (("conventional", CONV), ("modified", MOD)):
        from dataclasses import replace

        r = simulate(RunConfig(gait=gait, period_s=period, reference=reference, duration_s=dur,
                               controller=replace(base, decoupler=dec)))  # fmt: skip
        e = position_error(r.position[:, 0], r.position[:, 1], r.ref_xy[:, 0], r.ref_xy[:, 1])
        a1.plot(r.position[:, 0], r.position[:, 1], color=colour, lw=1.2, label=f"{dec}")
        a2.plot(
            r.t, e, color=colour, lw=1.0, label=f"{dec}: sup = {r.summary()['sup_error_m']:.3f} m"
        )
    a1.plot(r.ref_xy[:, 0], r.ref_xy[:, 1], "k--", lw=1.0, label="reference")
    a1.set_xlabel("X [m]")
    a1.set_ylabel("Y [m]")
    a1.set_aspect("equal", adjustable="datalim")
    a1.grid(alpha=0.3)
    a1.legend(fontsize=8)
    a2.axvspan(20.0, dur, color="0.9")
    a2.set_xlabel("t [s]")
    a2.set_ylabel("e(t) [m]")
    a2.set_yscale("log")
    a2.grid(alpha=0.3)
    a2.legend(fontsize=8)
    fig.suptitle(f"{gait.replace('_', ' ')} (paper scale), T = {period:g} s, {reference}")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


def write_figures(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    written = [radar(rows, ref, out / f"radar_{ref}.png") for ref in ("line", "circle")]
    written.append(rotor_speeds(out / "rotor_speeds_walk_T3.png"))
    written.append(tracking(out / "tracking_walk_T1_line.png"))
    return written
