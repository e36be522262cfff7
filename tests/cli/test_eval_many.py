"""``tiltrotor eval`` of many bags (issue 24): several bags, or a folder of bag directories, on
a process pool, one row (``--json``: one JSON line) each in the order given; a damaged or foreign
bag is one error row and exit status 2, not the end of the run; one bag prints as before."""

from __future__ import annotations

import json
import shutil

import pytest

from tiltrotor_ros.bag import per_message
from tiltrotor_ros.bag.evaluate import evaluate

from ._util import SAMPLE_BAG, run_cli, run_main


@pytest.fixture(scope="module")
def folder(tmp_path_factory):
    """Three copies of the sample bag, a foreign file posing as a bag, a truncated copy."""
    d = tmp_path_factory.mktemp("many")
    for name in ("a", "b", "c"):
        shutil.copytree(SAMPLE_BAG, d / name)
    (d / "foreign").mkdir()
    (d / "foreign" / "x_0.mcap").write_bytes(b"\x89MCAP0\r\n" + b"junk" * 100)
    shutil.copytree(SAMPLE_BAG, d / "cut")
    mcap = next((d / "cut").glob("*.mcap"))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    return d


def test_a_folder_of_bags_is_one_json_line_each_on_a_pool(folder):
    r = run_cli("eval", str(folder), "--sup-start", "1", "--json", "--jobs", "2")
    assert r.returncode == 2, r.stderr
    rows = [json.loads(line) for line in r.stdout.splitlines()]
    names = ["a", "b", "c", "cut", "foreign"]
    assert len(rows) == len(names) and all(
        f"/{n}" in row["bag"] for row, n in zip(rows, names, strict=True)
    )
    want = evaluate(per_message.read_flight(SAMPLE_BAG), 1.0)
    for row in rows[:3]:
        assert {k: v for k, v in row.items() if k not in ("bag", "sup_error_note")} == {
            k: v for k, v in want.items() if k != "bag"
        }
    assert rows[3]["status"] == "truncated" and rows[3]["steps"] < 3000
    assert rows[4]["status"] == "error" and "foreign" in rows[4]["error"]
    assert "1 of 5 bag(s) could not be evaluated" in r.stderr and "Traceback" not in r.stderr


def test_the_table_has_a_row_per_bag_and_an_error_row(folder):
    rc, out, _ = run_main("eval", str(folder / "a"), str(folder / "foreign"), str(folder / "nope"))
    lines = out.splitlines()
    assert rc == 2 and lines[0].startswith("bag") and len(lines) == 4
    assert " 3000 " in lines[1] and lines[1].endswith("ok")
    assert "error:" in lines[2] and "no such bag" in lines[3]


def test_one_bag_prints_as_before():
    rc, out, _ = run_main("eval", str(SAMPLE_BAG), "--sup-start", "1", "--json")
    assert rc == 0 and len(out.splitlines()) == 1
    s = json.loads(out)
    assert {k: v for k, v in s.items() if k != "sup_error_note"} == evaluate(
        per_message.read_flight(SAMPLE_BAG), 1.0
    )
    rc, out, _ = run_main("eval", str(SAMPLE_BAG), "--sup-start", "1")
    assert rc == 0 and out.startswith(f"{s['bag']}: 3000 steps (3.000 s); sup e(t >= 1 s) = ")


def test_plots_are_for_one_bag(folder, tmp_path):
    rc, _, err = run_main("eval", str(folder / "a"), str(folder / "b"), "--plot", str(tmp_path))
    assert rc == 2 and "--plot: give one bag" in err
