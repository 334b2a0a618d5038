"""cpt_viz: what an operator sees of a mission (TF, markers, the simulated plume); read-only."""
