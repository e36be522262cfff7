"""The output folder: resume bookkeeping, cut journal lines, another study, the lock."""

from __future__ import annotations

import json

import pytest

from tiltrotor_ros.studies import StudyError, load_study
from tiltrotor_ros.studies.runner import prepare
from tiltrotor_ros.studies.store import JOURNAL, Store, read_journal

from .conftest import tiny_study


def test_a_cut_journal_line_is_dropped_and_error_rows_are_retried(tmp_path, tiny):
    out = tmp_path / "out"
    p = prepare(load_study(tiny), out)
    ids = [r.id for r in p.runs]
    with Store(out).open(p.record()) as st:
        st.append([{"id": ids[0], "status": "ok"}, {"id": ids[1], "status": "error"}])
    with open(out / JOURNAL, "a") as f:
        f.write('{"id": "' + ids[2] + '", "stat')  # a client killed mid-write
    rows, bad = read_journal(out)
    assert bad == 1 and set(rows) == {ids[0], ids[1]}
    again = prepare(load_study(tiny), out)
    assert again.done == {ids[0]}
    assert [r.id for r in again.pending] == ids[1:]
    with Store(out).open(again.record()) as st:  # rewrites the journal without the cut line
        st.append([{"id": ids[2], "status": "ok"}])
    lines = (out / JOURNAL).read_text().splitlines()
    assert [json.loads(x)["id"] for x in lines] == [ids[0], ids[1], ids[2]]


def test_a_folder_of_another_study_is_refused_and_left_alone(tmp_path, tiny):
    out = tmp_path / "out"
    p = prepare(load_study(tiny), out)
    with Store(out).open(p.record()):
        pass
    before = sorted(x.name for x in out.iterdir())
    other = tiny_study(tmp_path, duration=3.0)
    with pytest.raises(StudyError, match="holds another study"):
        prepare(load_study(other), out)
    assert sorted(x.name for x in out.iterdir()) == before


def test_two_sweeps_cannot_write_one_folder(tmp_path, tiny):
    out = tmp_path / "out"
    p = prepare(load_study(tiny), out)
    with Store(out).open(p.record()), pytest.raises(StudyError, match="another sweep is writing"):
        Store(out).open(p.record())
