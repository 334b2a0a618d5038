"""ROS-free algorithms of cpt_sim (numpy only; never imports rclpy)."""
