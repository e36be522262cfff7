"""Shared CLI plumbing: one-line errors with exit status 2, run flags, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, NoReturn

from ..config import RunConfig
from ..core import fields

EXIT_USAGE = 2


class CliError(Exception):
    """A user error: printed as one line, exit status 2."""


def fail(message: str) -> NoReturn:
    print(f"tiltrotor: error: {message}", file=sys.stderr)
    raise SystemExit(EXIT_USAGE)


def positive_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not (math.isfinite(v) and v > 0):
        raise argparse.ArgumentTypeError(f"must be a finite number > 0, got {text!r}")
    return v


def finite_float(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"must be finite, got {text!r}")
    return v


def integer(text: str) -> int:
    try:
        return int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None


def scale_int(text: str) -> int:
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"scale must be an integer n >= 1 (meaning 1/n), got {text!r}"
        ) from None
    if v < 1:
        raise argparse.ArgumentTypeError(
            f"scale must be an integer n >= 1 (meaning 1/n), got {text!r}"
        )
    return v


def _flag_kwargs(leaf: fields.Leaf) -> dict[str, Any]:
    """argparse keywords for one declared field (its value is checked by the dataclass)."""
    kw: dict[str, Any] = {"dest": leaf.name, "default": argparse.SUPPRESS, "help": leaf.help()}
    if leaf.spec.choices:
        return {**kw, "choices": leaf.spec.choices}
    base = leaf.kind.base
    if base == "bool":
        return {**kw, "action": argparse.BooleanOptionalAction}
    if base == "int":
        return {**kw, "type": integer, "metavar": "N"}
    if base == "str":
        return {**kw, "metavar": "PATH" if leaf.name.endswith("file") else "TEXT"}
    metavar = "S" if leaf.spec.unit == "s" else "X"
    if base == "tuple":
        return {**kw, "type": finite_float, "nargs": leaf.kind.size, "metavar": metavar}
    return {**kw, "type": finite_float, "metavar": metavar}


RUN_GROUPS = (
    ("run", lambda leaf: leaf.path[0] not in ("controller", "vehicle")),
    ("controller (defaults and deviations from the paper: README)", lambda leaf: leaf.path[0] == "controller"),
    ("vehicle (the paper's values; plant and controller model)", lambda leaf: leaf.path[0] == "vehicle"),
)  # fmt: skip


def add_run_flags(ap: argparse.ArgumentParser) -> None:
    """A flag for every declared field of ``RunConfig`` (``core.fields``): the flags that
    define one flight, shared by ``sim`` and ``fly``."""
    run_leaves = fields.leaves(RunConfig, exposed_only=True)
    for title, member in RUN_GROUPS:
        g = ap.add_argument_group(title)
        for leaf in run_leaves:
            if member(leaf):
                g.add_argument(leaf.flag, **_flag_kwargs(leaf))


def run_config_from_args(args: argparse.Namespace) -> RunConfig:
    """The RunConfig of the given flags (the others keep their declared defaults)."""
    given = {leaf.name: getattr(args, leaf.name) for leaf in fields.leaves(RunConfig, exposed_only=True)
             if hasattr(args, leaf.name)}  # fmt: skip
    try:
        cfg = fields.from_flat(RunConfig, given)
        cfg.make_gait()  # validates the gait (file, period, scale) before anything runs
        return cfg
    except ValueError as exc:  # GaitFileError is a ValueError
        raise CliError(str(exc)) from None


def compile_notice() -> None:
    """Say once, on stderr, when this run compiles the core's kernels (the first run after an
    install or an edit of the core; later runs load them from the cache)."""
    from ..core import jit

    if jit.ENABLED and jit.NEW_CACHE and not getattr(compile_notice, "done", False):
        compile_notice.done = True  # type: ignore[attr-defined]
        print(f"tiltrotor: compiling the core's kernels into {jit.cache_dir()} (first run after an "
              "install or an edit of the core; about 10 s, cached afterwards)",
              file=sys.stderr, flush=True)  # fmt: skip


def print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=None, sort_keys=False, allow_nan=False))
