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

"""
Node ``leader_tracker``: one tracked leader pose from prioritised partner pose topics.

The partner (a human hand seen by motion capture, another robot, ...) may be observed by
several sources. This node subscribes to all of them and, at a fixed rate, republishes the
newest accepted pose of the first *fresh* source in priority order on one topic, which
``ccdmp_node`` follows.

Parameters
----------
partner_topics : string array, default ``["/partner/pose"]``
    geometry_msgs/msg/PoseStamped topics in priority order (read-only).
output_topic : string, default ``/ccdmp/leader_pose``
    Where the tracked pose is published (read-only).
world_frame : string, default ``world``
    The only frame_id accepted on input, and the frame_id of the output.
rate_hz : double, default 100.0
    Output rate, in (0, 10000]; may be changed at run time.
stale_timeout_s : double, default 0.5
    A source is fresh while its last accepted message arrived at most this long ago.

Behaviour
---------
* Input messages are dropped, with a throttled warning, when they contain NaN or Inf, have a
  zero quaternion, a frame_id other than ``world_frame``, or a header stamp older than the
  last accepted one of the same topic (equal stamps are accepted).
* Freshness is judged by arrival time in the node's ROS clock, so it follows ``/clock`` under
  ``use_sim_time`` and needs no clock synchronisation between the partner and this node.
* The output carries the tracked sample's own header stamp (the time the pose was measured):
  republishing does not make an old measurement look new.
* While every source is stale nothing is published. Switching source is logged.
* A backward jump of the ROS clock (a bag replayed with ``--clock`` restarting) forgets all
  samples, so the replay is tracked again instead of being dropped as "older".

"""

from __future__ import annotations

from functools import partial
import sys

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.clock import JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from ccdmp_ros.ros.control_loop import ControlLoop
from ccdmp_ros.ros.executor import node_main
from ccdmp_ros.ros.parameters import (check_non_empty, check_positive, check_topic, check_topic_list,
                                      DescribedParameters, ParamSpec)
from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS
from ccdmp_ros.ros.throttle import Throttle
from msg_adapters import accept_pose_stamped, PoseStampedEncoder

NODE_NAME = "leader_tracker"

PARAMS = (
    ParamSpec("partner_topics", ["/partner/pose"],
              "Partner PoseStamped topics in priority order; the first fresh one is used.",
              check_topic_list, read_only=True,
              constraints="non-empty list of distinct topic names"),
    ParamSpec("output_topic", "ccdmp/leader_pose", "Topic of the tracked leader pose.",
              check_topic(), read_only=True, constraints="topic name"),
    ParamSpec("world_frame", "world",
              "Frame id required on input and written on output.", check_non_empty,
              constraints="non-empty frame id"),
    ParamSpec("rate_hz", 100.0, "Output rate in Hz.", check_positive(10000.0),
              constraints="0 < rate_hz <= 10000"),
    ParamSpec("stale_timeout_s", 0.5,
              "A source is stale when its last accepted message arrived longer ago (s).",
              check_positive(), constraints="> 0"),
)


class _Source:
    """State of one partner topic."""

    __slots__ = ("topic", "pose", "scratch", "stamp", "stamp_ns", "arrival_ns", "accepted")

    def __init__(self, topic: str):
        self.topic = topic
        self.pose = np.zeros(7)
        self.scratch = np.zeros(7)
        self.stamp: float | None = None
        self.stamp_ns: int | None = None
        self.arrival_ns: int | None = None
        self.accepted = 0

    def forget(self) -> None:
        self.stamp = None
        self.stamp_ns = None
        self.arrival_ns = None


