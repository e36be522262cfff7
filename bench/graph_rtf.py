"""Benchmark: the node graph's real-time factor for a 10 s flight with recording on.

    python bench/graph_rtf.py [--duration 10] [--gait trot] [--reference line]

Prints the flight's real-time factor (simulated seconds per wall second), steps per second, the
ratio to this machine's lockstep ceiling measured in the same run (``lockstep_ceiling.py``),
per-process peak resident memory (from the kernel's rusage of each child), and the bag size
per simulated second. Figures, not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import sys
import tempfile
from pathlib import Path

from tiltrotor_ros.engine import RunConfig
from tiltrotor_ros.orchestrate import fly


def main() -> int:
    ap = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    ap.add_argument("--duration", type=float, default=10.0)
    ap.add_argument("--gait", default="trot")
    ap.add_argument("--reference", default="line")
    ap.add_argument(
        "--no-lookahead", action="store_true", help="do not pipeline the gait and reference"
    )
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cfg = RunConfig(gait=args.gait, reference=args.reference, duration_s=args.duration)
    with tempfile.TemporaryDirectory() as tmp:
        bag = Path(tmp) / "bench"
        r = fly(cfg, bag, evaluate_bag=True, lookahead=not args.no_lookahead)
        size = sum(f.stat().st_size for f in bag.iterdir())
    peak_children_kb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    sys.path.insert(0, str(Path(__file__).parent))
    from lockstep_ceiling import ceiling

    ceil = ceiling(5.0)
    out = {
        "status": r.status,
        "duration_s": args.duration,
        "steps": r.steps,
        "wall_time_s": round(r.wall_time_s, 3),
        "rtf": round(r.rtf or 0.0, 3),
        "steps_per_s": round(r.steps / r.wall_time_s, 1) if r.wall_time_s else None,
        "bag_bytes_per_sim_s": round(size / args.duration),
        "largest_child_peak_rss_mb": round(peak_children_kb / 1024, 1),
        "lockstep_ceiling_round_trips_per_s": round(ceil, 1),
        "graph_steps_per_s_over_ceiling": round(r.steps / r.wall_time_s / ceil, 3)
        if r.wall_time_s
        else None,
        "executor": os.environ.get("TILTROTOR_EXECUTOR", "single"),
        "lookahead": not args.no_lookahead,
    }
    if args.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k:28s} {v}")
    return 0 if r.status == "ok" else 1


if __name__ == "__main__":
    sys.exit(main())
