"""Bags: rosbag2-layout MCAP writing (recorder node and in-process engine) and reading (eval)."""
