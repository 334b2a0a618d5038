"""cpt command line and graph launcher: the nodes of a mission as processes or one composed process, live view, recorder and relay nodes."""

__version__ = "0.1.0"
