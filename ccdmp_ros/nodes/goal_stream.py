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
The ``ccdmp`` node's outputs at the control rate: the bounded goal, its twist and the clock's phase.

:class:`GoalStream` takes each tick's goal and twist (world frame, already bounded by the run's
:class:`ccdmp_ros.core.limits.GoalLimiter`), expresses them in ``goal_frame``
(:class:`ccdmp_ros.core.poses.FrameChange`) and publishes them serialized from preallocated
buffers, with the phase. :class:`PathPlanner` publishes the planned path, computed in a thread of
its own so that the control loop never waits for a rollout.
"""

from __future__ import annotations

from concurrent.futures import ThreadPoolExecutor

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
import numpy as np
from std_msgs.msg import Float64MultiArray

from ccdmp_ros.core import poses
from ccdmp_ros.nodes.run_state import plan_run
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_PUB_QOS
from msg_adapters import (fill_float64_multi_array, Float64ArrayEncoder, poses_to_path, PoseStampedEncoder,
                          TwistStampedEncoder)

__all__ = ["GoalStream", "PathPlanner", "TWIST_TOPIC", "PHASE_TOPIC", "PATH_TOPIC", "PHASE_LABEL"]

TWIST_TOPIC = "~/follower_twist"
PHASE_TOPIC = "~/phase"  # private: /ccdmp/phase, /left/ccdmp/phase under a namespace
PATH_TOPIC = "~/planned_path"
PHASE_LABEL = "leader_phase,follower_phase,seconds_since_start,partner_phase,partner_rate_hz"


class GoalStream:
    """
    Publishes the goal, its twist and the phase, in ``frame_id`` (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
    goal_topic : str
    frame_id : str
        The goals' frame (``goal_frame``).

    Attributes
    ----------
    frame_pose : ndarray (7,) or None
        The pose of ``frame_id`` in the world frame (None: it is the world frame).

    """

    def __init__(self, node, goal_topic: str, frame_id: str):
        self._frame = poses.FrameChange()
        self.frame_pose = None
        self._goal = np.zeros(7)
        self._twist = np.zeros(6)
        self._goal_pub = node.create_publisher(PoseStamped, goal_topic, STREAM_PUB_QOS)
        self._twist_pub = node.create_publisher(TwistStamped, TWIST_TOPIC, STREAM_PUB_QOS)
        self._phase_pub = node.create_publisher(Float64MultiArray, PHASE_TOPIC, STREAM_PUB_QOS)
        phase = Float64MultiArray()
        fill_float64_multi_array(phase, [0.0] * 5, label=PHASE_LABEL)
        self._phase_enc = Float64ArrayEncoder(phase)
        self.set_frame_id(frame_id)

    def set_frame_id(self, frame_id: str) -> None:
        """Publish in ``frame_id`` from now on."""
        self.frame_id = frame_id
        self._goal_enc = PoseStampedEncoder(frame_id)
        self._twist_enc = TwistStampedEncoder(frame_id)

    def set_frame_pose(self, pose) -> None:
        """Set the pose (7,) of the goals' frame in the world frame (None: the world frame itself)."""
        self.frame_pose = None if pose is None else np.array(pose, dtype=float)
        self._frame.set_frame(self.frame_pose)

    def subscription_count(self) -> int:
        """Readers of the goal topic."""
        return self._goal_pub.get_subscription_count()

    def to_world(self, pose) -> np.ndarray:
        """Return a pose (7,) given in the goals' frame in the world frame (a robot's pose in its base frame)."""
        p = np.asarray(pose, dtype=float)
        return p.copy() if self.frame_pose is None else poses.compose(self.frame_pose, p)

    def publish(self, goal, twist, phase, now_ns: int) -> None:
        """Express one tick's goal and twist (world frame) in the goals' frame and publish them, with the phase."""
        self._goal_pub.publish(self._goal_enc.encode_ns(self._frame.pose(goal, self._goal), now_ns))
        self._twist_pub.publish(self._twist_enc.encode_ns(self._frame.twist(twist, self._twist), now_ns))
        self._phase_pub.publish(self._phase_enc.encode(phase))


class PathPlanner:
    """
    Publishes ``~/planned_path`` (nav_msgs/Path, latched) from a thread of its own.

    Parameters
    ----------
    node : rclpy.node.Node
    logger : rclpy logger

    Attributes
    ----------
    published : int
        Paths published so far.

    """

    def __init__(self, node, logger):
        self._pub = node.create_publisher(Path, PATH_TOPIC, LATCHED_QOS)
        self._log = logger
        self._pool = ThreadPoolExecutor(max_workers=1, thread_name_prefix="ccdmp-planner")
        self.published = 0

    def submit(self, model, stamp_s: float, frame_id: str, frame_pose, **run) -> None:
        """
        Plan a run of ``model`` (the planner's own copy) starting at ``stamp_s`` and publish it.

        ``run``: ``follower_start``, ``leader_pose``, ``ratio``, ``amplitude`` as for
        :func:`ccdmp_ros.nodes.run_state.plan_run`; the path is expressed in ``frame_id`` whose pose
        in the world frame is ``frame_pose`` (None: the world frame).
        """
        self._pool.submit(self._plan, model, stamp_s, frame_id, frame_pose, run)

    def _plan(self, model, stamp_s, frame_id, frame_pose, run) -> None:
        try:
            t, follower = plan_run(model, **run)
            if frame_pose is not None:
                follower = poses.to_frame(frame_pose, follower)
            self._pub.publish(poses_to_path(follower, stamp_s, frame_id, dt=float(t[1] - t[0])))
            self.published += 1
        except Exception as exc:  # noqa: B902 - a failed plan must not end the planner thread
            self._log.warning(f"no planned path: {type(exc).__name__}: {exc}")

    def close(self) -> None:
        """Wait for the plan being computed (if any), drop queued ones."""
        self._pool.shutdown(wait=True, cancel_futures=True)
