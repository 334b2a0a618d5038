"""ROS-free algorithms of cpt_bringup (numpy only; never imports rclpy)."""
