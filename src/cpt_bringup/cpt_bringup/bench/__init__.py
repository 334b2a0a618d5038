"""Benchmarks of `cpt bench` that run the ROS graph (they need the launcher, so they live beside it).

The same contract as ``cpt_experiments.bench``: ``KEYS`` and ``run(quick: bool) -> dict``.
"""
