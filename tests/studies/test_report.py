"""The claims report on synthetic results: fractions, the shipped column, the tables."""

from __future__ import annotations

import csv

from tiltrotor_ros.studies import parse_study
from tiltrotor_ros.studies.report import sample_rows, write_report
from tiltrotor_ros.studies.runner import prepare

from .test_claims import grid

STUDY = """
[study]
name = "synthetic"
sampling = "lhs"
samples = 12
seed = 5
baseline = true
[run]
cells = "paper"
[[run.extra]]
gait = "walk"
period_s = 3.0
reference = "line"
decoupler = "modified"
scale = 6
[axes]
kp = { range = [0.1, 1.0], log = true }
[report]
kind = "claims"
"""


def test_the_claims_report_counts_each_claim_over_the_reconstructions(tmp_path):
    p = prepare(parse_study(STUDY, "s.toml"), tmp_path / "out")
    assert len(p.samples) == 13 and len(p.runs) == 13 * 49
    kps = sorted(s["kp"] for s in p.samples[1:])
    for s, values in enumerate(p.samples):
        # C1 fails for the 6 reconstructions with the smallest k_p (modified = conventional)
        broken = s > 0 and values["kp"] < kps[6]
        rows = grid({k: 5.0 for k in grid() if broken and k[3] == "modified" and k[0] == "run"})
        ids = p.cell_ids(s)
        for cell, rid in zip(p.study.cells, ids, strict=True):
            key = (cell.gait, cell.period_s, cell.reference, cell.decoupler) + (
                (cell.scale,) if cell.scale else ()
            )
            p.journal[rid] = {"id": rid, **rows[key]}
    assert sample_rows(p, 0)[("walk", 1.0, "line", "conventional")]["sup_error_m"] == 2.47
    written = write_report(p, tmp_path / "report")
    md = (tmp_path / "report" / "claims.md").read_text()
    assert "| C1 | modified much smaller than conventional everywhere |" in md
    c1 = next(line for line in md.splitlines() if line.startswith("| C1 "))
    assert "| holds | 50 % (6/12) |" in c1
    c7 = next(line for line in md.splitlines() if line.startswith("| C7 "))
    assert "100 % (12/12)" in c7
    assert "Spearman" in md  # kp decides C1 here: a global sensitivity row
    kp_row = next(line for line in md.splitlines() if line.startswith("| kp |"))
    assert "**+0.87**" in kp_row
    with open(tmp_path / "report" / "claims.csv") as f:
        per = list(csv.DictReader(f))
    assert len(per) == 13 and per[0]["shipped"] == "True"
    assert {p.name for p in written} >= {"claims.md", "claims.csv", "claims_summary.csv"}
