"""Start, follow and stop one flight of the node graph."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import subprocess
import tempfile
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from msgs_schema.contract import DEFAULT_NAMESPACE

from ..config import RunConfig, config_record
from ..graph import resources
from ..graph.parameters import EXECUTORS, from_run_config, params_yaml
from .domains import DomainLease
from .executables import ament_prefix_path, command

START_ORDER = ("recorder", "controller", "gait_scheduler", "reference_generator", "sim_node")
STOP_ORDER = ("sim_node", "gait_scheduler", "reference_generator", "controller", "recorder")
EXIT_INTERRUPTED = 130


class FlightError(RuntimeError):
    pass


@dataclass
class FlightResult:
    """Outcome of ``fly``. ``status``: ok | failed | interrupted (then ``evaluation`` may still
    hold what the bag kept); ``exit_codes``: per node; ``message``: one line for the user."""

    status: str
    bag: str
    domain_id: int
    exit_codes: dict[str, int | None]
    steps: int
    sim_time_s: float
    wall_time_s: float
    rtf: float | None
    message: str = ""
    evaluation: dict[str, Any] = field(default_factory=dict)
    logs: str = ""
    # Per node: {"cpu_s", "peak_rss_mb"} as the process reported at exit (None: it could not).
    processes: dict[str, dict[str, float] | None] = field(default_factory=dict)
    compile_time_s: float = 0.0  # compiling the core's kernels before the nodes started

    def summary(self) -> dict[str, Any]:
        ev = self.evaluation
        return {
            "status": self.status,
            "sup_error_m": ev.get("sup_error_m"),
            "rms_error_m": ev.get("rms_error_m"),
            "steps": ev.get("steps", 0),
            "sim_time_s": self.sim_time_s,
            "wall_time_s": self.wall_time_s,
            "rtf": self.rtf,
            "bag": self.bag,
            "domain_id": self.domain_id,
            "exit_codes": self.exit_codes,
            "message": self.message,
            "processes": self.processes,
            "compile_time_s": self.compile_time_s,
            "evaluation": ev,
        }


def child_env(domain_id: int) -> dict[str, str]:
    env = dict(os.environ)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    env["AMENT_PREFIX_PATH"] = ament_prefix_path()
    env["PYTHONUNBUFFERED"] = "1"
    return env


def _stop(proc: subprocess.Popen, grace: float = 5.0) -> int | None:
    """SIGINT, then SIGTERM, then SIGKILL, each with a timeout; returns the exit code."""
    for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
        if proc.poll() is not None:
            break
        try:
            proc.send_signal(sig)
        except ProcessLookupError:
            break
        try:
            proc.wait(timeout=wait)
        except subprocess.TimeoutExpired:
            continue
    return proc.poll()


def _describe(code: int | None) -> str:
    if code is None:
        return "still running"
    if code < 0:
        return f"killed by {signal.Signals(-code).name}"
    return f"exit status {code}"


def fly(
    cfg: RunConfig,
    bag: str | Path,
    namespace: str = DEFAULT_NAMESPACE,
    domain_id: int | None = None,
    progress: Callable[[float, float], None] | None = None,
    overwrite: bool = False,
    evaluate_bag: bool = True,
    on_started: Callable[[dict[str, subprocess.Popen]], None] | None = None,
    watchdog_s: float = 10.0,
    lookahead: bool = True,
    executor: str | None = None,
) -> FlightResult:
    """Fly ``cfg`` through the ROS 2 graph and record it to ``bag`` (a rosbag2 directory).

    ``lookahead``: pipeline the time-only nodes and batch them and the recorder off the critical
    path (``from_run_config``); ``executor``: the nodes' executor (``EXECUTORS``; default: the
    environment's ``TILTROTOR_EXECUTOR`` or direct). Neither changes the numbers.
    Raises FlightError for problems before any node starts (bag exists, no free domain)."""
    if executor is not None and executor not in EXECUTORS:
        raise FlightError(f"executor {executor!r}: must be one of {', '.join(EXECUTORS)}")
    from ..engine import warm_up

    # Compile the core's kernels once here (or load them from the cache): the nodes then load
    # them from the cache instead of compiling five at once while the plant's watchdog runs.
    compile_s = warm_up(cfg)
    bag = Path(bag).resolve()
    if bag.exists() and any(bag.iterdir()):
        if not overwrite:
            raise FlightError(
                f"{bag}: bag directory exists and is not empty (use another --bag or --overwrite)"
            )
        shutil.rmtree(bag)
    logdir = Path(tempfile.mkdtemp(prefix="tiltrotor-fly-"))
    node_params = from_run_config(
        cfg, bag=str(bag), peers=["gait_scheduler", "reference_generator", "controller", "recorder"],
        lookahead=lookahead,
    )  # fmt: skip
    node_params["recorder"]["run_config"] = json.dumps(config_record(cfg, engine="ros"))
    node_params["sim_node"]["watchdog_timeout_s"] = float(watchdog_s)
    params_file = logdir / "params.yaml"
    params_file.write_text(params_yaml(node_params, namespace))
    procs: dict[str, subprocess.Popen] = {}
    logs: dict[str, Any] = {}
    interrupted = {"flag": False}
    sim = {"t": 0.0, "started": None, "ended": None}
    total = cfg.steps * cfg.dt_ns / 1e9

    def on_signal(signum, frame):
        interrupted["flag"] = True

    old_int = (
        signal.signal(signal.SIGINT, on_signal)
        if threading.current_thread() is threading.main_thread()
        else None
    )
    old_term = signal.signal(signal.SIGTERM, on_signal) if old_int is not None else None
    failure = ""
    with DomainLease(domain_id) as lease:
        env = child_env(lease.id)
        if executor is not None:
            env["TILTROTOR_EXECUTOR"] = executor
        try:
            for name in START_ORDER:
                argv = [
                    *command(name),
                    "--ros-args",
                    "-r",
                    f"__ns:={namespace}",
                    "--params-file",
                    str(params_file),
                ]
                logs[name] = open(logdir / f"{name}.log", "wb")  # noqa: SIM115
                procs[name] = subprocess.Popen(
                    argv, env=env, stdin=subprocess.DEVNULL,
                    stdout=subprocess.PIPE if name == "sim_node" else logs[name], stderr=logs[name],
                    start_new_session=True,
                )  # fmt: skip
            if on_started:
                on_started(procs)
            reader = threading.Thread(
                target=_follow,
                args=(procs["sim_node"], logs["sim_node"], sim, total, progress),
                daemon=True,
            )
            reader.start()
            # Follow: the plant ends the flight; any other node ending first is a failure.
            while True:
                if interrupted["flag"]:
                    failure = "interrupted"
                    break
                code = procs["sim_node"].poll()
                if code is not None:
                    if code != 0:
                        failure = f"sim_node failed ({_describe(code)}): {_last_error(logdir / 'sim_node.log')}"
                    break
                # The recorder may finish by itself (exit 0) once it holds every step.
                dead = [n for n, p in procs.items() if n != "sim_node" and p.poll() is not None
                        and not (n == "recorder" and p.returncode == 0)]  # fmt: skip
                if dead:
                    n = dead[0]
                    failure = f"{n} died ({_describe(procs[n].returncode)}): {_last_error(logdir / f'{n}.log')}"
                    break
                time.sleep(0.05)
            reader.join(timeout=2.0)
            sim["ended"] = sim["ended"] or time.monotonic()
            if not failure:
                # The recorder finishes by itself once it holds every step; wait while it writes.
                _wait_while_writing(procs["recorder"], bag)
        finally:
            codes: dict[str, int | None] = {}
            for name in STOP_ORDER:
                if name in procs:
                    codes[name] = _stop(procs[name])
            for f in logs.values():
                f.close()
            if old_int is not None:
                signal.signal(signal.SIGINT, old_int)
                signal.signal(signal.SIGTERM, old_term)
        domain = lease.id
    if not failure:
        bad = {n: c for n, c in codes.items() if c != 0}
        if bad:
            failure = "; ".join(
                f"{n} {_describe(c)}: {_last_error(logdir / f'{n}.log')}" for n, c in bad.items()
            )
    wall = (sim["ended"] - sim["started"]) if sim["started"] else 0.0
    status = "interrupted" if failure == "interrupted" else ("failed" if failure else "ok")
    result = FlightResult(
        status=status, bag=str(bag), domain_id=domain, exit_codes=codes, steps=0,
        sim_time_s=sim["t"], wall_time_s=wall, rtf=(sim["t"] / wall) if wall > 0 else None,
        message=failure, logs=str(logdir),
        processes={n: _resources(logdir / f"{n}.log") for n in procs}, compile_time_s=compile_s,
    )  # fmt: skip
    if bag.is_dir() and list(bag.glob("*.mcap")):
        from ..bag.repair import needs_recovery, recover

        if needs_recovery(bag):  # the recorder died: keep what it wrote, readable by any tool
            try:
                recover(bag)
                result.message = (
                    result.message + "; " if result.message else ""
                ) + "bag recovered up to the failure"
            except Exception as exc:
                result.message += f"; bag recovery failed: {exc}"
    if bag.is_dir():
        shutil.copy(params_file, bag / "run_params.yaml")
    if evaluate_bag and bag.is_dir() and list(bag.glob("*.mcap")):
        from ..bag.evaluate import evaluate
        from ..bag.reader import BagError, read_flight

        try:
            flight = read_flight(bag)
            result.evaluation = evaluate(flight, cfg.sup_start_s)
            result.steps = result.evaluation["steps"]
            short = {t: n for t, n in flight.counts.items() if n != cfg.steps}
            if result.status == "ok" and (short or result.steps != cfg.steps):  # never silent
                result.status = "failed"
                result.message = f"the bag is incomplete ({cfg.steps} steps flown): " + (
                    ", ".join(f"{t} {n}" for t, n in sorted(short.items()))
                    or f"{result.steps} steps of odom"
                )
        except BagError as exc:
            result.message = (result.message + "; " if result.message else "") + str(exc)
            if status == "ok":
                result.status = "failed"
    return result


def _follow(proc: subprocess.Popen, log, sim: dict, total: float, progress) -> None:
    """Read the plant's stdout: progress lines update the simulated time; the rest goes to its log."""
    assert proc.stdout is not None
    for raw in proc.stdout:
        line = raw.decode(errors="replace")
        if line.startswith("progress "):
            if sim["started"] is None:
                sim["started"] = time.monotonic()
            try:
                sim["t"] = float(line.split()[1])
            except (IndexError, ValueError):
                continue
            if progress:
                progress(sim["t"], total)
            if sim["t"] >= total - 1e-9:
                sim["ended"] = time.monotonic()
        elif line.startswith("started"):
            sim["started"] = time.monotonic()
        else:
            log.write(raw)
            log.flush()


RECORDER_STALL_S = 15.0  # the recorder is given up on after this long without writing


def _wait_while_writing(recorder: subprocess.Popen, bag: Path) -> None:
    """Wait for the recorder to finish by itself, as long as its bag keeps growing."""
    last, since = -1, time.monotonic()
    while recorder.poll() is None and time.monotonic() - since < RECORDER_STALL_S:
        size = sum(f.stat().st_size for f in bag.glob("*.mcap")) if bag.is_dir() else 0
        if size != last:
            last, since = size, time.monotonic()
        with contextlib.suppress(subprocess.TimeoutExpired):
            recorder.wait(timeout=0.5)


def _resources(log: Path) -> dict[str, float] | None:
    try:
        return resources.parse(log.read_text(errors="replace"))
    except OSError:
        return None


def _last_error(log: Path) -> str:
    """The last error line a node logged (for the one-line failure message)."""
    try:
        lines = log.read_text(errors="replace").strip().splitlines()
    except OSError:
        return "no log"
    lines = [ln for ln in lines if not ln.startswith(resources.TAG)]
    for line in reversed(lines):
        if "ERROR" in line or "Error" in line or "error:" in line:
            return line.strip()[-300:]
    return lines[-1].strip()[-300:] if lines else "no output"
