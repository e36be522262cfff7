"""``tiltrotor gait``: list, show, analyze and repair gaits."""

from __future__ import annotations

import argparse
import math

from ..gaits import GAIT_NAMES, Gait, GaitFileError, load_gait, load_gait_file
from ..gaits.singularity import analyze, find_scale
from .common import CliError, finite_float, positive_float, print_json, scale_int


def _gait_source(ap: argparse.ArgumentParser) -> None:
    ap.add_argument("gait", nargs="?", help=f"shipped gait ({', '.join(GAIT_NAMES)})")
    ap.add_argument(
        "--gait-file", metavar="PATH", help="a gait table file instead of a shipped gait"
    )
    ap.add_argument(
        "--period", type=positive_float, default=1.0, metavar="T", help="period [s] (default 1)"
    )


def add_parser(sub: argparse._SubParsersAction) -> None:
    ap = sub.add_parser("gait", help="gait tables and their singularity analysis")
    gsub = ap.add_subparsers(dest="gait_command", required=True)
    p_list = gsub.add_parser("list", help="list the shipped gaits")
    p_list.add_argument("--json", action="store_true")
    p_list.set_defaults(func=cmd_list)
    p_show = gsub.add_parser("show", help="sample a gait at 1 ms over one period")
    _gait_source(p_show)
    p_show.add_argument(
        "--scale", type=scale_int, default=None, metavar="N", help="scale by 1/N (default 1)"
    )
    p_show.add_argument(
        "--json", action="store_true", help='print {"t": [...], "alpha_rad": [[a1..a4], ...]}'
    )
    p_show.add_argument("--plot", metavar="PATH", help="write the waveform figure (PNG)")
    p_show.set_defaults(func=cmd_show)
    p_an = gsub.add_parser("analyze", help="singularity analysis in the roll-pitch diagram")
    _gait_source(p_an)
    p_an.add_argument(
        "--scale", type=scale_int, default=None, metavar="N", help="scale by 1/N (default 1)"
    )
    p_an.add_argument("--json", action="store_true")
    p_an.add_argument(
        "--plot", metavar="PATH", help="write the singular curves for 1, 1/2, 1/3 (PNG)"
    )
    p_an.set_defaults(func=cmd_analyze)
    p_fs = gsub.add_parser("find-scale", help="smallest n whose 1/n scaling reaches a margin")
    _gait_source(p_fs)
    p_fs.add_argument(
        "--margin",
        type=finite_float,
        required=True,
        metavar="DEG",
        help="required distance from (0, 0) to the singular curves [deg]",
    )
    p_fs.add_argument("--json", action="store_true")
    p_fs.set_defaults(func=cmd_find_scale)
    p_fig = gsub.add_parser("figures", help="write the README's gait figures")
    p_fig.add_argument("--out", default="docs/figures", help="output folder (default docs/figures)")
    p_fig.set_defaults(func=cmd_figures)


def _load(args: argparse.Namespace, scale: int | None) -> Gait:
    try:
        if args.gait_file:
            table = load_gait_file(args.gait_file)
        elif args.gait:
            table = load_gait(args.gait)
        else:
            raise CliError("name a gait or pass --gait-file")
        return Gait(table, args.period, 1 if scale is None else scale)
    except (GaitFileError, ValueError) as exc:
        raise CliError(str(exc)) from None


def cmd_list(args: argparse.Namespace) -> int:
    rows = []
    for name in GAIT_NAMES:
        t = load_gait(name)
        rows.append(
            {
                "name": name,
                "label": t.label,
                "default_scale": t.default_scale,
                "max_tilt_deg": t.max_tilt_deg,
                "keyframes": len(t.phase),
                "description": t.description,
            }
        )
    if args.json:
        print_json(rows)
    else:
        for r in rows:
            print(
                f"{r['name']:18s} {r['label']:3s} paper scale 1/{r['default_scale']}  "
                f"max tilt {r['max_tilt_deg']:5.1f} deg  {r['description']}"
            )
    return 0


def cmd_show(args: argparse.Namespace) -> int:
    g = _load(args, args.scale)
    t, alpha, _ = g.sample_period()
    if args.plot:
        from ..gaits.plots import plot_waveform

        plot_waveform(g, args.plot)
    if args.json:
        print_json(
            {
                "gait": g.name,
                "scale": g.scale,
                "period_s": g.period_s,
                "t": t.tolist(),
                "alpha_rad": alpha.tolist(),
            }
        )
    else:
        print(
            f"{g.name}: scale 1/{g.scale}, period {g.period_s:g} s, {len(t)} samples; "
            f"max tilt {math.degrees(abs(alpha).max()):.2f} deg"
        )
        for ti, a in list(zip(t, alpha, strict=True))[:: max(1, len(t) // 20)]:
            print(f"  t={ti:7.3f} s  alpha_deg=" + " ".join(f"{math.degrees(v):8.3f}" for v in a))
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


def cmd_analyze(args: argparse.Namespace) -> int:
    g = _load(args, args.scale)
    a = analyze(g)
    if args.plot:
        from ..gaits.plots import plot_singular_curves

        plot_singular_curves(g, args.plot, scales=sorted({1, 2, 3, g.scale}))
    if args.json:
        print_json(a.to_dict())
    else:
        state = (
            "SINGULAR at zero attitude"
            if a.singular_at_zero_attitude
            else "invertible at zero attitude"
        )
        print(
            f"{a.gait} 1/{a.scale}: {state}; robustness distance {math.degrees(a.min_singular_distance_rad):.2f} deg "
            f"(nearest at t={a.nearest_time_s:.3f} s, phi={math.degrees(a.nearest_attitude_rad[0]):.1f}, "
            f"theta={math.degrees(a.nearest_attitude_rad[1]):.1f} deg); max tilt {a.max_tilt_deg:.1f} deg; "
            f"min hover thrust margin {a.min_hover_thrust_margin:.3f}"
        )
        if args.plot:
            print(f"wrote {args.plot}")
    return 0


def cmd_find_scale(args: argparse.Namespace) -> int:
    g = _load(args, None)
    if not 0 <= args.margin < 90:
        raise CliError(f"--margin must be in [0, 90) deg, got {args.margin:g}")
    try:
        n, a = find_scale(g, math.radians(args.margin))
    except ValueError as exc:
        raise CliError(str(exc)) from None
    if args.json:
        print_json(
            {
                "gait": g.name,
                "margin_deg": args.margin,
                "scale": n,
                **{k: v for k, v in a.to_dict().items() if k != "scale"},
            }
        )
    else:
        print(
            f"{g.name}: smallest n = {n} (scale 1/{n}) reaches "
            f"{math.degrees(a.min_singular_distance_rad):.2f} deg >= {args.margin:g} deg"
        )
    return 0


def cmd_figures(args: argparse.Namespace) -> int:
    from ..gaits.plots import write_readme_figures

    for path in write_readme_figures(args.out):
        print(f"wrote {path}")
    return 0
