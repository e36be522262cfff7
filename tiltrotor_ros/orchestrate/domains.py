"""A ROS_DOMAIN_ID of our own: an exclusive lock file per domain id, held for the flight."""

from __future__ import annotations

import fcntl
import os
import random
import tempfile
from pathlib import Path

LOCK_DIR = Path(tempfile.gettempdir()) / "tiltrotor-ros-domains"
# FastDDS maps domain d to UDP ports 7400 + 250 d + ...: keep well inside the valid range.
DOMAIN_RANGE = range(1, 200)


class DomainLease:
    """``with DomainLease() as d:`` holds domain ``d.id`` until the block ends."""

    def __init__(self, domain_id: int | None = None) -> None:
        self.requested = domain_id
        self.id = -1
        self._fd: int | None = None

    def __enter__(self) -> DomainLease:
        LOCK_DIR.mkdir(parents=True, exist_ok=True)
        ids = (
            [self.requested]
            if self.requested is not None
            else random.Random(os.getpid() ^ os.urandom(4)[0]).sample(
                list(DOMAIN_RANGE), len(DOMAIN_RANGE)
            )
        )
        for d in ids:
            fd = os.open(LOCK_DIR / f"{d}.lock", os.O_CREAT | os.O_RDWR, 0o666)
            try:
                fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                os.close(fd)
                continue
            self.id, self._fd = d, fd
            return self
        raise RuntimeError(
            "no free ROS domain id"
            + (f" ({self.requested} is in use)" if self.requested is not None else "")
        )

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = None


def held(domains: set[int]) -> list[int]:
    """Which of ``domains`` someone holds now (their lock is taken): after a flight, none of its
    own should be (a leak check; other flights on the machine may hold other domains)."""
    out = []
    for d in sorted(domains):
        path = LOCK_DIR / f"{d}.lock"
        if not path.exists():
            continue
        fd = os.open(path, os.O_RDWR)
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
            fcntl.flock(fd, fcntl.LOCK_UN)
        except OSError:
            out.append(d)
        finally:
            os.close(fd)
    return out
