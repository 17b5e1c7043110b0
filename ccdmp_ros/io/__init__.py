"""
Files.

The model file, pose CSV files, rosbag2 bags (with `rosbags`, no rclpy), the sources that name them, and the jobs behind
`ccdmp learn` and `ccdmp rollout`.
"""
