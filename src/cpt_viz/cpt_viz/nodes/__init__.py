"""rclpy nodes of cpt_viz."""
