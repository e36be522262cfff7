"""``tiltrotor eval``: the paper's metric and companions from a bag, no ROS needed."""

from __future__ import annotations

import argparse
import json
import sys

from ..bag.evaluate import evaluate
from ..bag.reader import BagError, mcap_file, read_flight, skipped_messages
from ..core.metrics import SUP_START_S
from .common import (
    BAG_HINT,
    CliError,
    non_negative_float,
    note,
    output_dir,
    print_json,
    require_plotting,
    sup_note,
    warn,
)
from .progress import Activity, wanted

LARGE_BAG_BYTES = 8 << 20  # show that reading goes on for bags above this size


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("eval", help="evaluate a recorded flight (bag directory or .mcap)",
                        description="The paper's metric (eqs. 21-22) and its companions from a bag "
                        "written by fly or sim --bag; no ROS needed.")  # fmt: skip
    ap.add_argument("bag", help="bag directory (rosbag2 layout) or .mcap file")
    # --from: the option's old name, kept as a deprecated alias (scripts and tests use it).
    ap.add_argument("--sup-start", "--from", dest="sup_start", type=non_negative_float, default=None,
                    metavar="S", help="start of the supremum, eq. (21) [s] (default: the flight's own, "
                    f"as recorded in the bag; {SUP_START_S:g}, the paper's, when the bag has none); "
                    "--from is its deprecated old name")  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument("--plot", metavar="DIR", help="write PNG plots of the flight into DIR")
    ap.set_defaults(func=run)


def recorded_sup_start(flight) -> float | None:
    """The score's start the flight was flown with (its run record), or None."""
    try:
        record = json.loads(flight.metadata.get("tiltrotor", {}).get("run_config", "") or "{}")
        v = float(record.get("sup_start_s"))
    except (TypeError, ValueError, AttributeError):
        return None
    return v if v >= 0 and v == v and v != float("inf") else None


def run(args: argparse.Namespace) -> int:
    plot_dir = output_dir(args.plot, "--plot") if args.plot is not None else None
    show = wanted(json_output=args.json)
    try:
        size = mcap_file(args.bag).stat().st_size
    except (BagError, OSError):
        size = 0  # read_flight says what is wrong
    text = f"reading {args.bag} ({size / 2**20:.0f} MiB)"
    try:
        with Activity("eval", text, enabled=show and size > LARGE_BAG_BYTES):
            flight = read_flight(args.bag)
    except BagError as exc:
        raise CliError(str(exc)) from None
    for w in flight.warnings:
        warn(w)
    sup_start = args.sup_start
    if sup_start is None:
        sup_start = recorded_sup_start(flight)
        sup_start = SUP_START_S if sup_start is None else sup_start
    s = evaluate(flight, sup_start)
    last_t = float(flight.t[-1]) if flight.steps else None
    s["sup_error_note"] = sup_note(s["sup_error_m"], last_t, s["sim_time_s"], sup_start, "the flight",
                                   BAG_HINT)  # fmt: skip
    plot_error = None
    if plot_dir is not None:
        try:
            require_plotting()
            from ..bag.plots import plot_flight

            with Activity("eval", f"plotting into {plot_dir}", enabled=show):
                s["plots"] = [str(p) for p in plot_flight(flight, plot_dir, sup_start)]
        except CliError as exc:
            plot_error = str(exc)
    if args.json:
        print_json(s)
    else:
        sup = s["sup_error_m"]
        rms = s["rms_error_m"]
        det = s["min_abs_det_normalized"]
        print(
            f"{s['bag']}: {s['steps']} steps ({s['sim_time_s']:.3f} s); sup e(t >= {sup_start:g} s) = "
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
    sys.stdout.flush()
    if s["sup_error_note"]:
        note(s["sup_error_note"])
    if plot_error:
        raise CliError(plot_error)
    return 0
