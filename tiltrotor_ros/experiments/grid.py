"""The paper's grid: 4 gaits (walk 1/3, run, transverse gallop 1/3, rotary gallop 1/3) x periods
1, 2, 3 s x references (line, circle) x decouplers (conventional, modified) = 48 cells, plus the
trot gait and the set point as extra rows. Durations **[assumption]**: line 40 s, circle 90 s (one
revolution after t = 20 s), set point 40 s; the metric is eq. (21) after 20 s."""

from __future__ import annotations

import csv
import itertools
import json
import math
import os
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from ..config import RunConfig
from ..core.controller import ControllerConfig

PAPER_GAITS = ("walk", "run", "transverse_gallop", "rotary_gallop")
LABELS = {"walk": "W", "run": "R", "transverse_gallop": "TG", "rotary_gallop": "RG", "trot": "T"}
PERIODS = (1.0, 2.0, 3.0)
REFERENCES = ("line", "circle")
DECOUPLERS = ("conventional", "modified")
DURATION = {"line": 40.0, "circle": 90.0, "hover": 40.0}
# The only numbers the paper gives (walk 1/3, T = 1 s, line), Section 6 [paper].
PAPER_WALK_T1_LINE = {"conventional": 2.47, "modified": 0.19}


@dataclass(frozen=True)
class Cell:
    gait: str
    period_s: float
    reference: str
    decoupler: str
    row: str = "paper"  # paper | trot | setpoint

    def config(
        self, base: ControllerConfig, duration_s: float | None = None, sup_start_s: float = 20.0
    ) -> RunConfig:
        return RunConfig(
            gait=self.gait, period_s=self.period_s, reference=self.reference,
            duration_s=duration_s or DURATION[self.reference], sup_start_s=sup_start_s,
            controller=replace(base, decoupler=self.decoupler),
        )  # fmt: skip


def paper_cells(
    gaits: Iterable[str] = PAPER_GAITS,
    periods: Iterable[float] = PERIODS,
    references: Iterable[str] = REFERENCES,
    decouplers: Iterable[str] = DECOUPLERS,
) -> list[Cell]:
    return [
        Cell(g, T, r, d) for g, T, r, d in itertools.product(gaits, periods, references, decouplers)
    ]


def extra_cells(decouplers: Iterable[str] = DECOUPLERS) -> list[Cell]:
    trot = [
        Cell("trot", T, r, d, "trot")
        for T, r, d in itertools.product(PERIODS, REFERENCES, decouplers)
    ]
    setpoint = [
        Cell(g, 1.0, "hover", d, "setpoint")
        for g, d in itertools.product((*PAPER_GAITS, "trot"), decouplers)
    ]
    return trot + setpoint


def _run_inprocess(args: tuple[Cell, ControllerConfig, float | None, float]) -> dict[str, Any]:
    from ..engine import simulate

    cell, base, duration, sup_start = args
    r = simulate(cell.config(base, duration, sup_start))
    s = r.summary()
    return _row(
        cell, s["sup_error_m"], s["rms_error_m"], s["status"], s["scale"], r.steps, s["wall_time_s"]
    )


def _row(cell: Cell, sup, rms, status, scale, steps, wall) -> dict[str, Any]:
    return {"row": cell.row, "gait": cell.gait, "scale": scale, "period_s": cell.period_s, "reference": cell.reference,
            "decoupler": cell.decoupler, "sup_error_m": sup, "rms_error_m": rms, "status": status, "steps": steps,
            "wall_time_s": wall}  # fmt: skip


def _run_ros(
    cell: Cell, base: ControllerConfig, duration: float | None, sup_start: float, out: Path
) -> dict[str, Any]:
    from ..orchestrate import fly

    cfg = cell.config(base, duration, sup_start)
    bag = out / "bags" / f"{cell.gait}_T{cell.period_s:g}_{cell.reference}_{cell.decoupler}"
    r = fly(cfg, bag, overwrite=True)
    ev = r.evaluation
    return _row(cell, ev.get("sup_error_m"), ev.get("rms_error_m"), r.status, cfg.make_gait().scale,
                ev.get("steps", 0), r.wall_time_s)  # fmt: skip


