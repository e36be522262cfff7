"""``tiltrotor grid``: the paper's experiment grid, its tables and figures."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..experiments.grid import (
    DECOUPLERS,
    PAPER_GAITS,
    PERIODS,
    REFERENCES,
    extra_cells,
    paper_cells,
    progress_bar,
    run_grid,
    write_tables,
)
from .common import CliError, compile_notice, finite_float, positive_float, print_json


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser(
        "grid", help="the paper's 48-run grid (+ trot and set-point rows), tables and figures"
    )
    ap.add_argument("--out", default="out/grid", help="output folder (default out/grid)")
    ap.add_argument("--engine", choices=("inprocess", "ros"), default="inprocess")
    ap.add_argument(
        "--jobs", type=int, default=None, help="parallel runs (default: all cores; in-process only)"
    )
    ap.add_argument("--json", action="store_true", help="print every cell as JSON")
    ap.add_argument("--no-extra", action="store_true", help="only the paper's 48 cells")
    ap.add_argument("--no-figures", action="store_true", help="skip the PNG figures")
    ap.add_argument(
        "--gaits", nargs="+", choices=PAPER_GAITS, default=list(PAPER_GAITS), help="subset of gaits"
    )
    ap.add_argument(
        "--periods",
        nargs="+",
        type=positive_float,
        default=list(PERIODS),
        help="subset of periods [s]",
    )
    ap.add_argument("--references", nargs="+", choices=REFERENCES, default=list(REFERENCES))
    ap.add_argument("--decouplers", nargs="+", choices=DECOUPLERS, default=list(DECOUPLERS))
    ap.add_argument(
        "--duration", type=positive_float, default=None, help="override every run's duration [s]"
    )
    ap.add_argument(
        "--sup-start",
        type=finite_float,
        default=20.0,
        help="start of the supremum [s] (default 20)",
    )
    ap.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if args.jobs is not None and args.jobs < 1:
        raise CliError("--jobs must be >= 1")
    cells = paper_cells(args.gaits, args.periods, args.references, args.decouplers)
    full = (set(args.gaits), set(args.periods), set(args.references)) == (
        set(PAPER_GAITS),
        set(PERIODS),
        set(REFERENCES),
    )
    if not args.no_extra and full:
        cells += extra_cells(args.decouplers)
    out = Path(args.out)
    compile_notice()
    rows = run_grid(cells, engine=args.engine, jobs=args.jobs, duration=args.duration, sup_start=args.sup_start,
                    out=out, progress=progress_bar)  # fmt: skip
    written = write_tables(rows, out)
    if not args.no_figures and full and args.duration is None:
        from ..experiments.figures import write_figures

        written += write_figures(rows, out)
    if args.json:
        print_json(rows)
    else:
        print((out / "results.md").read_text())
        for p in written:
            print(f"wrote {p}")
    return 0
