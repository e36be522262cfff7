"""A node's resource report at exit (ROS-free): sent to its supervisor as a status report
(``graph.status``) and written to its log as one line for people::

    [resources] cpu_s=3.214 peak_rss_mb=72.4

CPU time (user + system) comes from the kernel's rusage of the process itself and the peak
resident set size from ``VmHWM`` in ``/proc/self/status`` (the high-water mark of this program's
address space), so both are exact, not sampled. ``ru_maxrss`` is only the fallback off Linux: it
keeps the high-water mark from before ``exec``, i.e. the size of the process that forked us.
"""

from __future__ import annotations

import os
import re
import resource

TAG = "[resources]"
_LINE = re.compile(r"\[resources\] cpu_s=([0-9.]+) peak_rss_mb=([0-9.]+)")


def peak_rss_kb() -> int:
    try:
        with open("/proc/self/status") as f:
            for line in f:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1])
    except (OSError, ValueError, IndexError):
        pass
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss


def usage() -> dict[str, float]:
    """{"cpu_s": user + system CPU seconds, "peak_rss_mb": the high-water mark} of this process."""
    ru = resource.getrusage(resource.RUSAGE_SELF)
    return {
        "cpu_s": round(ru.ru_utime + ru.ru_stime, 3),
        "peak_rss_mb": round(peak_rss_kb() / 1024, 1),
    }


def seconds_since_start() -> float | None:
    """Wall seconds since this process started (Linux ``/proc``), None if unknown."""
    try:
        with open("/proc/self/stat") as f:
            start_ticks = int(f.read().rsplit(")", 1)[1].split()[19])  # field 22: starttime
        with open("/proc/uptime") as f:
            uptime = float(f.read().split()[0])
        return max(0.0, uptime - start_ticks / os.sysconf("SC_CLK_TCK"))
    except (OSError, ValueError, IndexError):
        return None


def report_line() -> str:
    u = usage()
    return f"{TAG} cpu_s={u['cpu_s']:.3f} peak_rss_mb={u['peak_rss_mb']:.1f}"


def parse(text: str) -> dict[str, float] | None:
    """The last report in a node's log, or None (a process killed before it could report)."""
    found = _LINE.findall(text)
    if not found:
        return None
    cpu, rss = found[-1]
    return {"cpu_s": float(cpu), "peak_rss_mb": float(rss)}
