"""Thin rclpy wrappers around cpt_vision.core."""
