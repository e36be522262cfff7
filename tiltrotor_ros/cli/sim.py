"""``tiltrotor sim``: one run in-process."""

from __future__ import annotations

import argparse
import sys

from ..engine import simulate
from ..engine.run import BACKENDS
from .common import CliError, add_run_flags, compile_notice, print_json, run_config_from_args


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser(
        "sim",
        help="fly one run in-process (no ROS)",
        description="Fly one run in-process and print the paper's metric.",
    )
    add_run_flags(ap)
    ap.add_argument(
        "--backend", choices=BACKENDS, default="auto",
        help="numba: the compiled kernels (auto: when numba is installed); python: the same "
        "source interpreted (slow, for stepping through the equations)",
    )  # fmt: skip
    ap.add_argument("--json", action="store_true", help="print one JSON object")
    ap.add_argument(
        "--bag",
        metavar="PATH",
        help="also record the flight to this bag directory (same topics as fly)",
    )
    ap.add_argument("--overwrite", action="store_true", help="replace an existing bag directory")
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    cfg = run_config_from_args(args)  # validates the gait too
    compile_notice()
    if args.bag:
        from ..bag.engine_bag import simulate_to_bag
        from ..bag.writer import BagExistsError

        try:
            result = simulate_to_bag(cfg, args.bag, overwrite=args.overwrite, backend=args.backend)
        except BagExistsError as exc:
            raise CliError(str(exc)) from None
    else:
        result = simulate(cfg, backend=args.backend)
    s = result.summary()
    if args.bag:
        s["bag"] = str(args.bag)
    if args.json:
        print_json(s)
    else:
        sup = s["sup_error_m"]
        sup_txt = f"{sup:.4f} m" if sup is not None else "n/a (run shorter than the start time)"
        print(
            f"{s['gait']} (1/{s['scale']}, T={s['period_s']:g} s), {s['reference']}, {s['decoupler']} decoupler: "
            f"sup e(t >= {s['sup_start_s']:g} s) = {sup_txt}; status {s['status']}; "
            f"{s['steps']} steps in {s['wall_time_s']:.2f} s wall ({s['steps_per_s']:.0f} steps/s)"
        )
    if result.divergence is not None:
        d = result.divergence
        print(f"tiltrotor sim: diverged at t = {d.t_s:.3f} s: {d.reason}", file=sys.stderr)
    return 0 if result.status != "diverged" else 1
