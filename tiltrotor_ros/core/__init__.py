"""ROS-free numerical core. Nothing under this package may import rclpy or any ROS module."""
