"""Thin rclpy wrappers: relay, recorder, Foxglove bridge and live view nodes of the graph."""
