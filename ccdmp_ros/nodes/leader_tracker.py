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
    geometry_msgs/msg/PoseStamped topics in priority order (read-only). An absolute name (the
    default) stays the same in every namespace: one partner shared by several arms.
output_topic : string, default ``ccdmp/leader_pose``
    Where the tracked pose is published (read-only); relative, so ``/NS/ccdmp/leader_pose``
    under ``-r __ns:=/NS``. Remapping works (``-r ccdmp/leader_pose:=...``).
world_frame : string, default ``world``
    The frame of the output; input poses in it are taken as they are.
static_frames : string array, default empty
    Poses of other frames in ``world_frame``, one entry per frame: ``"FRAME x y z qx qy qz qw"``
    (metres; the quaternion in ROS order, normalised when read; for example
    ``"camera 0.5 0.0 1.2 0.0 0.0 0.7071068 0.7071068"``). A partner pose stamped in FRAME is
    transformed into ``world_frame``. An entry that is not a frame id and 7 numbers, a zero
    quaternion, NaN or a frame listed twice is refused with the reason (at start-up: exit status 2;
    at run time through the parameter service, and the running frames stay). May be changed at
    run time. Where ``tf2_ros`` imports (a full ROS 2 install), frames without a static pose are
    looked up with tf2; a static pose wins over tf2.
rate_hz : double, default 100.0
    Output rate, in [0.1, 10000]; may be changed at run time.
stale_timeout_s : double, default 0.5
    A source is fresh while its last accepted message arrived at most this long ago; in
    [0.001, 86400] (1 ms to a day).
max_future_stamp_s : double, default 1.0
    How far ahead of this node's ROS clock a header stamp may be (s, in [0, 86400]): a pose
    stamped later is dropped (``future_stamp``). It bounds the clock offset between the
    partner's computer and this one that is tolerated.

Behaviour
---------
* Input messages are dropped, counted by kind (:attr:`LeaderTracker.dropped`, ``/diagnostics``)
  and warned about (throttled, one line with the reason), when they contain NaN or Inf
  (``non_finite``), have a zero quaternion (``zero_quaternion``), a quaternion whose norm
  overflows or a coordinate beyond 1e7 m (``out_of_range``: a 1e200 is garbage, not a pose),
  are not a PoseStamped (``malformed``), or are stamped in a frame other than ``world_frame``
  whose pose is not known (not in ``static_frames``, not in tf2; ``frame``): the warning names
  the frame. A pose in a known frame is transformed into ``world_frame`` (``compose(frame_pose,
  pose)``) before anything else. A usable quaternion is normalised; its sign is kept.
* Stamps from the future: a message stamped more than ``max_future_stamp_s`` ahead of this
  node's ROS clock is dropped (``future_stamp``): a clock glitch on the tracking computer (one
  pose stamped 11 days ahead) neither reaches the output nor holds the later poses back. The
  rule is off while the ROS clock reads zero (``use_sim_time`` before the first ``/clock``).
* Ordering (per source): a message whose header stamp is older than the last accepted one is
  dropped as out of order (``old_stamp``; equal stamps are accepted), unless it starts a
  *fresh ordering*: the source had gone stale (its last accepted message arrived more than
  ``stale_timeout_s`` ago), or its stamp is more than ``stale_timeout_s`` older than the last
  accepted one (the stamps jumped back: a bag played again or looping). Then it is accepted
  and the ordering restarts from its stamp. So a replay is followed every time, while small
  backward steps (messages out of order) are still refused. The ordering is never anchored on
  a future stamp: a pose stamped ahead of the node's clock (within ``max_future_stamp_s``) is
  taken, but the next ones are ordered against the last stamp that was not ahead, so no
  accepted pose can hold the later ones back.
* Zero stamps (``sec = nanosec = 0``, a publisher that does not stamp): the pose is taken in
  arrival order (counted as ``unstamped``, warned about once per source and throttled); it
  neither passes nor moves the source's ordering, so a message out of order after it is still
  refused. The output then carries the zero stamp: the measurement time is not known.
