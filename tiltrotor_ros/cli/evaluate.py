"""``tiltrotor eval``: the paper's metric and companions from a bag, no ROS needed."""

from __future__ import annotations

import argparse
import sys

from ..bag.evaluate import evaluate
from ..bag.reader import BagError, read_flight, skipped_messages
from .common import CliError, finite_float, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("eval", help="evaluate a recorded flight (bag directory or .mcap)")
    ap.add_argument("bag", help="bag directory (rosbag2 layout) or .mcap file")
    ap.add_argument("--from", dest="t_start", type=finite_float, default=20.0, metavar="SECONDS",
                    help="start of the supremum window [s] (default 20, the paper's)")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--plot", metavar="DIR", help="write PNG plots of the flight into DIR")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        flight = read_flight(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    for w in flight.warnings:
        print(f"tiltrotor: warning: {w}", file=sys.stderr)
    s = evaluate(flight, args.t_start)
    if args.plot:
        from ..bag.plots import plot_flight

        s["plots"] = [str(p) for p in plot_flight(flight, args.plot, args.t_start)]
    if args.json:
        print_json(s)
    else:
        sup = s["sup_error_m"]
        rms = s["rms_error_m"]
        det = s["min_abs_det_normalized"]
        print(
            f"{s['bag']}: {s['steps']} steps ({s['sim_time_s']:.3f} s); sup e(t >= {args.t_start:g} s) = "
            f"{'n/a' if sup is None else f'{sup:.4f} m'}; rms {'n/a' if rms is None else f'{rms:.4f} m'}; "
            f"min |det| (normalized) {'n/a' if det is None else f'{det:.3g}'}; "
            f"singular events {s['singular_events']}; status {s['status']}"
        )
        if flight.corrupt:
            lost, more = skipped_messages(flight.skipped)
            print(
                f"note: {s['bag']} is corrupt: {len(flight.skipped)} damaged part(s) skipped "
                f"({lost}{'+' if more else ''} messages); `tiltrotor bag recover` writes a clean copy"
            )
        if flight.truncated:
            print(
                f"note: {s['bag']} is truncated (recording was cut short); read up to its last complete record"
            )
        for p in s.get("plots", []):
            print(f"wrote {p}")
    return 0
