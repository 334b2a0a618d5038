"""cpt command line, graph launcher, in-process mission runner, Monte Carlo, bag record/replay, scenarios."""

__version__ = "0.1.0"
