"""Thin rclpy wrappers around cpt_declare.core."""
