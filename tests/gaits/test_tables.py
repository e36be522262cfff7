"""Gait tables: shipped data, schedule (period, 1/n scale, alpha-dot) and file validation."""

from __future__ import annotations

import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from tiltrotor_ros.gaits import GAIT_NAMES, Gait, GaitFileError, load_gait, load_gait_file
from tiltrotor_ros.gaits.construct import FOOTFALLS, to_toml
from tiltrotor_ros.gaits.table import parse_gait

GOOD = """
name = "mine"
interpolation = "linear"
default_scale = 2
[keyframes]
phase = [0.0, 0.5]
alpha_deg = [[10.0, -10.0, 5.0, 0.0], [-10.0, 10.0, -5.0, 0.0]]
"""


@pytest.mark.parametrize("name", GAIT_NAMES)
def test_shipped_gaits_load_with_source_and_four_angles(name):
    t = load_gait(name)
    assert t.name == name and "[assumption]" in t.source and t.description
    assert all(len(row) == 4 for row in t.alpha_deg)
    assert t.default_scale == (3 if name in ("walk", "transverse_gallop", "rotary_gallop") else 1)


def test_shipped_files_are_what_the_generator_writes():
    data = Path(__file__).resolve().parents[2] / "tiltrotor_ros" / "gaits" / "data"
    for f in FOOTFALLS:
        assert (data / f"{f.name}.toml").read_text() == to_toml(f)


def test_period_stretch_and_scale():
    table = load_gait("walk")
    g1, g3 = Gait(table, 1.0, 1), Gait(table, 3.0, 3)
    for t in np.linspace(0.0, 2.9, 37):
        a1, r1 = g1.sample(t / 3.0)
        a3, r3 = g3.sample(t)
        assert np.allclose(np.array(a3), np.array(a1) / 3.0, atol=1e-12)
        assert np.allclose(np.array(r3), np.array(r1) / 9.0, atol=1e-12)


@pytest.mark.parametrize("interp", ["linear", "cubic"])
def test_alpha_dot_is_the_derivative_and_waveform_is_periodic(interp):
    t0 = load_gait("transverse_gallop")
    table = parse_gait(
        {
            "name": "x",
            "interpolation": interp,
            "keyframes": {"phase": list(t0.phase), "alpha_deg": [list(r) for r in t0.alpha_deg]},
        },
        "x",
    )
    g = Gait(table, 2.0, 1)
    h = 1e-6
    for t in (0.013, 0.37, 0.91, 1.55):
        a, r = g.sample(t)
        ap, _ = g.sample(t + h)
        am, _ = g.sample(t - h)
        assert np.allclose((np.array(ap) - np.array(am)) / (2 * h), r, rtol=1e-5, atol=1e-6)
        assert np.allclose(g.sample(t + 2.0)[0], a, atol=1e-12)
    for ph, row in zip(table.phase, table.alpha_deg, strict=True):
        assert np.allclose(np.degrees(g.sample(ph * 2.0)[0]), row, atol=1e-9)


def test_gait_rejects_bad_period_and_scale():
    t = load_gait("trot")
    for kwargs in ({"period_s": 0.0}, {"period_s": -1.0}, {"period_s": math.nan}, {"scale": 0}):
        with pytest.raises(ValueError):
            Gait(t, **kwargs)


def test_user_gait_file_loads(tmp_path):
    p = tmp_path / "mine.toml"
    p.write_text(GOOD)
    t = load_gait_file(p)
    assert t.name == "mine" and t.default_scale == 2 and t.max_tilt_deg == 10.0


@pytest.mark.parametrize(
    ("text", "problem"),
    [
        (GOOD.replace('name = "mine"', ""), "missing key 'name'"),
        (GOOD.replace("phase = [0.0, 0.5]", "phase = [0.5, 0.2]"), "increase strictly"),
        (GOOD.replace("phase = [0.0, 0.5]", "phase = [0.0, 1.5]"), "outside [0, 1)"),
        (GOOD.replace("[10.0, -10.0, 5.0, 0.0]", "[10.0, -10.0, 5.0]"), "must hold 4 angles"),
        (GOOD.replace("[10.0, -10.0, 5.0, 0.0]", "[nan, -10.0, 5.0, 0.0]"), "not finite"),
        (GOOD.replace("[10.0, -10.0, 5.0, 0.0]", "[100.0, -10.0, 5.0, 0.0]"), "exceeds"),
        (GOOD.replace('"linear"', '"quintic"'), "interpolation"),
        (GOOD.replace("default_scale = 2", "default_scale = 0"), "default_scale"),
        ("name = ", "not valid TOML"),
    ],
)
def test_bad_gait_files_name_file_and_problem(tmp_path, text, problem):
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(GaitFileError) as exc:
        load_gait_file(p)
    msg = str(exc.value)
    assert msg.startswith(str(p)) and problem in msg and "\n" not in msg


def test_missing_gait_file():
    with pytest.raises(GaitFileError, match="cannot read"):
        load_gait_file("/nonexistent/gait.toml")


values = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-1000, 1000),
    st.text(max_size=3),
    st.booleans(),
    st.none(),
    st.lists(st.floats(-200, 200), max_size=6),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    phases=st.lists(
        st.one_of(st.floats(-0.5, 1.5), st.just(math.nan), values), min_size=0, max_size=7
    ),
    rows=st.lists(
        st.one_of(
            st.lists(
                st.one_of(st.floats(-120, 120), st.just(math.nan), values), min_size=0, max_size=6
            ),
            values,
        ),
        max_size=7,
    ),
    interp=st.one_of(st.sampled_from(["linear", "cubic"]), values),
    drop=st.sampled_from([None, "name", "interpolation", "keyframes"]),
)
def test_random_malformed_tables_fail_cleanly_or_are_valid(phases, rows, interp, drop):
    doc = {
        "name": "rand",
        "interpolation": interp,
        "keyframes": {"phase": phases, "alpha_deg": rows},
    }
    if drop:
        del doc[drop]
    try:
        t = parse_gait(doc, "rand.toml")
    except GaitFileError as exc:
        msg = str(exc)
        assert msg.startswith("rand.toml: ") and "\n" not in msg
        return
    # Accepted: then it must be genuinely valid and usable.
    assert len(t.phase) == len(t.alpha_deg) >= 2
    assert all(0 <= a < b < 1 for a, b in zip(t.phase, t.phase[1:], strict=False))
    assert all(
        len(r) == 4 and all(math.isfinite(v) and abs(v) <= 90 for v in r) for r in t.alpha_deg
    )
    alpha, rate = Gait(t, 1.0, 1).sample(0.3)
    assert all(math.isfinite(v) for v in (*alpha, *rate))


@settings(max_examples=50, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_never_crash_the_loader(blob):
    with tempfile.NamedTemporaryFile(suffix=".toml") as f:
        f.write(blob)
        f.flush()
        try:
            load_gait_file(f.name)
        except GaitFileError as exc:
            assert str(exc).startswith(f.name)
