"""Benchmarks of `cpt bench`.

Each module here defines ``KEYS`` (the JSON keys it reports, docs/benchmarks.md) and
``run(quick: bool) -> dict`` returning those keys plus any detail keys (prefixed with the
module name). Baselines are measured in the same process, so ratios are comparable.
"""
