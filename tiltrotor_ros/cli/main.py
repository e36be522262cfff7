"""Entry point of the ``tiltrotor`` console script."""

from __future__ import annotations

import argparse
import sys

from .. import __version__
from . import bag, evaluate, fly, gait, grid, replay, sim
from .common import EXIT_USAGE, CliError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(f"{self.prog}: error: {message}", file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="tiltrotor", description="Cat-inspired gaits for a tilt-rotor (Shen & Tsuchiya 2022)."
    )
    ap.add_argument("--version", action="version", version=f"tiltrotor {__version__}")
    sub = ap.add_subparsers(dest="command", required=True, parser_class=_Parser)
    sim.add_parser(sub)
    gait.add_parser(sub)
    fly.add_parser(sub)
    evaluate.add_parser(sub)
    replay.add_parser(sub)
    grid.add_parser(sub)
    bag.add_parser(sub)
    return ap


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except CliError as exc:
        print(f"tiltrotor: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("tiltrotor: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