class LeaderTracker(Node):
    """
    The ``leader_tracker`` node (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``, ``context``).

    Attributes
    ----------
    dropped : dict[str, int]
        Number of dropped input messages by reason (``non_finite``, ``zero_quaternion``,
        ``frame``, ``old_stamp``).
    active_topic : str or None
        The source currently published, None while all are stale.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._throttle = Throttle(self.get_logger())
        self.params = DescribedParameters(self, PARAMS, on_change=self._on_params)
        self.dropped = {"non_finite": 0, "zero_quaternion": 0, "frame": 0, "old_stamp": 0,
                        "malformed": 0}
        self.active_topic: str | None = None
        self._active: _Source | None = None
        self._sources = [_Source(t) for t in self.params["partner_topics"]]
        self._subs = [
            # raw CDR in and out (msg_adapters.cdr): message objects cost more than the work
            self.create_subscription(PoseStamped, s.topic, partial(self._on_pose, s),
                                     STREAM_SUB_QOS, raw=True)
            for s in self._sources
        ]
        self._pub = self.create_publisher(PoseStamped, self.params["output_topic"],
                                          STREAM_PUB_QOS)
        self._stale_ns = int(self.params["stale_timeout_s"] * 1e9)
        self._frame = self.params["world_frame"]
        self._frame_bytes = self._frame.encode()
        self._encoder = PoseStampedEncoder(self._frame)
        self._loop = ControlLoop(self, self.params["rate_hz"], self._tick)
        self.control_loops = (self._loop,)
        self._jump = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True),
            post_callback=self._on_jump)
        self.get_logger().info(
            f"tracking {', '.join(s.topic for s in self._sources)} -> "
            f"{self.params['output_topic']} at {self.params['rate_hz']:g} Hz")

    # ------------------------------------------------------------------ callbacks
    def _on_params(self, changed) -> None:
        if "rate_hz" in changed:
            self._loop.set_rate(changed["rate_hz"])
        if "stale_timeout_s" in changed:
            self._stale_ns = int(changed["stale_timeout_s"] * 1e9)
        if "world_frame" in changed:
            self._frame = changed["world_frame"]
            self._frame_bytes = self._frame.encode()
            self._encoder = PoseStampedEncoder(self._frame)

    def _on_jump(self, info) -> None:
        for s in self._sources:
            s.forget()
        self.get_logger().info("ROS clock jumped back or changed: forgetting partner samples")

    def _drop(self, source: _Source, kind: str, why: str) -> None:
        self.dropped[kind] += 1
        self._throttle.warn(f"{source.topic}:{kind}", f"dropped a pose on {source.topic}: {why}")

    def _on_pose(self, source: _Source, raw: bytes) -> None:
        stamp_ns, kind, reason = accept_pose_stamped(raw, source.scratch, self._frame_bytes)
        if kind is not None:
            self._drop(source, kind, reason)
            return
        pose = source.scratch
        stamp = stamp_ns * 1e-9
        if source.stamp_ns is not None and stamp_ns < source.stamp_ns:
            self._drop(source, "old_stamp",
                       f"stamp {stamp:.6f} s is older than the last accepted "
                       f"{source.stamp:.6f} s")
            return
        source.pose[:] = pose
        source.stamp = stamp
        source.stamp_ns = stamp_ns
        source.arrival_ns = self.get_clock().now().nanoseconds
        source.accepted += 1

    def _tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        chosen = None
        for s in self._sources:
            if s.arrival_ns is not None and now - s.arrival_ns <= self._stale_ns:
                chosen = s
                break
        if chosen is not self._active:
            self._active = chosen
            self.active_topic = None if chosen is None else chosen.topic
            if chosen is None:
                self.get_logger().warning("all partner topics are stale: not publishing")
            else:
                self.get_logger().info(f"tracking {chosen.topic}")
        if chosen is None:
            return
        self._pub.publish(self._encoder.encode_ns(chosen.pose, chosen.stamp_ns))


def main(args=None) -> None:
    """Run the ``leader_tracker`` node until SIGINT/SIGTERM (exit 2 on a bad parameter)."""
    sys.exit(node_main(LeaderTracker, args=args, name=NODE_NAME))


if __name__ == "__main__":
    main()
