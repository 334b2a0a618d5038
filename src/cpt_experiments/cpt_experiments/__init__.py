"""cpt's experiments: Monte Carlo, the strategy benchmark, sweeps (Dask), the results batches and
their plots, and the `cpt bench` benchmarks that need no ROS graph."""

__version__ = "0.1.0"
