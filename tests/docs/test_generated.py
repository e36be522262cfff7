"""The generated reference pages (CLI, wire contract, parameters) equal a regeneration from the
code, and ``docs/gen.py --check`` fails on a page that does not."""

from __future__ import annotations

import argparse
import importlib.util
import shutil
import subprocess
import sys
from pathlib import Path

from .pages import DOCS


def _gen():
    spec = importlib.util.spec_from_file_location("docs_gen", DOCS / "gen.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def test_the_generated_pages_are_current():
    pages = _gen().generate()
    assert set(pages) == {
        "reference/cli.md",
        "reference/wire-contract.md",
        "reference/parameters.md",
    }
    for page, text in pages.items():
        assert (DOCS / page).read_text() == text, f"docs/{page} is stale: run python docs/gen.py"


def test_the_pages_come_from_the_code():
    """What the pages must name, taken from the sources themselves."""
    from msgs_schema import contract as C
    from tiltrotor_ros.cli.main import build_parser
    from tiltrotor_ros.config import RunConfig
    from tiltrotor_ros.core import fields

    pages = _gen().generate()
    ap = build_parser("*")
    fly = next(a for a in ap._actions if a.choices and "fly" in a.choices).choices["fly"]
    for action in fly._actions:
        if isinstance(action, argparse._HelpAction):
            continue
        for opt in action.option_strings:
            assert f"`{opt}" in pages["reference/cli.md"], opt
    for t in C.TOPICS:
        assert t.type in pages["reference/wire-contract.md"], t.name
    for leaf in fields.leaves(RunConfig, exposed_only=True):
        assert f"`{leaf.name}`" in pages["reference/parameters.md"], leaf.name


def test_a_stale_page_fails_the_check(tmp_path: Path):
    docs = tmp_path / "docs"
    shutil.copytree(DOCS, docs, ignore=shutil.ignore_patterns("__pycache__"))
    check = [sys.executable, str(docs / "gen.py"), "--check"]
    r = subprocess.run(check, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stdout + r.stderr
    page = docs / "reference/parameters.md"
    page.write_text(page.read_text().replace("| `kp` |", "| `kp_renamed` |", 1))
    assert "kp_renamed" in page.read_text()
    r = subprocess.run(check, cwd=tmp_path, capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and "docs/reference/parameters.md: stale" in r.stdout, r.stdout
    # without --check it rewrites the page; then the check passes again
    subprocess.run(check[:-1], cwd=tmp_path, check=True, capture_output=True, timeout=120)
    assert "kp_renamed" not in page.read_text()
    assert subprocess.run(check, cwd=tmp_path, capture_output=True, timeout=120).returncode == 0
