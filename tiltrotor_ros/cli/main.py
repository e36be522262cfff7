"""Entry point of the ``tiltrotor`` console script."""

from __future__ import annotations

import argparse
import os
import sys

from .. import __version__
from . import bag, evaluate, fly, gait, grid, replay, sim, sweep
from .common import EXIT_USAGE, CliError, one_line

EXIT_INTERRUPTED = 130
EXIT_BROKEN_PIPE = 141  # 128 + SIGPIPE: what a tool killed by a closed pipe reports


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        print(one_line(f"{self.prog}: error: {message} (see {self.prog} --help)"), file=sys.stderr)
        raise SystemExit(EXIT_USAGE)


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(
        prog="tiltrotor",
        description="Cat-inspired gaits for a tilt-rotor (Shen & Tsuchiya 2022): fly them "
        "in-process (sim) or through the ROS 2 graph (fly), evaluate and replay the bags, "
        "analyze the gaits, run the paper's grid and studies beyond it (sweep).",
        epilog="`tiltrotor COMMAND --help` lists a command's options.",
    )
    ap.add_argument("--version", action="version", version=f"tiltrotor {__version__}")
    sub = ap.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sim.add_parser(sub)
    gait.add_parser(sub)
    fly.add_parser(sub)
    evaluate.add_parser(sub)
    replay.add_parser(sub)
    grid.add_parser(sub)
    bag.add_parser(sub)
    sweep.add_parser(sub)
    ap.set_defaults(func=lambda args: _usage(ap))
    _name_parsers(ap)
    return ap


def _name_parsers(ap: argparse.ArgumentParser) -> None:
    """Each (sub)command's parser records its name, so that an unknown option is reported by
    the command it was given to."""
    ap.set_defaults(_parser=ap)
    for action in ap._actions:
        if isinstance(action, argparse._SubParsersAction):
            for sub in action.choices.values():
                _name_parsers(sub)


def _usage(ap: argparse.ArgumentParser) -> int:
    """``tiltrotor`` alone: what it can do."""
    ap.print_help()
    return 0


def _quiet_stdout() -> None:
    """After a closed pipe (``tiltrotor gait show walk | head``): send what is left to
    /dev/null, so the interpreter's last flush does not fail again."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):  # not a real file (tests)
        pass


def main(argv: list[str] | None = None) -> int:
    try:
        args, extra = build_parser().parse_known_args(argv)
        if extra:
            args._parser.error(f"unrecognized arguments: {' '.join(extra)}")
        try:
            code = int(args.func(args) or 0)
        finally:
            sys.stdout.flush()  # a closed pipe shows here, inside the handlers below
        return code
    except CliError as exc:
        print(f"tiltrotor: error: {one_line(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("tiltrotor: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _quiet_stdout()
        return EXIT_BROKEN_PIPE
    except OSError as exc:  # a file we were asked to read or write (the checks missed a case)
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"tiltrotor: error: {one_line(f'{where}{exc.strerror or exc}')}", file=sys.stderr)
        return EXIT_USAGE


if __name__ == "__main__":
    raise SystemExit(main())
