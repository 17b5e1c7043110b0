"""Coordinate Change Dynamic Movement Primitives (Zhou, Do, Asfour).

The numerical core in this package never imports rclpy; the ROS nodes live in
:mod:`ccdmp_ros.nodes` and the message conversions in the separate package ``msg_adapters``.
"""
from ccdmp_ros.errors import CCDMPError

__all__ = ["CCDMPError"]
__version__ = "0.1.0"
