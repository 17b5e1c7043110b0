"""
Files: the model file, pose CSV files, rosbag2 bags, the sources that name them, the jobs.

Bags are read and written with `rosbags`, no rclpy; the jobs are those behind `ccdmp learn` and
`ccdmp rollout`.
"""
