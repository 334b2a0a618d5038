"""ROS-free algorithms of cpt_behaviors (numpy only; never imports rclpy)."""
