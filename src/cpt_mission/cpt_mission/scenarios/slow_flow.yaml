# Robustness variant: the paper scenario with half the mean flow (1 m/s): a slower, more
# meandering plume relative to its advection (the meander amplitude is unchanged).
flow: {mean: [1.0, 0.0]}   # chosen: 1 m/s mean flow instead of the paper's 2 m/s
