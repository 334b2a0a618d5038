"""Subsumption behaviors of cpt: Find-Plume, Maintain-Plume (Track-In/Track-Out), Reacquire-Plume, Construct-Plume-Map, Avoid-Obstacle, arbiter."""

__version__ = "0.1.0"
