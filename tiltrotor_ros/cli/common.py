"""Shared CLI plumbing: one-line errors with exit status 2, run flags, JSON output."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any, NoReturn

from ..core.controller import ControllerConfig, PositionGains
from ..core.decouplers import DECOUPLERS
from ..core.gains import READINGS
from ..core.integrators import INTEGRATORS
from ..core.references import REFERENCES
from ..engine.config import RunConfig
from ..gaits import GAIT_NAMES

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


def add_run_flags(ap: argparse.ArgumentParser) -> None:
    """The flags that define one flight (shared by ``sim`` and, later, ``fly``)."""
    g = ap.add_argument_group("run")
    g.add_argument("--gait", choices=GAIT_NAMES, default="trot", help="shipped gait (default trot)")
    g.add_argument("--gait-file", metavar="PATH", help="a gait table file (TOML); overrides --gait")
    g.add_argument(
        "--period",
        type=positive_float,
        default=1.0,
        metavar="T",
        help="gait period [s] (default 1)",
    )
    g.add_argument(
        "--scale",
        type=scale_int,
        default=None,
        metavar="N",
        help="scale the gait's tilt angles by 1/N (default: the paper's scale for the gait)",
    )
    g.add_argument(
        "--reference", choices=REFERENCES, default="line", help="reference (default line)"
    )
    g.add_argument(
        "--decoupler",
        choices=DECOUPLERS,
        default="modified",
        help="attitude-position decoupler (default modified)",
    )
    g.add_argument(
        "--duration",
        type=positive_float,
        default=40.0,
        metavar="S",
        help="simulated seconds (default 40)",
    )
    c = ap.add_argument_group("controller and plant (defaults are documented in the README)")
    c.add_argument(
        "--gains-reading",
        choices=READINGS,
        default="cascade",
        help="how the (A2)-(A4) table is read (default cascade)",
    )
    c.add_argument(
        "--kp", type=finite_float, default=PositionGains.kp, help="outer-loop position gain [1/s^2]"
    )
    c.add_argument(
        "--kd", type=finite_float, default=PositionGains.kd, help="outer-loop velocity gain [1/s]"
    )
    c.add_argument(
        "--attitude-ff",
        choices=("none", "rate"),
        default="rate",
        help="feed-forward of the attitude references' rate",
    )
    c.add_argument(
        "--tilt-rate-ff",
        action=argparse.BooleanOptionalAction,
        default=ControllerConfig.tilt_rate_ff,
        help="add the alpha-dot terms eq. (8) drops to Ma (default on; --no-tilt-rate-ff: the paper's model)",
    )
    c.add_argument(
        "--integrator",
        choices=tuple(INTEGRATORS),
        default="bs3",
        help="bs3 (the paper's ode3, default) or rk4",
    )
    c.add_argument(
        "--backend",
        choices=("auto", "python", "numba"),
        default="auto",
        help="in-process engine: compiled kernel (numba) or the core step by step (same numbers)",
    )
    c.add_argument(
        "--sup-start",
        type=finite_float,
        default=20.0,
        metavar="S",
        help="start of the metric's supremum [s] (default 20)",
    )


def run_config_from_args(args: argparse.Namespace) -> RunConfig:
    try:
        cfg = RunConfig(
            gait=args.gait,
            gait_file=args.gait_file,
            period_s=args.period,
            scale=args.scale,
            reference=args.reference,
            duration_s=args.duration,
            integrator=args.integrator,
            sup_start_s=args.sup_start,
            controller=ControllerConfig(
                decoupler=args.decoupler,
                reading=args.gains_reading,
                position=PositionGains(kp=args.kp, kd=args.kd),
                attitude_ff=args.attitude_ff,
                tilt_rate_ff=args.tilt_rate_ff,
            ),
        )
        cfg.make_gait()  # validates the gait (file, period, scale) before anything runs
        return cfg
    except ValueError as exc:  # GaitFileError is a ValueError
        raise CliError(str(exc)) from None


def print_json(obj: Any) -> None:
    print(json.dumps(obj, indent=None, sort_keys=False, allow_nan=False))
