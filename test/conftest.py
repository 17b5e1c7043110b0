"""Shared pytest set-up: every in-process ROS test can use the ``ros_domain`` fixture."""

import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))

from ros_env import ros_domain  # noqa: E402,F401  (fixture made available suite-wide)
