"""Benchmark: the paper's 48-run grid in-process, wall time beside its baselines.

    python bench/grid_wall.py [--jobs 2] [--python-sample 3] [--json]

Runs the 48 cells of the paper's grid (4 gaits x 3 periods x 2 references x 2 decouplers; line
40 s, circle 90 s, 1 kHz) with the compiled kernel on ``--jobs`` worker processes and again on
one, after compiling the kernel (or loading it from numba's cache) in a warm-up that is not
timed. Baseline: the same grid on the pure-Python core, estimated from timing one cell for
``--python-sample`` simulated seconds (running it whole takes minutes). Prints wall seconds,
total steps, steps per second and the ratios; the issue's target is <= 60 s. Figures, not a test.
"""

from __future__ import annotations

import argparse
import json
import sys
import time

from tiltrotor_ros.engine import RunConfig, simulate, warm_up
from tiltrotor_ros.experiments.grid import paper_cells, run_grid

TARGET_S = 60.0


def timed_grid(jobs: int) -> tuple[float, int, list[dict]]:
    start = time.perf_counter()
    rows = run_grid(paper_cells(), jobs=jobs)
    return time.perf_counter() - start, sum(int(r["steps"]) for r in rows), rows


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--python-sample", type=float, default=3.0, metavar="S")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    if args.jobs < 1 or args.python_sample <= 0:
        ap.error("need --jobs >= 1 and --python-sample > 0")

    cfg = RunConfig(gait="walk", reference="line", duration_s=args.python_sample)
    t0 = time.perf_counter()
    warm_up(cfg)
    warm = time.perf_counter() - t0
    wall_n, steps, rows = timed_grid(args.jobs)
    wall_1, _, _ = timed_grid(1) if args.jobs > 1 else (wall_n, steps, rows)
    py = simulate(cfg, backend="python")
    py_rate = py.steps / py.wall_time_s
    out = {
        "cells": len(rows),
        "steps": steps,
        "kernel_warm_up_s": round(warm, 2),
        f"grid_wall_s_{args.jobs}_jobs": round(wall_n, 2),
        "grid_wall_s_1_job": round(wall_1, 2),
        f"steps_per_s_{args.jobs}_jobs": round(steps / wall_n),
        "target_s": TARGET_S,
        "python_core_steps_per_s_sample": round(py_rate),
        "python_core_grid_wall_s_estimated": round(steps / py_rate, 1),
        "speedup_over_python_core": round(steps / py_rate / wall_n, 1),
        "statuses": sorted({str(r["status"]) for r in rows}),
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:36s} {v}")
    return 0 if wall_n <= TARGET_S else 1


if __name__ == "__main__":
    sys.exit(main())
