# Copyright 2026 ccdmp_ros maintainers
#
# Licensed under the Apache License, Version 2.0 (the "License");
# you may not use this file except in compliance with the License.
# You may obtain a copy of the License at
#
#     http://www.apache.org/licenses/LICENSE-2.0
#
# Unless required by applicable law or agreed to in writing, software
# distributed under the License is distributed on an "AS IS" BASIS,
# WITHOUT WARRANTIES OR CONDITIONS OF ANY KIND, either express or implied.
# See the License for the specific language governing permissions and
# limitations under the License.

"""A simulated robot arm over DDS for the robot-in-the-loop tests: it follows the goals it hears, with a lag."""

import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from helpers.nodes import PoseStreamer
from msg_adapters import pose_stamped_to_array

#: s: the arm's first-order time constant.
LAG_S = 0.08
ALL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)


class SimArm:
    """A robot hand following the goals it hears with a first-order lag, publishing its pose; ``held`` stops it."""

    def __init__(self, h, start, goal_topic="/ccdmp/follower_goal"):
        self.goals = h.log(goal_topic, PoseStamped, lambda m: (pose_stamped_to_array(m)[1].copy(),), qos=ALL_QOS)
        self.pose = np.array(start, dtype=float)
        self.streamer = PoseStreamer(h.node, "/robot/pose", self.pose)
        self.held = False
        self.trace = []  # (time, arm pose)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self):
        self.streamer.start()
        self._thread.start()

    def stop(self):
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join()
        self.streamer.stop()

    def _run(self):
        dt = 0.005
        while not self._stop.is_set():
            last = self.goals.last()
            if last is not None and not self.held:
                goal = last[1]
                self.pose[:3] += (goal[:3] - self.pose[:3]) * (dt / LAG_S)
                self.pose[3:] = goal[3:]
            self.streamer.pose = self.pose.copy()
            self.trace.append((time.monotonic(), self.pose.copy()))
            time.sleep(dt)


def arm_at(arm, t):
    """Return the arm's pose at monotonic time ``t`` (its trace)."""
    times = np.array([r[0] for r in arm.trace])
    return arm.trace[max(0, int(np.searchsorted(times, t)) - 1)][1]
