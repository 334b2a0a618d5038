"""One mission of cpt: the scenario schema and its files, the layer registry, the params builders and
the in-process runner; ROS-free, below both the command line and the graph launcher."""

__version__ = "0.1.0"
