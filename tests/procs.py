"""Processes as /proc sees them, for tests that check what is left running (Linux)."""

from __future__ import annotations

from pathlib import Path


def alive(pid: int) -> bool:
    """Running (a zombie, exited but not reaped, is not)."""
    try:
        with open(f"/proc/{pid}/stat") as f:
            return f.read().rsplit(")", 1)[-1].split()[0] != "Z"
    except OSError:
        return False


def child_of(ppid: int) -> int | None:
    """A child process of ``ppid`` (the first /proc lists), or None."""
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                if int((d / "stat").read_text().rsplit(")", 1)[-1].split()[1]) == ppid:
                    return int(d.name)
            except OSError:
                continue
    return None
