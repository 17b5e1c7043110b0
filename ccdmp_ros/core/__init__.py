"""
The numerical core: the equations of the paper, learning and decomposition.

numpy and scipy only; never rclpy, never file formats.
"""
