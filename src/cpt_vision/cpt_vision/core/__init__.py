"""ROS-free algorithms of cpt_vision (numpy only; never imports rclpy)."""
