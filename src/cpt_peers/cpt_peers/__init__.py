"""Peer plume-tracing strategies (surge-cast, surge-spiral, infotaxis, particle filter) as cpt layers."""

__version__ = "0.1.0"
