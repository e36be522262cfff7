"""The configuration of a run, shared by the engine, the node graph, the bags and the CLI."""

from .run import MAX_STEPS, RunConfig, config_record, run_config_from_dict

__all__ = ["MAX_STEPS", "RunConfig", "config_record", "run_config_from_dict"]
