"""Thin rclpy wrappers around cpt_sim.core."""