* Freshness is judged by arrival time in the node's ROS clock, so it follows ``/clock`` under
  ``use_sim_time`` and needs no clock synchronisation between the partner and this node
  (stamps are only ordered, and may lead this node's clock by up to ``max_future_stamp_s``).
* The output carries the tracked sample's own header stamp (the time the pose was measured):
  republishing does not make an old measurement look new.
* While every source is stale nothing is published. Switching source is logged.
* ``/diagnostics`` (DiagnosticArray, 1 Hz, status ``<node>: partner tracking``): the active
  source, the accepted, dropped (by kind), unstamped and fresh-ordering counts; ``warn`` while no
  source is fresh or when poses were dropped since the last report.
* A backward jump of the ROS clock (a bag replayed with ``--clock`` restarting) forgets all
  samples, so the replay is tracked again instead of being dropped as "older".

"""

from __future__ import annotations

from functools import partial
import sys

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import compose
from ccdmp_ros.ros.control_loop import ControlLoop
from ccdmp_ros.ros.executor import node_main, ros_now_s
from ccdmp_ros.ros.frames import FrameLookup, parse_static_frame
from ccdmp_ros.ros.parameters import (check_non_empty, check_non_negative, check_positive, check_topic,
                                      check_topic_list, DescribedParameters, MAX_RATE_HZ, MAX_TIMEOUT_S, MIN_RATE_HZ,
                                      MIN_TIMEOUT_S, ParamSpec, RATE_CONSTRAINTS, StringListSpec,
                                      TIMEOUT_CONSTRAINTS)
from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS
from ccdmp_ros.ros.throttle import Throttle
from msg_adapters import accept_pose_stamped, decode_pose_stamped, diagnostic_array, pose_refusal, PoseStampedEncoder

NODE_NAME = "leader_tracker"
DIAGNOSTICS_TOPIC = "/diagnostics"  # absolute, as every ROS diagnostics publisher
#: Why input poses are dropped (:attr:`LeaderTracker.dropped`).
DROP_KINDS = ("non_finite", "zero_quaternion", "out_of_range", "frame", "old_stamp", "future_stamp", "malformed")


def static_frame_poses(entries) -> dict[str, np.ndarray]:
    """
    Read ``static_frames`` entries into ``{frame: pose (7,) in the world frame}``.

    Parameters
    ----------
    entries : list of str or None
        ``"FRAME x y z qx qy qz qw"`` each (None: no entries, as a parameter file's ``[]`` reads).

    Returns
    -------
    dict[str, ndarray (7,)]
        The poses, with unit quaternions.

    Raises
    ------
    CCDMPError
        Naming the bad entry (see :func:`ccdmp_ros.ros.frames.parse_static_frame`) or the frame
        listed twice.

    """
    poses: dict[str, np.ndarray] = {}
    for entry in entries or []:
        frame, pose = parse_static_frame(entry)
        if frame in poses:
            raise CCDMPError(f"static frame {frame!r} is listed twice")
        poses[frame] = pose
    return poses


def check_static_frames(v) -> str | None:
    """Check: a list of ``"FRAME x y z qx qy qz qw"`` strings, each frame once (empty or unset: none)."""
    if v is None:
        return None
    if not isinstance(v, (list, tuple)):
        return f"must be a list of 'FRAME x y z qx qy qz qw' strings, got {v!r}"
    try:
        static_frame_poses(v)
    except CCDMPError as exc:
        return f"has a bad entry: {exc}"
    return None


PARAMS = (
    ParamSpec("partner_topics", ["/partner/pose"],
              "Partner PoseStamped topics in priority order; the first fresh one is used.",
              check_topic_list, read_only=True,
              constraints="non-empty list of distinct topic names"),
    ParamSpec("output_topic", "ccdmp/leader_pose", "Topic of the tracked leader pose.",
              check_topic(), read_only=True, constraints="topic name"),
    ParamSpec("world_frame", "world",
              "Frame of the output; input poses in other frames are transformed into it.", check_non_empty,
              constraints="non-empty frame id"),
    StringListSpec("static_frames", [],
                   "Poses of other frames in world_frame: 'FRAME x y z qx qy qz qw' per frame; partner poses "
                   "in these frames are transformed into world_frame.",
                   check_static_frames,
                   constraints="list of 'FRAME x y z qx qy qz qw' strings, each frame once"),
    ParamSpec("rate_hz", 100.0, "Output rate in Hz.", check_positive(MAX_RATE_HZ, MIN_RATE_HZ),
              constraints=RATE_CONSTRAINTS),
    ParamSpec("stale_timeout_s", 0.5,
              "A source is stale when its last accepted message arrived longer ago (s); stamps jumping back "
              "by more start a fresh ordering.",
              check_positive(MAX_TIMEOUT_S, MIN_TIMEOUT_S), constraints=TIMEOUT_CONSTRAINTS),
    ParamSpec("max_future_stamp_s", 1.0,
              "Largest lead of a header stamp over this node's clock (s); poses stamped later are dropped.",
              check_non_negative(MAX_TIMEOUT_S), constraints=f"0 <= s <= {MAX_TIMEOUT_S:g}"),
)


class _Source:
    """State of one partner topic."""

    __slots__ = ("topic", "pose", "scratch", "stamp", "stamp_ns", "order_ns", "arrival_ns", "accepted",
                 "unstamped")

    def __init__(self, topic: str):
        self.topic = topic
        self.pose = np.zeros(7)
        self.scratch = np.zeros(7)
        self.stamp: float | None = None  # the last accepted pose's own stamp (s), published with it
        self.stamp_ns: int | None = None
        self.order_ns: int | None = None  # the last accepted stamp not ahead of the clock: the ordering
        self.arrival_ns: int | None = None
        self.accepted = 0
        self.unstamped = 0

    def forget(self) -> None:
        self.stamp = None
        self.stamp_ns = None
        self.order_ns = None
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
        Number of dropped input messages by reason (:data:`DROP_KINDS`: ``non_finite``,
        ``zero_quaternion``, ``out_of_range``, ``frame``, ``old_stamp``, ``future_stamp``,
        ``malformed``).
    unstamped : int
        Number of accepted input messages with a zero stamp (taken in arrival order).
    transformed : int
        Number of accepted input messages transformed from another frame into ``world_frame``.
    fresh_orderings : int
        Number of times a source's ordering restarted at an older stamp (a stale source, or
        stamps jumping back by more than ``stale_timeout_s``).
    active_topic : str or None
        The source currently published, None while all are stale.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._throttle = Throttle(self.get_logger())
        self.params = DescribedParameters(self, PARAMS, on_change=self._on_params)
        self.dropped = dict.fromkeys(DROP_KINDS, 0)
        self._dropped_reported = dict(self.dropped)
        self.unstamped = 0
        self.transformed = 0
        self.fresh_orderings = 0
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
        self._future_ns = int(self.params["max_future_stamp_s"] * 1e9)
        self._frame = self.params["world_frame"]
        self._frame_bytes = self._frame.encode()
        self._encoder = PoseStampedEncoder(self._frame)
        self._frames = FrameLookup(self, self._frame, static_frame_poses(self.params["static_frames"]))
        self._loop = ControlLoop(self, self.params["rate_hz"], self._tick)
        self.control_loops = (self._loop,)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._report_timer = self.create_timer(1.0, self._report, clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._jump = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=True),
            post_callback=self._on_jump)
        frames = ", ".join(sorted(self._frames.static)) or "none"
        self.get_logger().info(
            f"tracking {', '.join(s.topic for s in self._sources)} -> "
            f"{self.resolve_topic_name(self.params['output_topic'])} at {self.params['rate_hz']:g} Hz "
            f"in {self._frame!r} (static frames: {frames}; tf2: {'yes' if self._frames.uses_tf2 else 'no'})")

    # ------------------------------------------------------------------ callbacks
    def _on_params(self, changed) -> None:
        if "rate_hz" in changed:
            self._loop.set_rate(changed["rate_hz"])
        if "stale_timeout_s" in changed:
            self._stale_ns = int(changed["stale_timeout_s"] * 1e9)
        if "max_future_stamp_s" in changed:
            self._future_ns = int(changed["max_future_stamp_s"] * 1e9)
        if "world_frame" in changed:
            self._frame = changed["world_frame"]
            self._frame_bytes = self._frame.encode()
            self._encoder = PoseStampedEncoder(self._frame)
            self._frames.world_frame = self._frame
        if "static_frames" in changed:
            self._frames.static = static_frame_poses(changed["static_frames"])

    def _on_jump(self, info) -> None:
        for s in self._sources:
            s.forget()
        self.get_logger().info("ROS clock jumped back or changed: forgetting partner samples")

    def _drop(self, source: _Source, kind: str, why: str, key: str = "") -> None:
        self.dropped[kind] += 1
        self._throttle.warn(f"{source.topic}:{kind}{key}", f"dropped a pose on {source.topic}: {why}")

    def _from_other_frame(self, source: _Source, raw: bytes):
        """Transform a pose stamped in another frame into ``world_frame``; ``(stamp_ns, kind, reason)``."""
        out = source.scratch
        stamp_ns, frame_id = decode_pose_stamped(raw, out)  # decoded once already: it is well formed
        frame = frame_id.decode("utf-8", "replace")
        frame_pose = self._frames.pose_of(frame)
        if frame_pose is None:
            where = "static_frames or tf2" if self._frames.uses_tf2 else "static_frames"
            return None, "frame", (f"frame_id {frame!r} is not {self._frame!r} and its pose in {self._frame!r} "
                                   f"is not known (not in {where})"), f":{frame}"
        kind, reason = pose_refusal(out)
        if kind is None:
            out[:] = compose(frame_pose, out)
            kind, reason = pose_refusal(out)  # a frame far out can carry a pose out of range
        if kind is not None:
            return None, kind, reason, ""
        self.transformed += 1
        return stamp_ns, None, None, ""

    def _in_order(self, source: _Source, stamp_ns: int, now_ns: int) -> bool:
        """Whether a valid pose stamped ``stamp_ns`` is accepted by the source's ordering (see the module)."""
        if now_ns > 0 and stamp_ns - now_ns > self._future_ns:
            self._drop(source, "future_stamp",
                       f"stamp {stamp_ns * 1e-9:.6f} s is {(stamp_ns - now_ns) * 1e-9:.3f} s ahead of this node's "
                       f"clock, more than max_future_stamp_s {self.params['max_future_stamp_s']:g} s (a clock "
                       "glitch on the partner's computer?)")
            return False
        last = source.order_ns
        if last is None or stamp_ns >= last:
            return True
        back = (last - stamp_ns) * 1e-9
        if now_ns - source.arrival_ns > self._stale_ns:
            self.fresh_orderings += 1
            self.get_logger().info(f"{source.topic} was stale and comes back {back:.3f} s earlier in its stamps: "
                                   "a fresh ordering starts (a replay?)")
            return True
        if last - stamp_ns > self._stale_ns:
            self.fresh_orderings += 1
            self._throttle.warn(f"{source.topic}:restart",
                                f"{source.topic}: stamps jumped back by {back:.3f} s, more than stale_timeout_s: "
                                "a fresh ordering starts (a replay restarted?)")
            return True
        self._drop(source, "old_stamp",
                   f"stamp {stamp_ns * 1e-9:.6f} s is older than the last accepted {last * 1e-9:.6f} s")
        return False

    def _on_pose(self, source: _Source, raw: bytes) -> None:
        stamp_ns, kind, reason = accept_pose_stamped(raw, source.scratch, self._frame_bytes)
        key = ""
        if kind == "frame":
            stamp_ns, kind, reason, key = self._from_other_frame(source, raw)
        if kind is not None:
            self._drop(source, kind, reason, key)
            return
        now_ns = self.get_clock().now().nanoseconds
        if stamp_ns == 0:  # not stamped: in arrival order, outside the ordering
            self.unstamped += 1
            source.unstamped += 1
            self._throttle.warn(f"{source.topic}:unstamped",
                                f"{source.topic}: a pose with a zero stamp: taken in arrival order (its "
                                "measurement time is not known)")
        elif self._in_order(source, stamp_ns, now_ns):
            if stamp_ns <= now_ns:  # a stamp ahead of this clock does not move the ordering
                source.order_ns = stamp_ns
        else:
            return
        source.pose[:] = source.scratch
        source.stamp = stamp_ns * 1e-9
        source.stamp_ns = stamp_ns
        source.arrival_ns = now_ns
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

    def _report(self) -> None:
        """Once a second (wall clock): the counts in ``/diagnostics``."""
        dropped = dict(self.dropped)
        since = {k: dropped[k] - self._dropped_reported[k] for k in DROP_KINDS}
        self._dropped_reported = dropped
        n_since = sum(since.values())
        if self.active_topic is None:
            level, text = "warn", "no fresh partner pose: not publishing"
        elif n_since:
            level, text = "warn", (f"tracking {self.active_topic}; dropped {n_since} poses in the last second ("
                                   + ", ".join(f"{k} {v}" for k, v in since.items() if v) + ")")
        else:
            level, text = "ok", f"tracking {self.active_topic}"
        values = {"active_topic": self.active_topic or "", "rate_hz": self.params["rate_hz"],
                  **{f"accepted {s.topic}": s.accepted for s in self._sources},
                  **{f"dropped_{k}": v for k, v in dropped.items()},
                  "unstamped": self.unstamped, "fresh_orderings": self.fresh_orderings,
                  "transformed": self.transformed}
        node = self.get_fully_qualified_name()
        status = (level, f"{node}: partner tracking", text, node, values)
        self._diag_pub.publish(diagnostic_array(ros_now_s(self), [status]))


def main(args=None) -> None:
    """Run the ``leader_tracker`` node until SIGINT/SIGTERM (exit 2 on a bad parameter)."""
    sys.exit(node_main(LeaderTracker, args=args, name=NODE_NAME))


if __name__ == "__main__":
    main()
