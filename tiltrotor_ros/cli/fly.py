"""``tiltrotor fly``: the same flight as ``sim``, through the ROS 2 node graph, recorded to a bag."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from ..graph.parameters import EXECUTORS
from .common import (
    CliError,
    add_run_flags,
    compile_notice,
    positive_float,
    print_json,
    run_config_from_args,
)

EXIT_FAILED = 1
EXIT_INTERRUPTED = 130


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("fly", help="fly one run through the ROS 2 node graph, record and evaluate it",
                        description="Start the five nodes as processes on a ROS domain of their own "
                        "(localhost-only discovery), fly, stop everything in order, evaluate the bag.")  # fmt: skip
    add_run_flags(ap)
    ap.add_argument(
        "--bag",
        metavar="PATH",
        help="bag directory to write (default bags/<gait>_<reference>_<decoupler>_<time>)",
    )
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    ap.add_argument(
        "--domain-id", type=int, default=None, help="ROS_DOMAIN_ID to use (default: a free one)"
    )
    ap.add_argument(
        "--watchdog",
        type=positive_float,
        default=10.0,
        metavar="S",
        help="wall seconds the plant waits for a step's command before it stops the flight (default 10)",
    )
    ap.add_argument(
        "--executor", choices=EXECUTORS, default=None,
        help="the nodes' executor (default direct; single = rclpy's SingleThreadedExecutor)",
    )  # fmt: skip
    ap.add_argument(
        "--no-pipeline", action="store_true",
        help="the time-only nodes answer each step only as it comes, and nothing is batched "
        "(slower; the same numbers)",
    )  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.set_defaults(func=run)


class _Progress:
    def __init__(self) -> None:
        self.tty = sys.stderr.isatty()
        self.last = -1.0

    def notice(self, line: str) -> None:
        print(f"[fly] {line}", file=sys.stderr, flush=True)

    def __call__(self, t: float, total: float) -> None:
        if self.tty:
            width = 30
            done = int(width * t / total) if total else width
            sys.stderr.write(
                f"\r[fly] {'#' * done}{'.' * (width - done)} {t:7.1f} / {total:.1f} s simulated"
            )
            sys.stderr.flush()
        elif t - self.last >= max(1.0, total / 10) or t >= total:
            self.last = t
            print(f"[fly] {t:.1f} / {total:.1f} s simulated", file=sys.stderr, flush=True)

    def end(self) -> None:
        if self.tty:
            sys.stderr.write("\n")


def run(args: argparse.Namespace) -> int:
    from ..orchestrate import FlightError, fly

    cfg = run_config_from_args(args)  # validates the gait too
    compile_notice()
    table = cfg.gait_table()
    bag = (
        Path(args.bag)
        if args.bag
        else Path("bags")
        / f"{table.name}_{cfg.reference}_{cfg.controller.decoupler}_{time.strftime('%Y%m%d-%H%M%S')}"
    )
    progress = _Progress()
    try:
        result = fly(cfg, bag, domain_id=args.domain_id, progress=progress, overwrite=args.overwrite,
                     watchdog_s=args.watchdog, lookahead=not args.no_pipeline,
                     executor=args.executor, notify=progress.notice)  # fmt: skip
    except FlightError as exc:
        raise CliError(str(exc)) from None
    finally:
        progress.end()
    s = result.summary()
    if args.json:
        print_json(s)
    else:
        ev = result.evaluation
        sup = ev.get("sup_error_m")
        print(f"{result.status}: {ev.get('steps', 0)} steps, sup e(t >= {cfg.sup_start_s:g} s) = "
              f"{'n/a' if sup is None else f'{sup:.4f} m'}, real-time factor "
              f"{'n/a' if result.rtf is None else f'{result.rtf:.2f}'}; bag {result.bag}")  # fmt: skip
        rss = [p["peak_rss_mb"] for p in result.processes.values() if p]
        if rss:
            print(f"  nodes: peak RSS {min(rss):.0f}-{max(rss):.0f} MB, CPU "
                  f"{sum(p['cpu_s'] for p in result.processes.values() if p):.1f} s in all")  # fmt: skip
    if result.message and result.status != "ok":
        print(f"tiltrotor fly: {result.status}: {result.message}", file=sys.stderr)
    if result.status == "interrupted":
        return EXIT_INTERRUPTED
    return 0 if result.status == "ok" else EXIT_FAILED
