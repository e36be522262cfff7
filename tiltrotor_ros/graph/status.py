"""A node's side of its supervisor (ROS-free): structured status reports and dying with it.

A supervisor (``orchestrate.supervisor``) starts each node with two environment variables:

* ``TILTROTOR_STATUS_FD``: a pipe the node writes one JSON object per line to (``report``):
  ``{"kind": "progress", "t": 3.0, "total": 40.0}``, ``{"kind": "resources", "cpu_s": ...}``, ...
  so the supervisor reads structured values instead of scraping logs;
* ``TILTROTOR_PARENT_PID``: the supervisor's pid. ``die_with_parent()`` asks the kernel to send
  SIGTERM when that process ends (``PR_SET_PDEATHSIG``), so no node outlives a supervisor that
  is killed (SIGKILL, OOM, a closed terminal); the recorder finalizes its bag on SIGTERM.

Without them (``ros2 run``) both are no-ops.
"""

from __future__ import annotations

import contextlib
import ctypes
import json
import os
import signal
import sys
from typing import Any

STATUS_FD = "TILTROTOR_STATUS_FD"
PARENT_PID = "TILTROTOR_PARENT_PID"
PR_SET_PDEATHSIG = 1

_stream: Any = None


def _channel() -> Any:
    global _stream
    if _stream is None:
        fd = os.environ.get(STATUS_FD)
        if not fd:
            _stream = False
        else:
            try:
                _stream = os.fdopen(int(fd), "w", buffering=1, closefd=True)
            except (OSError, ValueError):
                _stream = False
    return _stream


def report(kind: str, **values: Any) -> None:
    """Send one status report to the supervisor (nothing when there is none)."""
    stream = _channel()
    if not stream:
        return
    # A write error means the supervisor is gone: die_with_parent takes care of us.
    with contextlib.suppress(OSError, ValueError):
        stream.write(json.dumps({"kind": kind, **values}) + "\n")


def supervised() -> bool:
    """Whether a supervisor started this process (``die_with_parent`` applies)."""
    return bool(os.environ.get(PARENT_PID))


def die_with_parent() -> None:
    """SIGTERM this process when the supervisor that started it ends (Linux); exit at once if
    it already has."""
    parent = os.environ.get(PARENT_PID)
    if not parent or not sys.platform.startswith("linux"):
        return
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):  # pragma: no cover - no prctl
        return
    if os.getppid() != int(parent):  # it died before we could ask
        os.kill(os.getpid(), signal.SIGTERM)
