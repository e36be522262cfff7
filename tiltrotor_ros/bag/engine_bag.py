"""``tiltrotor sim --bag``: the in-process engine writes the same bag as the node graph."""

from __future__ import annotations

import json
from pathlib import Path

from msgs_schema import contract as C

from ..engine.config import RunConfig, config_record
from ..engine.run import RunResult, simulate
from ..nodes.convert import step_messages
from .writer import BagWriter


def simulate_to_bag(cfg: RunConfig, bag: str | Path, overwrite: bool = False,
                    namespace: str = C.DEFAULT_NAMESPACE) -> RunResult:  # fmt: skip
    """Fly ``cfg`` in-process and record every contract topic to ``bag``."""
    record = config_record(cfg, engine="inprocess")
    writer = BagWriter.create(
        bag,
        namespace=namespace,
        overwrite=overwrite,
        run_metadata={"run_config": json.dumps(record)},
    )
    dt = cfg.dt_ns / 1e9
    topics = {t.name: C.resolve(t.name, namespace) for t in C.TOPICS}

    def sink(stamp, obs, alpha, alpha_dot, ref, out):
        for name, data in step_messages(stamp, obs, alpha, alpha_dot, ref, out, dt):
            writer.write(topics[name], stamp, data)

    try:
        return simulate(cfg, sink=sink)
    finally:
        writer.close()
