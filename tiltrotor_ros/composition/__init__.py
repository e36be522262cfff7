"""Composition: several of the graph's nodes in one process (a component container, without
launch)."""
