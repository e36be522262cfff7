"""rclpy nodes: thin wrappers that wire the contract's topics to the core's functions."""
