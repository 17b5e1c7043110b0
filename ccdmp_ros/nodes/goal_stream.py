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

:class:`GoalStream` takes the CCDMP's pose and twist (world frame) each tick, bounds the goal's
motion (:class:`ccdmp_ros.core.limits.GoalLimiter`), expresses goal and twist in ``goal_frame``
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
from ccdmp_ros.core.limits import GoalLimiter
from ccdmp_ros.nodes.run_state import plan_run
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_PUB_QOS
from msg_adapters import (fill_float64_multi_array, Float64ArrayEncoder, poses_to_path, PoseStampedEncoder,
                          TwistStampedEncoder)

__all__ = ["GoalStream", "PathPlanner", "TWIST_TOPIC", "PHASE_TOPIC", "PATH_TOPIC", "PHASE_LABEL"]

TWIST_TOPIC = "~/follower_twist"
PHASE_TOPIC = "~/phase"  # private: /ccdmp/phase, /left/ccdmp/phase under a namespace
PATH_TOPIC = "~/planned_path"
#: Longest tick the goal limits allow for (s).
MAX_TICK_S = 0.1
PHASE_LABEL = "leader_phase,follower_phase,seconds_since_start,partner_phase,partner_rate_hz"


class GoalStream:
    """
    Publishes the limited goal, its twist and the phase, in ``frame_id`` (see the module docstring).

    Parameters
    ----------
    node : rclpy.node.Node
    goal_topic : str
    frame_id : str
        The goals' frame (``goal_frame``).
    limits : tuple of float
        ``(max_linear_speed, max_angular_speed, max_linear_acceleration)``, 0: no limit.

    Attributes
    ----------
    limiter : GoalLimiter
    frame_pose : ndarray (7,) or None
        The pose of ``frame_id`` in the world frame (None: it is the world frame).

    """

    def __init__(self, node, goal_topic: str, frame_id: str, limits):
        self.limiter = GoalLimiter(*limits)
        self._frame = poses.FrameChange()
        self.frame_pose = None
        self._goal = np.zeros(7)
        self._twist = np.zeros(6)
        self._last_ns = None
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

    def hold(self) -> None:
        """Say the stream stopped (pause, stop, new run): the goal moves on from rest where it is."""
        self.limiter.hold()
        self._last_ns = None

    def restart(self) -> None:
        """Forget the last goal: the next pose is the robot's own (a run from the follower's state)."""
        self.limiter.clear()
        self._last_ns = None

    def publish(self, pose, twist, phase, now_ns: int, period_s: float) -> None:
        """
        Bound, express and publish one tick's goal, twist and phase.

        ``pose`` and ``twist`` are the CCDMP's (world frame); the tick's length for the limits is
        the time since the last goal (the target moved over all of it: a late tick is no faster),
        at most :data:`MAX_TICK_S` (after a longer stall the goal moves as if that long had passed;
        after a pause or a stop, :meth:`hold`, it moves on from rest).
        """
        last = self._last_ns
        dt = period_s if last is None else min((now_ns - last) * 1e-9, max(2.0 * period_s, MAX_TICK_S))
        self._last_ns = now_ns
        goal, goal_twist = self.limiter.step(pose, twist, dt)
        self._goal_pub.publish(self._goal_enc.encode_ns(self._frame.pose(goal, self._goal), now_ns))
        self._twist_pub.publish(self._twist_enc.encode_ns(self._frame.twist(goal_twist, self._twist), now_ns))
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
