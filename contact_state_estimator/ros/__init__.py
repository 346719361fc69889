"""Everything that imports rclpy or ROS messages: the node and its message conversions."""
