"""The docs' pages as a test reads them: the navigation, the fenced blocks of a page, and a
page's shell blocks joined into the one script a reader would type, block after block.

A ``bash`` block is run unless the line just before it is ``<!-- not run: REASON -->`` (the
quick start's ``./dev.sh``, which builds the environment the tests already run in; a command that
needs a system ROS). A ``text`` block right after a ``bash`` block is the output a reader should
see (shown, not compared: it holds times and figures that vary)."""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
DOCS = ROOT / "docs"
FENCE = re.compile(r"^(?P<indent> *)```(?P<lang>[\w+-]*)[^\n]*\n(?P<body>.*?)^(?P=indent)```[ \t]*$",
                   re.S | re.M)  # fmt: skip
NOT_RUN = re.compile(r"<!--\s*not run:\s*(?P<why>.*?)\s*-->\s*$")
BLOCK_MARK = "::tiltrotor-docs-block::"


@dataclass(frozen=True)
class Block:
    lang: str
    text: str
    line: int  # 1-based line of the opening fence
    not_run: str | None  # the reason, for a bash block marked not to run


def blocks(page: str | Path) -> list[Block]:
    text = (DOCS / page).read_text()
    out = []
    for m in FENCE.finditer(text):
        before = text[: m.start()].rstrip("\n").rsplit("\n", 1)[-1]
        why = NOT_RUN.search(before)
        body = "\n".join(ln[len(m["indent"]) :] for ln in m["body"].splitlines())
        out.append(Block(m["lang"], body + "\n", text.count("\n", 0, m.start()) + 1,
                         why["why"] if why else None))  # fmt: skip
    return out


def shell_blocks(page: str | Path) -> list[Block]:
    return [b for b in blocks(page) if b.lang in ("bash", "sh", "shell")]


def script(page: str | Path) -> str:
    """Every shell block to run, in order, as one bash script that marks where each begins."""
    parts = ["set -euo pipefail"]
    for i, b in enumerate(shell_blocks(page)):
        if b.not_run is None:
            parts += [f"echo '{BLOCK_MARK}{i}'", b.text]
    return "\n".join(parts) + "\n"


def split_output(output: str) -> dict[int, str]:
    """{block index: what it printed} from the output of ``script``."""
    out: dict[int, str] = {}
    current = None
    for line in output.splitlines(keepends=True):
        if line.startswith(BLOCK_MARK):
            current = int(line[len(BLOCK_MARK) :])
            out[current] = ""
        elif current is not None:
            out[current] += line
    return out


def _nav_pages(item: Any) -> list[str]:
    if isinstance(item, str):
        return [item]
    if isinstance(item, list):
        return [p for x in item for p in _nav_pages(x)]
    if isinstance(item, dict):
        return [p for v in item.values() for p in _nav_pages(v)]
    return []


def mkdocs_config() -> dict[str, Any]:
    import yaml

    return yaml.safe_load((ROOT / "mkdocs.yml").read_text())


def nav_pages() -> list[str]:
    """Every page of the navigation, in order (paths under docs/)."""
    return _nav_pages(mkdocs_config()["nav"])


def tutorials() -> list[str]:
    return [p for p in nav_pages() if p.startswith("tutorials/") and not p.endswith("index.md")]
