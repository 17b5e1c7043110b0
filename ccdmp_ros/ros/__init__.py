"""The ROS 2 plumbing shared by the nodes, the command line, the demo and the tests (rclpy)."""
