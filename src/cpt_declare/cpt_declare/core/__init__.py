"""ROS-free algorithms of cpt_declare (numpy only; never imports rclpy)."""