def run_grid(cells: list[Cell], engine: str = "inprocess", jobs: int | None = None,
             base: ControllerConfig | None = None, duration: float | None = None, sup_start: float = 20.0,
             out: Path | None = None,
             progress: Callable[[int, int], None] | None = None) -> list[dict[str, Any]]:  # fmt: skip
    """Fly every cell; rows in the order of ``cells``."""
    base = base or ControllerConfig()
    rows: list[dict[str, Any]] = []
    if engine == "inprocess":
        from ..engine import warm_up

        jobs = jobs or os.cpu_count() or 1
        work = [(c, base, duration, sup_start) for c in cells]
        if cells:  # compile once here (or load the cache), not in every worker at the same time
            warm_up(cells[0].config(base, duration, sup_start))
        if jobs == 1:
            for i, w in enumerate(work):
                rows.append(_run_inprocess(w))
                if progress:
                    progress(i + 1, len(work))
        else:
            with ProcessPoolExecutor(jobs) as ex:
                for i, row in enumerate(ex.map(_run_inprocess, work, chunksize=1)):
                    rows.append(row)
                    if progress:
                        progress(i + 1, len(work))
    elif engine == "ros":
        out = out or Path("out/grid")
        for i, c in enumerate(cells):
            rows.append(_run_ros(c, base, duration, sup_start, out))
            if progress:
                progress(i + 1, len(cells))
    else:
        raise ValueError(f"unknown engine {engine!r}; choose inprocess or ros")
    return rows


def write_tables(rows: list[dict[str, Any]], out: Path) -> list[Path]:
    out.mkdir(parents=True, exist_ok=True)
    csv_path, md_path, json_path = out / "results.csv", out / "results.md", out / "results.json"
    with open(csv_path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    json_path.write_text(json.dumps(rows, indent=1))
    md_path.write_text(markdown_table(rows))
    return [csv_path, md_path, json_path]


def _fmt(v: float | None) -> str:
    return "—" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.3f}"


def markdown_table(rows: list[dict[str, Any]]) -> str:
    """sup error [m] per gait x period, conventional / modified, one block per reference."""
    index = {(r["gait"], r["period_s"], r["reference"], r["decoupler"]): r for r in rows}
    lines = []
    gaits = [g for g in (*PAPER_GAITS, "trot") if any(r["gait"] == g for r in rows)]
    for ref in ("line", "circle", "hover"):
        periods = sorted({r["period_s"] for r in rows if r["reference"] == ref})
        if not periods:
            continue
        lines.append(f"**{ref}** — sup e(t ≥ 20 s) [m], conventional / modified\n")
        lines.append("| gait | " + " | ".join(f"T = {T:g} s" for T in periods) + " |")
        lines.append("|---|" + "---|" * len(periods))
        for g in gaits:
            cells = []
            for T in periods:
                c, m = index.get((g, T, ref, "conventional")), index.get((g, T, ref, "modified"))
                if c is None and m is None:
                    cells.append("")
                    continue
                scale = (c or m)["scale"]
                cells.append(f"{_fmt(c and c['sup_error_m'])} / **{_fmt(m and m['sup_error_m'])}**")
            if any(cells):
                lines.append(f"| {g.replace('_', ' ')} (1/{scale}) | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)


def progress_bar(done: int, total: int) -> None:
    if not sys.stderr.isatty():
        if done == total or done % 10 == 0:
            print(f"[grid] {done}/{total} runs", file=sys.stderr, flush=True)
        return
    width = 30
    n = int(width * done / total)
    end = "\n" if done == total else ""
    sys.stderr.write(f"\r[grid] {'#' * n}{'.' * (width - n)} {done}/{total} runs{end}")
    sys.stderr.flush()
