"""Thin rclpy wrappers around cpt_behaviors.core."""
