"""Gait tables as data: keyframes of four tilt angles over one normalized period.

File format (TOML; comments carry the source and assumptions)::

    name = "walk"                  # identifier
    label = "W"                    # short axis label for plots
    description = "..."            # what the gait is
    source = "..."                 # where the numbers come from ([paper] / [assumption])
    interpolation = "linear"       # "linear" (periodic piecewise-linear) or "cubic" (periodic spline)
    default_scale = 3              # the paper's 1/n scaling for this gait (n >= 1)
    [keyframes]
    phase = [0.0, 0.1, ...]        # fraction of the period, strictly increasing, in [0, 1)
    alpha_deg = [[a1, a2, a3, a4], ...]   # one row per phase, degrees, |a| <= 90

The waveform is periodic: after the last keyframe it returns to the first at phase 1.
"""

from __future__ import annotations

import dataclasses
import math
import tomllib
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

INTERPOLATIONS = ("linear", "cubic")
GAIT_NAMES: tuple[str, ...] = ("trot", "walk", "run", "transverse_gallop", "rotary_gallop")
MAX_TILT_DEG = 90.0


class GaitFileError(ValueError):
    """A gait file that cannot be used; the message names the file and the problem."""


@dataclass(frozen=True)
class GaitTable:
    """A validated gait table (angles in degrees, as in the file)."""

    name: str
    label: str
    description: str
    source: str
    interpolation: str
    default_scale: int
    phase: tuple[float, ...]
    alpha_deg: tuple[tuple[float, float, float, float], ...]
    path: str = ""

    @property
    def max_tilt_deg(self) -> float:
        return max(abs(a) for row in self.alpha_deg for a in row)


def _fail(origin: str, problem: str) -> GaitFileError:
    return GaitFileError(f"{origin}: {problem}")


def _number(origin: str, where: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise _fail(origin, f"{where} must be a number, got {value!r}")
    v = float(value)
    if not math.isfinite(v):
        raise _fail(origin, f"{where} is not finite ({value!r})")
    return v


def parse_gait(data: dict[str, Any], origin: str) -> GaitTable:
    """Validate a parsed gait document; raises GaitFileError naming ``origin`` and the problem."""
    if not isinstance(data, dict):
        raise _fail(origin, "top level must be a table")
    for key in ("name", "interpolation", "keyframes"):
        if key not in data:
            raise _fail(origin, f"missing key '{key}'")
    name = data["name"]
    if not isinstance(name, str) or not name.strip():
        raise _fail(origin, "'name' must be a non-empty string")
    interp = data["interpolation"]
    if interp not in INTERPOLATIONS:
        raise _fail(
            origin, f"'interpolation' must be one of {', '.join(INTERPOLATIONS)}, got {interp!r}"
        )
    scale = data.get("default_scale", 1)
    if isinstance(scale, bool) or not isinstance(scale, int) or scale < 1:
        raise _fail(origin, f"'default_scale' must be an integer >= 1, got {scale!r}")
    kf = data["keyframes"]
    if not isinstance(kf, dict):
        raise _fail(origin, "'keyframes' must be a table with 'phase' and 'alpha_deg'")
    for key in ("phase", "alpha_deg"):
        if key not in kf:
            raise _fail(origin, f"missing key 'keyframes.{key}'")
    phases_raw, rows_raw = kf["phase"], kf["alpha_deg"]
    if not isinstance(phases_raw, list) or not isinstance(rows_raw, list):
        raise _fail(origin, "'keyframes.phase' and 'keyframes.alpha_deg' must be arrays")
    if len(phases_raw) < 2:
        raise _fail(origin, f"need at least 2 keyframes, got {len(phases_raw)}")
    if len(phases_raw) != len(rows_raw):
        raise _fail(
            origin, f"{len(phases_raw)} phases but {len(rows_raw)} rows of angles in 'keyframes'"
        )
    phases = [_number(origin, f"keyframes.phase[{i}]", v) for i, v in enumerate(phases_raw)]
    for i, ph in enumerate(phases):
        if not 0.0 <= ph < 1.0:
            raise _fail(origin, f"keyframes.phase[{i}] = {ph} is outside [0, 1)")
        if i and ph <= phases[i - 1]:
            raise _fail(
                origin,
                f"keyframes.phase must increase strictly: phase[{i}] = {ph} after {phases[i - 1]}",
            )
    rows = []
    for i, row in enumerate(rows_raw):
        if not isinstance(row, list) or len(row) != 4:
            n = len(row) if isinstance(row, list) else "not an array"
            raise _fail(origin, f"keyframes.alpha_deg[{i}] must hold 4 angles, got {n}")
        vals = tuple(
            _number(origin, f"keyframes.alpha_deg[{i}][{j}]", v) for j, v in enumerate(row)
        )
        for j, v in enumerate(vals):
            if abs(v) > MAX_TILT_DEG:
                raise _fail(
                    origin, f"keyframes.alpha_deg[{i}][{j}] = {v} exceeds +-{MAX_TILT_DEG} deg"
                )
        rows.append(vals)
    text = {k: data.get(k, "") for k in ("label", "description", "source")}
    for k, v in text.items():
        if not isinstance(v, str):
            raise _fail(origin, f"'{k}' must be a string")
    return GaitTable(
        name=name,
        label=text["label"] or name[:2].upper(),
        description=text["description"],
        source=text["source"],
        interpolation=interp,
        default_scale=scale,
        phase=tuple(phases),
        alpha_deg=tuple(rows),  # type: ignore[arg-type]
        path=origin,
    )


def parse_gait_text(text: str, origin: str) -> GaitTable:
    """Validate a gait table given as TOML text (``origin`` names it in errors)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise _fail(origin, f"not valid TOML ({exc})") from None
    table = parse_gait(data, origin)
    return dataclasses.replace(table, path="")


def load_gait_file(path: str | Path) -> GaitTable:
    """Load and validate a user gait file."""
    origin = str(path)
    try:
        raw = Path(path).read_bytes()
    except OSError as exc:
        raise _fail(origin, f"cannot read file ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise _fail(origin, f"not valid TOML ({exc})") from None
    return parse_gait(data, origin)


def load_gait(name: str) -> GaitTable:
    """Load one of the shipped gaits by name."""
    if name not in GAIT_NAMES:
        raise GaitFileError(f"unknown gait {name!r}; choose one of {', '.join(GAIT_NAMES)}")
    ref = resources.files("tiltrotor_ros.gaits") / "data" / f"{name}.toml"
    with resources.as_file(ref) as p:
        return load_gait_file(p)
