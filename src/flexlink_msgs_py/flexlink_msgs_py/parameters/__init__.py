"""A node's parameters as one table (pure), and that table declared and validated on an rclpy node."""
