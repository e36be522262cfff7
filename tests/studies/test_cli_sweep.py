"""``tiltrotor sweep``: bad input is one line with exit 2 and writes nothing; dry runs; a sweep."""

from __future__ import annotations

import json

import pytest

from tiltrotor_ros.cli.sweep import main

from .conftest import tiny_study


def run(capsys, *argv):
    code = main([str(a) for a in argv])
    got = capsys.readouterr()
    return code, got.out, got.err


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("[study\n", "not a valid TOML file"),
        ("[axes]\nkpp = { values = [1.0] }\n", "unknown axis 'kpp'"),
        ("[axes]\nkp = { range = [1.0, 0.5], points = 2 }\n", "empty range"),
    ],
)
def test_bad_study_files_exit_2_in_one_line_and_write_nothing(tmp_path, capsys, text, needle):
    spec = tmp_path / "bad.toml"
    spec.write_text(text)
    out = tmp_path / "out"
    code, _, err = run(capsys, spec, "--out", out)
    assert code == 2
    assert needle in err and err.count("\n") == 1 and err.startswith("tiltrotor: error: ")
    assert not out.exists()


def test_a_missing_study_file_exits_2(tmp_path, capsys):
    code, _, err = run(capsys, tmp_path / "nope.toml", "--out", tmp_path / "out")
    assert code == 2 and "no such study file" in err


def test_an_unreachable_scheduler_exits_2_and_writes_nothing(tmp_path, capsys, tiny):
    out = tmp_path / "out"
    code, _, err = run(
        capsys, tiny, "--out", out, "--scheduler", "tcp://127.0.0.1:9", "--connect-timeout", "1"
    )
    assert code == 2 and err.count("\n") == 1
    assert (
        "cannot reach the Dask scheduler at tcp://127.0.0.1:9" in err
        or "needs dask.distributed" in err
    )
    assert not out.exists()


def test_workers_and_a_scheduler_do_not_go_together(tmp_path, capsys, tiny):
    code, _, err = run(capsys, tiny, "--scheduler", "tcp://127.0.0.1:9", "--workers", "2")
    assert code == 2 and "--workers" in err


def test_dry_run_prints_the_run_count_and_writes_nothing(tmp_path, capsys, tiny):
    out = tmp_path / "out"
    code, stdout, _ = run(capsys, tiny, "--out", out, "--dry-run", "--json")
    info = json.loads(stdout)
    assert code == 0 and info["runs"] == 16 and info["to_run"] == 16 and info["samples"] == 4
    assert info["steps_to_run"] == 16 * 2000
    assert not out.exists()


def test_a_sweep_then_a_resumed_one(tmp_path, capsys):
    spec = tiny_study(
        tmp_path, sampling="oat", samples=None, duration=2.0, extra='[report]\nkind = "oat"\n'
    )
    out = tmp_path / "out"
    code, stdout, _ = run(capsys, spec, "--out", out, "--workers", "2", "--json")
    s = json.loads(stdout)
    assert code == 0 and s["runs"] == s["ran"] == 5 * 4 and s["statuses"] == {"ok": 20}
    assert s["runs_per_s"] > 0 and any(p.endswith("oat.md") for p in s["report"])
    md = (out / "oat.md").read_text()
    assert "**kp**" in md and "| **0.25** |" in md  # the baseline row is marked
    code, stdout, _ = run(capsys, spec, "--out", out, "--workers", "2")
    assert code == 0 and "0 run(s)" in stdout and "20 done before" in stdout
    code, stdout, _ = run(capsys, spec, "--out", out, "--dry-run", "--json")
    assert json.loads(stdout)["to_run"] == 0
