"""Thin rclpy wrappers around cpt_bringup.core."""
