"""A supervisor of child processes: start them, follow their exits and status reports, stop
them in order. ROS-free and testable with any child (``python -c ...``).

Each child gets its own log file (stdout and stderr), a status pipe it writes JSON lines to and
the supervisor's pid (``graph.status``): a child started here cannot outlive the supervisor, and
its progress and resource figures arrive as values, not as text to scrape.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import subprocess
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..graph.status import PARENT_PID, STATUS_FD

STOP_GRACE_S = (5.0, 3.0)  # after SIGINT, then after SIGTERM, before SIGKILL
LOG_TAIL_BYTES = 64 * 1024


@dataclass
class Child:
    """One supervised process: its name, the process, its log, and its status reports."""

    name: str
    proc: subprocess.Popen
    log_path: Path
    reports: dict[str, dict[str, Any]] = field(default_factory=dict)  # latest report per kind
    _reader: threading.Thread | None = field(default=None, repr=False)

    @property
    def pid(self) -> int:
        return self.proc.pid

    @property
    def returncode(self) -> int | None:
        return self.proc.poll()

    def describe_exit(self) -> str:
        return describe(self.proc.poll())

    def last_problem(self) -> str:
        """The last warning or error line of its log, or that there was none."""
        return last_problem(self.log_path)


def describe(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit status {code}"


PROBLEM_MARKS = ("[ERROR]", "[WARN]", "[FATAL]", "Traceback", "Error:", "error:")


def last_problem(log: Path) -> str:
    """The last WARN/ERROR/FATAL line (or a traceback's last line) of a log, else a note that
    there was none."""
    try:
        with open(log, "rb") as f:
            f.seek(0, os.SEEK_END)
            f.seek(max(0, f.tell() - LOG_TAIL_BYTES))
            lines = f.read().decode(errors="replace").splitlines()
    except OSError:
        return "no log"
    for i in range(len(lines) - 1, -1, -1):
        line = lines[i].strip()
        if line.startswith("Traceback"):  # the exception is the traceback's last line
            tail = [ln.strip() for ln in lines[i + 1 :] if ln.strip() and not ln.startswith(" ")]
            return (tail[0] if tail else line)[-300:]
        if any(m in line for m in PROBLEM_MARKS):
            return line[-300:]
    return "it logged no warning or error"


class Supervisor:
    """``with Supervisor(env, log_dir) as sup:`` start children with ``sup.start``; on exit every
    child still running is stopped (SIGINT, then SIGTERM, then SIGKILL)."""

    def __init__(self, env: dict[str, str], log_dir: Path,
                 on_report: Callable[[Child, dict[str, Any]], None] | None = None) -> None:  # fmt: skip
        self.env = env
        self.log_dir = Path(log_dir)
        self.on_report = on_report
        self.children: dict[str, Child] = {}

    def __enter__(self) -> Supervisor:
        self.log_dir.mkdir(parents=True, exist_ok=True)
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop([[n] for n in reversed(list(self.children))])

    def start(self, name: str, argv: list[str], cwd: str | Path | None = None) -> Child:
        read_fd, write_fd = os.pipe()
        env = {**self.env, STATUS_FD: str(write_fd), PARENT_PID: str(os.getpid())}
        log_path = self.log_dir / f"{name}.log"
        with open(log_path, "wb") as log:
            try:
                proc = subprocess.Popen(
                    argv, env=env, cwd=cwd, stdin=subprocess.DEVNULL, stdout=log, stderr=log,
                    pass_fds=(write_fd,), start_new_session=True,
                )  # fmt: skip
            finally:
                os.close(write_fd)
        child = Child(name, proc, log_path)
        child._reader = threading.Thread(target=self._read, args=(child, read_fd), daemon=True)
        child._reader.start()
        self.children[name] = child
        return child

    def _read(self, child: Child, fd: int) -> None:
        with os.fdopen(fd, "r", errors="replace") as stream:
            for line in stream:
                try:
                    rep = json.loads(line)
                except ValueError:
                    continue
                if not isinstance(rep, dict) or "kind" not in rep:
                    continue
                child.reports[str(rep["kind"])] = rep
                if self.on_report:
                    self.on_report(child, rep)

    def ended(self) -> list[Child]:
        """The children that have exited, in start order."""
        return [c for c in self.children.values() if c.proc.poll() is not None]

    def wait(self, name: str, timeout: float) -> int | None:
        with contextlib.suppress(subprocess.TimeoutExpired):
            return self.children[name].proc.wait(timeout=timeout)
        return None

    def stop(
        self, stages: Iterable[Iterable[str]], grace: tuple[float, float] = STOP_GRACE_S
    ) -> dict[str, int | None]:
        """Stop the children stage by stage (the names of a stage together): SIGINT, then
        SIGTERM after ``grace[0]``, SIGKILL after ``grace[1]`` more (a stopped process is
        continued first). Returns exit codes."""
        codes = {}
        for stage in stages:
            kids = [self.children[n] for n in stage if n in self.children]
            _stop([c.proc for c in kids], grace)
            for c in kids:
                codes[c.name] = c.proc.poll()
                if c._reader is not None:
                    c._reader.join(timeout=1.0)
        return codes


def _stop(procs: list[subprocess.Popen], grace: tuple[float, float]) -> None:
    for sig, wait_s in (
        (signal.SIGINT, grace[0]),
        (signal.SIGTERM, grace[1]),
        (signal.SIGKILL, 5.0),
    ):
        running = [p for p in procs if p.poll() is None]
        if not running:
            return
        for p in running:
            with contextlib.suppress(ProcessLookupError):
                if sig != signal.SIGKILL:
                    os.kill(p.pid, signal.SIGCONT)  # a stopped process cannot handle signals
                p.send_signal(sig)
        end = time.monotonic() + wait_s
        for p in running:
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.0, end - time.monotonic()))


def wait_until(condition: Callable[[], bool], timeout: float, period: float = 0.05) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        time.sleep(period)
    return condition()
