"""Benchmark: the graph free-running on the wall clock (``--timing free``), beside lockstep.

    python bench/deploy.py [--duration 30] [--layout process|container|both] [--stress]
                           [--both-loads] [--stress-load 60] [--realtime-priority N [N ...]]
                           [--json]

Per layout (and per load: idle, and every core loaded by a stress process with ``--stress`` or
both with ``--both-loads``), in one run: a free-running flight and the lockstep flight of the same
configuration (walk 1/3, T = 1 s, line, modified decoupler). Prints, from the free flight's bag
(``tiltrotor eval``'s evaluation): odom -> applied command latency p50 / p99 / max with its late
(> 200 us) and lost (> 1 ms) counts; per-topic transport latency p99; the plant's cycles, missed
cycles and on-time fraction; fail-safe trips within the flight; sup e(t >= 20 s) of the free and
the lockstep flight. Beside them the engine's speed in the same run, the host's speed meter (this
VM runs 2-3x slower in its noisy hours). Figures, not a test.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))
from startup import Stress, cores

from tiltrotor_ros.config.timing import FreeTiming
from tiltrotor_ros.core.controller import ControllerConfig
from tiltrotor_ros.engine import RunConfig, simulate
from tiltrotor_ros.orchestrate import fly
from tiltrotor_ros.orchestrate.flight import LAYOUTS


def config(duration: float) -> RunConfig:
    return RunConfig(gait="walk", scale=3, period_s=1.0, reference="line", duration_s=duration,
                     controller=ControllerConfig(decoupler="modified"))  # fmt: skip


def engine_speed() -> float:
    r = simulate(RunConfig(duration_s=20.0))
    return r.steps / r.wall_time_s


def one(layout: str, duration: float, load: str, realtime_priority: int) -> dict:
    cfg = config(duration)
    free_cfg = dataclasses.replace(cfg, timing="free", free=dataclasses.replace(
        cfg.free, realtime_priority=realtime_priority))  # fmt: skip
    with tempfile.TemporaryDirectory() as tmp:
        free = fly(free_cfg, Path(tmp) / "free", layout=layout)
        lock = fly(cfg, Path(tmp) / "lockstep", layout=layout)
    ev = free.evaluation
    e2e = ev.get("end_to_end") or {}
    plant = ev.get("plant") or {}
    topics = ev.get("topics") or {}
    sup_free, sup_lock = ev.get("sup_error_m"), lock.evaluation.get("sup_error_m")
    return {
        "layout": layout,
        "load": load,
        "realtime_priority": realtime_priority,
        "free_warnings": free.warnings,
        "free_status": free.status,
        "free_message": free.message,
        "lockstep_status": lock.status,
        "e2e_ms": {k: e2e.get(k) for k in ("n", "p50_ms", "p99_ms", "max_ms", "late", "lost")},
        "plant_cycles": plant.get("cycles"),
        "plant_missed_cycles": plant.get("missed_cycles"),
        "plant_on_time_fraction": plant.get("on_time_fraction"),
        "plant_stale_command_cycles": plant.get("stale_command_cycles"),
        "plant_lateness_ms": plant.get("lateness_ms"),
        "failsafe_trips": ev.get("failsafe_episodes"),
        "topic_p99_ms": {n: r.get("p99_ms") for n, r in topics.items()},
        "topic_lost": {n: r.get("lost") for n, r in topics.items()},
        "sup_error_free_m": sup_free,
        "sup_error_lockstep_m": sup_lock,
        "sup_ratio": (sup_free / sup_lock) if sup_free and sup_lock else None,
        "processes": free.processes,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)  # fmt: skip
    ap.add_argument("--duration", type=float, default=30.0)
    ap.add_argument("--layout", choices=(*LAYOUTS, "both"), default="both")
    ap.add_argument("--stress", action="store_true", help="every core loaded (instead of idle)")
    ap.add_argument("--both-loads", action="store_true", help="idle, then loaded")
    ap.add_argument("--stress-load", type=int, default=60, metavar="PERCENT",
                    help="the stress process's load on each core (stress-ng --cpu-load; the ROS 2 "
                         "real-time working group measures under about 60 %%; default 60)")
    default_rt = FreeTiming().realtime_priority
    ap.add_argument("--realtime-priority", type=int, default=[default_rt], nargs="+", metavar="N",
                    help="the free flights' realtime_priority (SCHED_FIFO; 0: the default "
                         f"scheduler); several: a free flight for each (default {default_rt})")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    layouts = LAYOUTS if args.layout == "both" else (args.layout,)
    loads = ["idle", "stress"] if args.both_loads else (["stress"] if args.stress else ["idle"])
    started = time.monotonic()
    rows = []
    speeds = {}
    for load in loads:
        stress = Stress(cores(), args.stress_load) if load == "stress" else None
        if stress:
            stress.__enter__()
        try:
            speeds[load] = round(engine_speed())
            for layout in layouts:
                for rt in args.realtime_priority:
                    rows.append(one(layout, args.duration, load, rt))
                    print(f"  [{layout}, {load}, realtime_priority {rt}] done", file=sys.stderr,
                          flush=True)  # fmt: skip
        finally:
            if stress:
                stress.__exit__()
    out = {"duration_s": args.duration, "cores": cores(), "engine_steps_per_s": speeds,
           "stress_load_percent": args.stress_load if "stress" in loads else None,
           "wall_s": round(time.monotonic() - started, 1), "rows": rows}  # fmt: skip
    if args.json:
        print(json.dumps(out))
        return 0
    print(f"free-running vs lockstep, walk 1/3 T=1 s line modified, {args.duration:g} s flights; "
          f"engine {speeds} steps/s (host speed); {out['wall_s']} s in all")  # fmt: skip
    for r in rows:
        e = r["e2e_ms"]
        on = r["plant_on_time_fraction"]
        print(f"\n{r['layout']}, {r['load']}, realtime_priority {r['realtime_priority']}: free "
              f"{r['free_status']}, lockstep {r['lockstep_status']}"
              + (f" ({r['free_message']})" if r["free_message"] else ""))  # fmt: skip
        print(f"  odom -> applied command: p50 {e['p50_ms']} ms, p99 {e['p99_ms']} ms, max "
              f"{e['max_ms']} ms; late {e['late']}, lost {e['lost']} of {e['n']}")  # fmt: skip
        print(f"  plant: {r['plant_cycles']} cycles, {r['plant_missed_cycles']} missed "
              f"({'n/a' if on is None else f'{100 * on:.2f} %'} on time), "
              f"{r['plant_stale_command_cycles']} with a stale command; lateness "
              f"{r['plant_lateness_ms']}")  # fmt: skip
        print(f"  fail-safe trips: {len(r['failsafe_trips'] or [])} {r['failsafe_trips'] or ''}")
        print(f"  per-topic p99 [ms]: {r['topic_p99_ms']}")
        print(f"  lost per topic: {r['topic_lost']}")
        for w in r["free_warnings"]:
            print(f"  warning: {w}")
        ratio = r["sup_ratio"]
        print(f"  sup e(t >= 20 s): free {r['sup_error_free_m']} m, lockstep "
              f"{r['sup_error_lockstep_m']} m" + (f" (ratio {ratio:.3f})" if ratio else ""))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
