"""Thin rclpy wrappers around cpt_peers.core (each a ``ReportingLayerNode``)."""
