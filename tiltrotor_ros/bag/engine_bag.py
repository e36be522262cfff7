"""``tiltrotor sim --bag``: the in-process engine writes the same bag as the node graph."""

from __future__ import annotations

import json
from pathlib import Path

from msgs_schema import contract as C

from ..config import RunConfig, config_record
from ..core.timebase import stamp_of_step
from ..engine.run import RunResult, simulate
from ..graph.messages import step_messages
from .writer import BagWriter


def simulate_to_bag(cfg: RunConfig, bag: str | Path, overwrite: bool = False,
                    namespace: str = C.DEFAULT_NAMESPACE, backend: str = "auto") -> RunResult:  # fmt: skip
    """Fly ``cfg`` in-process and record every contract topic to ``bag``."""
    record = config_record(cfg, engine="inprocess")
    writer = BagWriter.create(
        bag,
        namespace=namespace,
        overwrite=overwrite,
        run_metadata={"run_config": json.dumps(record)},
    )
    try:
        result = simulate(cfg, backend=backend)
        write_history(writer, result, namespace)
        return result
    finally:
        writer.close()


def write_history(
    writer: BagWriter, result: RunResult, namespace: str = C.DEFAULT_NAMESPACE
) -> None:
    """Every step's contract messages, from the run's histories, in the graph's order."""
    h = result.history
    topics = {t.name: C.resolve(t.name, namespace) for t in C.TOPICS}
    for i in range(result.steps):
        stamp = stamp_of_step(i, result.config.dt_ns)
        for name, data in step_messages(stamp, h.obs[i], h.tilt[i], h.tilt_rate[i], h.reference[i],
                                        h.control[i], h.applied[i]):  # fmt: skip
            writer.write(topics[name], stamp, data)
