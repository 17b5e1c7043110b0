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
Node ``ccdmp``: steps a CCDMP follower on the node's ROS clock and publishes its goal pose.

A fixed-rate control loop at ``rate_hz`` on the node's ROS clock (:class:`ControlLoop`: a thread
of its own keeping phase-locked deadlines; an rclpy timer under ``use_sim_time``) calls
``model.step(t, leader_pose)`` with ``t`` the ROS time in seconds, bounds the goal's motion
(``max_linear_speed``, ``max_angular_speed``, ``max_linear_acceleration``) and publishes the goal
and its twist in ``goal_frame``, and the canonical clock's state. All numerics are in the core
(:class:`ccdmp_ros.core.ccdmp.CCDMP`, :class:`ccdmp_ros.core.limits.GoalLimiter`); this node
moves data and keeps the run state.

Names are relative or private, so the node composes under a namespace (``-r __ns:=/left``:
``/left/ccdmp/start``, ``/left/ccdmp/follower_goal``, ...) and every topic can be remapped.

Parameters
----------
model_path : string
    Model file (``ccdmp learn`` output). Loaded at start-up and by ``~/reload``; changing
    the parameter alone does not load it. A missing or bad file at start-up leaves the node
    serving without a model (an error is logged), so a model can be learned and loaded later.
rate_hz : double, default 100.0
    Goal rate in [0.1, 10000]; may be changed at run time.
leader_topic : string, default ``ccdmp/leader_pose`` (read-only)
    geometry_msgs/msg/PoseStamped of the leader in ``world_frame`` (``leader_tracker`` output).
    A pose with NaN or Inf, a zero quaternion, a quaternion whose norm overflows, a coordinate
    beyond 1e7 m, another frame or broken bytes is dropped, counted (``dropped_leader_poses`` in the
    diagnostics) and warned about (throttled); the goals go on from the last good pose. Poses
    are taken in arrival order: their stamps are not read, so a stamp from the future, a zero
    or one out of order changes nothing (the leader's ordering is ``leader_tracker``'s).
leader_source : ``auto`` | ``topic`` | ``model``, default ``auto``
    ``auto``: the model's own leader primitive if its leader is not an observed agent, else the
    topic. Applies at the next start, reset or reload.
goal_topic : string, default ``~/follower_goal`` (read-only)
follower_state_topic : string, default empty (read-only)
    The robot's measured hand pose, in ``world_frame`` or in ``goal_frame`` (taken into the world
    as goals are taken out of it), read every tick. If set, a run starts only from a fresh one
    (younger than ``follower_state_timeout_s``), from where the robot is; a stale one pauses the
    run; it drives phase stopping, ``max_tracking_error_m`` and ``reached``. Empty: runs start from
    the demonstration's start (or the last goal). Bad poses are dropped as on ``leader_topic``.
follower_state_timeout_s : double, default 0.5
    The robot's pose is stale after this long without one (s).
phase_stop_distance_m : double, default 0.0 (0: off)
    Phase stopping: the follower's canonical clock runs at ``(1 - (e / 2d)^2)^2`` of its pace for a
    tracking error ``e`` (goal to robot) and stops from ``2d`` on (:func:`ccdmp_ros.core.follower_run.hold_factor`);
    ``~/state`` says ``holding (robot N mm behind)`` while ``e > d``.
max_tracking_error_m : double, default 0.0 (0: off)
    A larger tracking error aborts the run: ``aborted: <reason>``, ``/diagnostics`` ERROR.
goal_tolerance_m, goal_tolerance_deg : double, default 0.01, 5.0
    ``reached`` once the follower (the robot, or the goal without ``follower_state_topic``) is within
    both of its local goal in the leader's frame; the node goes on following the leader there.
max_pause_s : double, default 10.0 (0: no limit)
    A run paused longer (stale leader or robot) starts over from the robot's pose (the last goal
    without one) instead of resuming mid-motion.
leader_goal : double array, default empty
    ``x y z``: a new goal (a periodic leader's anchor) for the model's own leader primitive; refused
    with a leader from the topic. Ramped over 0.5 s during a run.
local_goal_offset : double array, default ``[0, 0, 0]``
    Added to the follower's learned local goal (m, in the leader's frame; each within 2 m). Ramped
    over 0.5 s during a run.
world_frame : string, default ``world``
    Frame of the leader (others are dropped) and of the model.
goal_frame : string, default empty (``world_frame``)
    Frame of the goals, twists and the planned path (a robot's base frame). Its pose in
    ``world_frame`` is ``goal_frame_pose`` if given, else looked up with tf2 where ``tf2_ros``
    imports (the run waits until it is known); without either the value is refused.
goal_frame_pose : double array, default empty
    ``x y z qx qy qz qw``: the pose of ``goal_frame`` in ``world_frame`` (static).
max_linear_speed : double, default 2.0 (m/s; 0: no limit, else in [0.001, 100])
max_angular_speed : double, default 8.0 (rad/s; 0: no limit, else in [0.001, 1000])
max_linear_acceleration : double, default 250.0 (m/s^2; 0: no limit, else in [0.001, 10000])
    The goal moves towards the CCDMP's pose no faster than this; every tick a limit changes the
    goal is counted, reported in ``/diagnostics`` and warned about (throttled). The robot's last
    line of defence against a jumping goal (a tracker glitch, a partner that teleports), not a
    safety rating. The defaults leave the demo's and the config files' motions untouched.
clock_source : ``time`` | ``partner``, default ``time``
    What drives the canonical clock's leader dimension: elapsed time at the demonstrated pace, or
    the observed partner (its phase, for a periodic leader, or its progress along the learned
    leader motion, for a discrete one, estimated from its poses: :mod:`ccdmp_ros.core.partner_phase`,
    :mod:`ccdmp_ros.core.partner_progress`). Applies at the next reload.
temporal_factor_ratio : double, default 1.0 (> 0)
    Follower/leader temporal factor ratio; applied at run time without a phase jump.
amplitude_scale : double, default 1.0 (> 0)
    Periodic follower amplitude scale; a change during a run is ramped over 0.5 s (no step in the
    goal). Refused when it would draw the model's pattern farther than 1.5 m from its anchor
    (:data:`ccdmp_ros.core.ccdmp.MAX_PATTERN_REACH_M`), at run time and at load.
autostart : bool, default true
    Start a run as soon as a model is loaded (at start-up or after a reload).
stale_timeout_s : double, default 0.5
    The leader is stale when its last accepted message arrived longer ago (ROS clock), counting
    the time it waited in a queue on the way (its delay ``arrival - stamp`` over the smallest of
    the last 10 s: no clock synchronisation needed, :mod:`ccdmp_ros.core.leader_freshness`); a
    stale leader pauses the run (no goals, the canonical clock stops) until it is fresh again. In
    [0.001, 86400] (1 ms to a day).
wait_for_subscriber : bool, default true
    Begin a run only once ``goal_topic`` has a subscriber: nobody is executing a motion nobody
    hears, and the stream starts after matching (Fast DDS can block ``publish`` while a reader
    is being matched, a stall the control loop would report as late ticks).

Topics
------
``~/follower_goal`` (PoseStamped), ``~/follower_twist`` (TwistStamped, the limited goal's
velocity), in ``goal_frame``, and ``~/phase`` (Float64MultiArray: leader phase, follower phase,
seconds since the start, the partner's estimated phase and rate), at ``rate_hz`` while running;
``~/state`` (String, latched): ``idle``, ``waiting for <what>``, ``running``, ``holding (robot N mm
behind)``, ``reached``, ``paused``, ``stopped``, ``aborted: <reason>`` (the others' reasons: in the
diagnostics and the log); ``~/planned_path`` (nav_msgs/Path, latched): the run's offline rollout, at
each start and reload and when ``goal_frame`` changes; ``/diagnostics`` (DiagnosticArray, 1 Hz; the
node's name as hardware id): rates, late ticks and overruns since the last report, leader and robot
age, limits hit, model; ERROR once a run was aborted.

Run states
----------
``idle`` (no run) -> ``waiting`` (start requested; waits for the model, the leader, a fresh
robot pose, the goal frame and a goal subscriber) -> ``running`` (``holding``, ``reached``) <->
``paused`` (stale leader or robot); ``stopped`` after ``~/stop``; ``aborted: <reason>``. The logic
is :class:`ccdmp_ros.core.follower_run.FollowerRun`; this node wires it to ROS. ``~/start`` begins a
run, or resumes a stopped one where it stopped; ``~/reset`` discards the run (the next one starts from the beginning
at the current time, at once if one was active); ``~/reload`` loads ``model_path`` and
restarts an active run with the new model, or keeps the old model and says why it failed.
A backward jump of the ROS clock (a restarted simulation) restarts an active run. The goal
stream is continuous across runs: a run from ``follower_state_topic`` begins where the robot
is; without it a discrete follower's run begins at the last goal published (where the robot was
sent: restarted at the handover pose, it stays there), or, before the first, at the demonstrated
start; a run that begins away from the last goal (a periodic pattern's cycle) is approached
within the limits.

Real-time behaviour
-------------------
The control loop runs in a thread of its own, so loading a model (in the ``~/reload`` service,
in the executor's thread) or a burst of messages does not delay it; a lock guards the state it
shares with the other callbacks. Its callback does no logging and allocates only what rclpy's
``clock.now()`` and ``publish`` do: it packs goal, twist and phase into preallocated serialized
messages. It counts overruns (callback longer than the period) and late ticks (gap between
ticks over 1.5 periods, in ROS time); a 1 Hz wall-clock timer reports them (figures since the
last report) with a throttled warning, and publishes the diagnostics.

"""

from __future__ import annotations

import copy
import gc
import math
import sys
import threading
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
import scipy.signal  # noqa: F401 - here, before the control loop runs: a first import in the planner's thread stalls it
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ccdmp_ros.core.ccdmp import CLOCK_SOURCES, MAX_PATTERN_REACH_M
from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.core.follower_run import FollowerRun, RunSettings, RunStats
from ccdmp_ros.core.limits import GoalLimiter, LimitHits
from ccdmp_ros.core.poses import IDENTITY, normalized_scalar
from ccdmp_ros.nodes.goal_stream import GoalStream, PathPlanner
from ccdmp_ros.nodes.run_state import diagnostic_status, load_run_model
from ccdmp_ros.ros.control_loop import ControlLoop
from ccdmp_ros.ros.executor import node_main, ros_now_s
from ccdmp_ros.ros.frames import FrameLookup, tf2_available
from ccdmp_ros.ros.parameters import (check_non_empty, check_non_negative, check_one_of, check_positive, check_topic,
                                      DescribedParameters, FloatListSpec, is_number, MAX_RATE_HZ, MAX_TIMEOUT_S,
                                      MIN_RATE_HZ, MIN_TIMEOUT_S, ParamSpec, RATE_CONSTRAINTS, TIMEOUT_CONSTRAINTS)
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_SUB_QOS
from ccdmp_ros.ros.throttle import Throttle
from msg_adapters import accept_pose_stamped, accept_pose_stamped_in, diagnostic_array, text_message

NODE_NAME = "ccdmp"
STATE_TOPIC = "~/state"
DIAGNOSTICS_TOPIC = "/diagnostics"  # absolute, as every ROS diagnostics publisher
#: How often a goal frame's pose is looked up with tf2 (Hz).
TF2_REFRESH_HZ = 20.0


def check_frame_pose(v) -> str | None:
    """Check: empty, or 7 finite numbers ``x y z qx qy qz qw`` with a usable quaternion."""
    if not v:
        return None
    if len(v) != 7:
        return f"must be empty or 7 numbers x y z qx qy qz qw, got {len(v)}"
    try:
        normalized_scalar(v, "goal_frame_pose")
    except CCDMPError as exc:
        return f"is not a pose: {exc}"
    return None


def check_point(allow_empty: bool = False):
    """Check: 3 finite numbers within 100 m of the origin (or, with ``allow_empty``, none)."""

    def check(v):
        if allow_empty and not v:
            return None
        if len(v) != 3 or not all(is_number(x) and math.isfinite(x) and abs(x) <= 100.0 for x in v):
            return f"must be {'empty or ' if allow_empty else ''}3 finite numbers x y z within 100 m, got {list(v)}"
        return None
    return check


def check_offset(v) -> str | None:
    """Check: 3 finite numbers, each within 2 m (a shifted handover pose, not another motion)."""
    if len(v) != 3 or not all(is_number(x) and math.isfinite(x) and abs(x) <= 2.0 for x in v):
        return f"must be 3 finite numbers x y z, each within 2 m, got {list(v)}"
    return None


#: Smallest non-zero goal limit (m/s, rad/s, m/s^2).
MIN_LIMIT = 1e-3
#: Smallest non-zero distance of the robot-in-the-loop parameters (m).
MIN_DISTANCE_M = 1e-3


def _frame_or_empty(v) -> str | None:
    return None if v == "" else check_non_empty(v)


PARAMS = (
    ParamSpec("model_path", "", "Model file; loaded at start-up and by ~/reload.",
              constraints="path of a model YAML file, or empty"),
    ParamSpec("rate_hz", 100.0, "Goal rate in Hz.", check_positive(MAX_RATE_HZ, MIN_RATE_HZ),
              constraints=RATE_CONSTRAINTS),
    ParamSpec("leader_topic", "ccdmp/leader_pose", "Leader PoseStamped topic.",
              check_topic(), read_only=True, constraints="topic name"),
    ParamSpec("leader_source", "auto",
              "Leader from the model's primitive (model), the topic (topic), or auto.",
              check_one_of("auto", "topic", "model"), constraints="auto, topic or model"),
    ParamSpec("goal_topic", "~/follower_goal", "Follower goal PoseStamped topic.",
              check_topic(), read_only=True, constraints="topic name"),
    ParamSpec("follower_state_topic", "",
              "Follower pose topic giving the start pose of each run (empty: the "
              "demonstration's start).", check_topic(allow_empty=True), read_only=True,
              constraints="topic name or empty"),
    ParamSpec("world_frame", "world", "Frame of the leader and of the model.",
              check_non_empty, constraints="non-empty frame id"),
    ParamSpec("goal_frame", "", "Frame of the goals, twists and planned path (empty: world_frame).",
              _frame_or_empty, constraints="frame id, or empty for world_frame"),
    FloatListSpec("goal_frame_pose", [], "Pose of goal_frame in world_frame: x y z qx qy qz qw (empty: tf2).",
                  check_frame_pose, constraints="empty, or 7 numbers x y z qx qy qz qw"),
    # a limit too small to move the goal in a tick of any rate (a_max dt^2 underflowing) is no limit
    ParamSpec("max_linear_speed", 2.0, "Largest speed of the goal (m/s; 0: no limit).",
              check_non_negative(100.0, MIN_LIMIT), constraints="0, or 0.001 <= v <= 100"),
    ParamSpec("max_angular_speed", 8.0, "Largest angular speed of the goal (rad/s; 0: no limit).",
              check_non_negative(1000.0, MIN_LIMIT), constraints="0, or 0.001 <= w <= 1000"),
    ParamSpec("max_linear_acceleration", 250.0, "Largest acceleration of the goal (m/s^2; 0: no limit).",
              check_non_negative(10000.0, MIN_LIMIT), constraints="0, or 0.001 <= a <= 10000"),
    ParamSpec("temporal_factor_ratio", 1.0, "Follower/leader temporal factor ratio.",
              check_positive(1000.0), constraints="0 < r <= 1000"),
    ParamSpec("amplitude_scale", 1.0, "Scale of the periodic follower's amplitude.",
              check_positive(1000.0), constraints="0 < a <= 1000"),
    ParamSpec("clock_source", "time",
              "What drives the canonical clock: elapsed time, or the partner (its phase or progress along the "
              "learned leader, estimated from its poses).", check_one_of(*CLOCK_SOURCES),
              constraints="time or partner"),
    ParamSpec("autostart", True, "Start a run as soon as a model is loaded."),
    ParamSpec("stale_timeout_s", 0.5, "Leader staleness timeout in seconds.",
              check_positive(MAX_TIMEOUT_S, MIN_TIMEOUT_S), constraints=TIMEOUT_CONSTRAINTS),
    ParamSpec("wait_for_subscriber", True,
              "Begin a run only once the goal topic has a subscriber."),
    ParamSpec("follower_state_timeout_s", 0.5,
              "The robot's pose (follower_state_topic) is stale after this long without one (s).",
              check_positive(MAX_TIMEOUT_S, MIN_TIMEOUT_S), constraints=TIMEOUT_CONSTRAINTS),
    ParamSpec("phase_stop_distance_m", 0.0,
              "Phase stopping: the follower's clock slows as the robot falls this far behind its goal (m; 0: off).",
              check_non_negative(10.0, MIN_DISTANCE_M), constraints="0, or 0.001 <= d <= 10"),
    ParamSpec("max_tracking_error_m", 0.0,
              "A robot farther than this from its goal aborts the run (m; 0: off).",
              check_non_negative(100.0, MIN_DISTANCE_M), constraints="0, or 0.001 <= e <= 100"),
    ParamSpec("goal_tolerance_m", 0.01,
              "The follower within this distance of its local goal (and goal_tolerance_deg) has reached it (m).",
              check_positive(10.0, 1e-6), constraints="1e-6 <= d <= 10"),
    ParamSpec("goal_tolerance_deg", 5.0,
              "The follower within this angle of its local goal's orientation (and goal_tolerance_m) has reached it.",
              check_positive(180.0, 1e-6), constraints="1e-6 <= a <= 180"),
    FloatListSpec("leader_goal", [], "A new goal (x y z, world frame) for the model's own leader primitive (empty: "
                  "the learned one); ramped during a run.", check_point(allow_empty=True),
                  constraints="empty, or 3 numbers x y z within 100 m"),
    FloatListSpec("local_goal_offset", [0.0, 0.0, 0.0], "Added to the follower's learned local goal (x y z, m, "
                  "in the leader's frame); ramped during a run.", check_offset,
                  constraints="3 numbers, each within 2 m"),
    ParamSpec("max_pause_s", 10.0,
              "A run paused longer (stale leader or robot) starts over instead of resuming mid-motion (s; 0: never).",
              check_non_negative(MAX_TIMEOUT_S, MIN_TIMEOUT_S), constraints="0, or 0.001 <= t <= 86400"),
)

LIMIT_PARAMS = ("max_linear_speed", "max_angular_speed", "max_linear_acceleration")
#: Run settings a run takes ramped, through its own setters.
RAMPED = ("temporal_factor_ratio", "amplitude_scale")
#: The parameters that are the run's settings (:class:`RunSettings` fields of the same names).
RUN_SETTINGS = ("rate_hz", "stale_timeout_s", "follower_state_timeout_s", "phase_stop_distance_m",
                "max_tracking_error_m", "goal_tolerance_m", "goal_tolerance_deg", "max_pause_s", "wait_for_subscriber",
                "follower_state_topic", "leader_topic", "temporal_factor_ratio", "amplitude_scale")


def goal_frame_problem(values: dict) -> str | None:
    """Return why the goal frame of parameter ``values`` cannot be known here, or None."""
    frame = values["goal_frame"] or values["world_frame"]
    if frame == values["world_frame"] or values["goal_frame_pose"] or tf2_available():
        return None
    return (f"goal_frame {frame!r} needs its pose in {values['world_frame']!r} as goal_frame_pose "
            f"(x y z qx qy qz qw): tf2_ros is not installed here")


class CCDMPNode(Node):
    """
    The ``ccdmp`` node (see the module docstring): parameters, topics, services and the control loop around a run.

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``, ``context``).

    Attributes
    ----------
    run : FollowerRun
        The run's logic (states, model, staleness, the robot in the loop).
    goals : GoalStream
        The goal outputs.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._log = self.get_logger()
        self._throttle = Throttle(self._log, period_s=5.0)
        # the control thread and the executor's callbacks share the run
        self._lock = threading.RLock()
        self.params = DescribedParameters(self, PARAMS, on_change=self._on_params)
        self.add_on_set_parameters_callback(self._check_goal_frame)
        self.add_on_set_parameters_callback(self._check_amplitude_scale)
        self.add_on_set_parameters_callback(self._check_leader_goal)
        p = self.params
        problem = goal_frame_problem(p.values)
        if problem is not None:
            raise CCDMPError(problem)
        self._plan_model = None
        self._planned_run = None  # (follower start, leader pose, t) of the run whose path was planned last
        self._sim_reported = None  # (ROS time ns, ticks) at the last report, under use_sim_time
        self._reported = RunStats()
        self._hits_reported = LimitHits()
        self._report_t = time.monotonic()
        self._init_streams()
        self.run = FollowerRun(self._run_settings(), GoalLimiter(*(p[k] for k in LIMIT_PARAMS)),
                               on_state=self._publish_state, on_event=self._event, on_run_begun=self._plan)
        self.run.readers = self.goals.subscription_count
        self.run.set_leader_goal(p["leader_goal"] or None)
        self.run.set_local_goal_offset(p["local_goal_offset"])
        self._init_frames()
        for name, cb in (("start", self._srv_start), ("stop", self._srv_stop),
                         ("reset", self._srv_reset), ("reload", self._srv_reload)):
            self.create_service(Trigger, f"~/{name}", cb)
        self._loop = ControlLoop(self, p["rate_hz"], self._tick, own_thread=True)
        self.control_loops = (self._loop,)
        self._report_timer = self.create_timer(1.0, self._report,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._jump = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_jump)
        self._load_at_start()

    # the run's state, model and counters, as the tests and tools read them
    state = property(lambda self: self.run.state)
    model = property(lambda self: self.run.model)
    stats = property(lambda self: self.run.stats)

    def _run_settings(self) -> RunSettings:
        p = self.params
        return RunSettings(**{name: p[name] for name in RUN_SETTINGS},
                           goal_topic=self.resolve_topic_name(p["goal_topic"]))

    def _load_at_start(self) -> None:
        p = self.params
        if p["model_path"]:
            ok, message, prepared = self._load(p["model_path"])
            if ok:
                self._install(p["model_path"], prepared, autostart=p["autostart"])
            _log_result(self._log, ok, message)
        else:
            self._log.warning("no model_path set: set it and call ~/reload")

    def _init_streams(self) -> None:
        p = self.params
        # hot-path state, preallocated
        self._frame_bytes = p["world_frame"].encode()
        self._leader_scratch = np.zeros(7)
        self._robot_scratch = np.zeros(7)
        self.goals = GoalStream(self, p["goal_topic"], p["goal_frame"] or p["world_frame"])
        self.planner = PathPlanner(self, self._log)
        self._state_pub = self.create_publisher(String, STATE_TOPIC, LATCHED_QOS)
        self._diag_pub = self.create_publisher(DiagnosticArray, DIAGNOSTICS_TOPIC, 10)
        self._leader_sub = self.create_subscription(PoseStamped, p["leader_topic"],
                                                    self._on_leader, STREAM_SUB_QOS, raw=True)
        self._robot_sub = None
        if p["follower_state_topic"]:
            self._robot_sub = self.create_subscription(
                PoseStamped, p["follower_state_topic"], self._on_robot, STREAM_SUB_QOS, raw=True)

    def _publish_state(self, text: str) -> None:
        self._state_pub.publish(text_message(text))

    def _event(self, level: str, key: str | None, text: str) -> None:
        """Log the run's lines: throttled when they have a key (a condition that lasts)."""
        if key is not None:
            self._throttle.warn(key, text)
        elif level == "info":
            self._log.info(text)
        elif level == "warn":
            self._log.warning(text)
        else:
            self._log.error(text)

    # ------------------------------------------------------------------ goal frame
    def _init_frames(self) -> None:
        self._frames = None  # a tf2 lookup, made when the goal frame needs one
        self._tf2_timer = None
        self._apply_goal_frame()

    def _frame_problem_text(self) -> str:
        return f"the pose of goal_frame {self.goals.frame_id!r} in {self.params['world_frame']!r} (tf2)"

    def _apply_goal_frame(self) -> None:
        """Take the goal frame from the parameters: world, a static pose, or tf2 (looked up by a timer)."""
        p = self.params
        frame = p["goal_frame"] or p["world_frame"]
        self.goals.set_frame_id(frame)
        self._goal_frame_bytes = frame.encode()
        if frame == p["world_frame"]:
            self.goals.set_frame_pose(None)
            self.run.frame_problem = None
        elif p["goal_frame_pose"]:
            self.goals.set_frame_pose(normalized_scalar(p["goal_frame_pose"], "goal_frame_pose"))
            self.run.frame_problem = None
        else:
            self.run.frame_problem = self._frame_problem_text()
            if self._frames is None or self._frames.world_frame != p["world_frame"]:
                self._frames = FrameLookup(self, p["world_frame"])
            if self._tf2_timer is None:
                self._tf2_timer = self.create_timer(1.0 / TF2_REFRESH_HZ, self._refresh_goal_frame)
            self._refresh_goal_frame()

    def _refresh_goal_frame(self) -> None:
        p = self.params
        frame = p["goal_frame"] or p["world_frame"]
        if frame == p["world_frame"] or p["goal_frame_pose"] or self._frames is None:
            return
        pose = self._frames.pose_of(frame)
        if pose is not None:
            with self._lock:
                self.goals.set_frame_pose(pose)
                self.run.frame_problem = None

    def _check_goal_frame(self, parameters) -> SetParametersResult:
        values = dict(self.params.values)
        for q in parameters:
            if q.name in ("goal_frame", "goal_frame_pose", "world_frame"):
                values[q.name] = [] if q.value is None and q.name == "goal_frame_pose" else q.value
        problem = goal_frame_problem(values)
        return SetParametersResult(successful=problem is None, reason=problem or "")

    def _check_amplitude_scale(self, parameters) -> SetParametersResult:
        """Refuse an amplitude scale that would draw the loaded model's periodic pattern out of reach."""
        model = self.run.model
        for q in parameters:
            # an int too: `param set ... amplitude_scale 5` arrives as one
            if q.name == "amplitude_scale" and model is not None and is_number(q.value) and q.value > 0:
                reach = model.pattern_reach() * q.value
                if reach > MAX_PATTERN_REACH_M:
                    return SetParametersResult(successful=False, reason=(
                        f"amplitude_scale {q.value:g} would draw the periodic pattern {reach:.2f} m from its "
                        f"anchor; at most {MAX_PATTERN_REACH_M:g} m for this model"))
        return SetParametersResult(successful=True)

    def _check_leader_goal(self, parameters) -> SetParametersResult:
        """Refuse a leader_goal while the loaded model's leader comes from the topic (it has no goal to move)."""
        for q in parameters:
            if q.name == "leader_goal" and q.value and self.run.model is not None:
                problem = self.run.leader_goal_problem(self.run.use_topic)
                if problem is not None:
                    return SetParametersResult(successful=False, reason=problem)
        return SetParametersResult(successful=True)

    # ------------------------------------------------------------------ model
    def _load(self, path: str):
        """
        Read and prepare ``path`` in the caller's thread (the control loop runs on): ``(ok, message, prepared)``.

        ``prepared`` is ``(model, planner's copy, leader from the topic?)`` for :meth:`_install`; on a
        failure it is None and the current model stays.
        """
        try:
            # no cyclic collection while the file's objects are made: a full one holds the interpreter
            # for tens of milliseconds (the control loop's thread with it); reference counting frees them
            gc.disable()
            try:
                model, use_topic = load_run_model(path, self.params["leader_source"])
            finally:
                gc.enable()
            problem = self.run.leader_goal_problem(use_topic) if self.params["leader_goal"] else None
            if problem is not None:
                raise CCDMPError(f"{problem}: clear leader_goal, or use leader_source model")
            if use_topic:
                model.set_clock_source(self.params["clock_source"])
            elif self.params["clock_source"] == "partner":
                raise CCDMPError("clock_source 'partner' follows an observed leader; this run's leader is the "
                                 "model's primitive (leader_source)")
            # the scale checked against this model's pattern (its reach is computed here, off the loop)
            model.set_amplitude_scale(self.params["amplitude_scale"], ramp_s=0.0)
            # prepared here, off the control loop: a model's first reset builds its forcing tables
            # (10 ms and more for 1000 basis functions), which the run's first tick would do; the
            # planner's copy is taken after it, so that the planner's thread does not build them
            # again while the run begins (CPU work in another thread slows the loop's ticks)
            leader = self.run.leader.copy() if self.run.leader_arrival_ns is not None else IDENTITY
            model.reset(ros_now_s(self), leader_pose=leader if use_topic else None)
            plan_model = copy.deepcopy(model)
            plan_model.reset(0.0, leader_pose=leader if use_topic else None)  # plans run from t = 0
        except CCDMPError as exc:
            keep = "keeping the running model" if self.run.model is not None else "no model loaded"
            return False, f"cannot load {path!r} ({keep}): {first_line(exc)}", None
        src = f"topic {self.params['leader_topic']}" if use_topic else "the model's primitive"
        return True, f"loaded {path} (mode {model.mode}, leader from {src})", (model, plan_model, use_topic)

    def _install(self, path: str, prepared, autostart: bool) -> bool:
        """Make a prepared model the run's (under the lock); True when a run (re)starts with it."""
        model, self._plan_model, use_topic = prepared
        restarts = self.run.install(model, use_topic, path, self.get_clock().now().nanoseconds, autostart)
        if not restarts:
            self._plan(None, None, ros_now_s(self))
        return restarts

    def _plan(self, follower_start, leader_pose, t: float) -> None:
        """Publish the planned path of a run starting at ``t`` (computed in the planner's thread)."""
        if self._plan_model is None:
            return
        if leader_pose is None and self.run.use_topic:
            if self.run.leader_arrival_ns is None:
                return  # no leader yet: the path comes when the run begins
            leader_pose = self.run.leader.copy()
        self._planned_run = (follower_start, leader_pose, t)
        self.planner.submit(self._plan_model, t, self.goals.frame_id, self.goals.frame_pose,
                            follower_start=follower_start, leader_pose=leader_pose,
                            ratio=self.params["temporal_factor_ratio"],
                            amplitude=self.params["amplitude_scale"],
                            leader_goal=self.run.leader_goal if not self.run.use_topic else None,
                            local_goal_offset=self.run.local_goal_offset.copy())

    # ------------------------------------------------------------------ control loop
    def _tick(self) -> None:
        c0 = time.perf_counter()
        with self._lock:
            now_ns = self.get_clock().now().nanoseconds
            run = self.run
            if run.tick(now_ns):
                self.goals.publish(run.goal, run.twist, run.model.phase, now_ns)
                dt = time.perf_counter() - c0
                if dt > run.period_s:
                    run.stats.overruns += 1
                    if dt > run.stats.max_callback_s:
                        run.stats.max_callback_s = dt

    def _report(self) -> None:
        """Once a second (wall clock): warnings about late ticks and limits, and the diagnostics."""
        with self._lock:
            now = time.monotonic()
            run = self.run
            stats, hits = run.stats, run.limiter.hits
            hits_before = self._hits_reported
            message = stats.overrun_report(self._reported, self.params["rate_hz"])
            limited = hits.total() - hits_before.total()
            now_ns = self.get_clock().now().nanoseconds
            leader_age = None if run.leader_arrival_ns is None else (now_ns - run.leader_arrival_ns) * 1e-9
            level, text, values = diagnostic_status(
                run.state, run.reason, stats, self._reported, now - self._report_t, self.params["rate_hz"],
                leader_age, hits, hits_before, run.model_path if run.model is not None else None,
                robot_age_s=run.robot_age_s(now_ns) if self.params["follower_state_topic"] else None)
            self._reported = stats.copy()
            self._hits_reported = hits.copy()
            self._report_t = now
            stats.start_report_window()
        if message is not None:
            self._throttle.warn("overrun", message)
        self._check_sim_clock()
        if limited:
            self._throttle.warn("limited", (
                f"goal limited on {limited} ticks since the last report (linear speed "
                f"{values['limited_linear_speed']}, acceleration {values['limited_linear_acceleration']}, "
                f"angular speed {values['limited_angular_speed']}): the CCDMP's pose moved faster than "
                f"max_linear_speed {self.params['max_linear_speed']:g} m/s, max_linear_acceleration "
                f"{self.params['max_linear_acceleration']:g} m/s^2 or max_angular_speed "
                f"{self.params['max_angular_speed']:g} rad/s allow"))
        node = self.get_fully_qualified_name()
        self._diag_pub.publish(diagnostic_array(ros_now_s(self), [(level, f"{node}: goal stream", text, node, values)]))

    def _check_sim_clock(self) -> None:
        """Under use_sim_time, say so when /clock comes slower than rate_hz: the loop ticks once per /clock message."""
        if not self.get_parameter("use_sim_time").value:
            return
        now_ns, ticks = self.get_clock().now().nanoseconds, self.run.stats.ticks
        last, self._sim_reported = self._sim_reported, (now_ns, ticks)
        if last is None or now_ns <= last[0]:
            return
        sim_s = (now_ns - last[0]) * 1e-9
        rate = (ticks - last[1]) / sim_s
        if rate < 0.9 * self.params["rate_hz"]:
            self._throttle.warn("sim_clock", (
                f"use_sim_time: {ticks - last[1]} ticks in {sim_s:.2f} s of simulated time ({rate:.0f} Hz, rate_hz "
                f"{self.params['rate_hz']:g}): the control loop ticks at most once per /clock message, so the goal "
                f"rate is the /clock rate; publish /clock at rate_hz or faster"))

    # ------------------------------------------------------------------ subscriptions
    def _on_leader(self, raw: bytes) -> None:
        # serialized messages (msg_adapters.cdr): a fraction of the cost of message objects
        stamp, kind, reason = accept_pose_stamped(raw, self._leader_scratch, self._frame_bytes)
        if kind is not None:
            self.run.stats.dropped_leader += 1
            self._throttle.warn(f"leader_{kind}", f"dropped a leader pose: {reason}")
            return
        with self._lock:
            self.run.take_leader(self._leader_scratch, self.get_clock().now().nanoseconds, stamp)

    def _on_robot(self, raw: bytes) -> None:
        """Take the robot's pose, in world_frame or in goal_frame (then transformed as the goals are)."""
        frames = (self._frame_bytes, self._goal_frame_bytes)
        _stamp, which, kind, reason = accept_pose_stamped_in(raw, self._robot_scratch, frames)
        if kind is None and which == 1 and frames[0] != frames[1] and self.goals.frame_pose is None:
            kind, reason = "frame", f"no pose of goal_frame {self.goals.frame_id!r} yet to take it into the world"
        if kind is not None:
            self.run.stats.dropped_robot += 1
            self._throttle.warn(f"robot_{kind}", f"dropped a robot pose: {reason}")
            return
        with self._lock:
            pose = self._robot_scratch if which == 0 else self.goals.to_world(self._robot_scratch)
            self.run.take_robot(pose, self.get_clock().now().nanoseconds)

    def _on_jump(self, info) -> None:
        with self._lock:
            self.run.clock_jumped()

    # ------------------------------------------------------------------ parameters
    def _on_params(self, changed) -> None:
        with self._lock:
            self._apply_params(changed)

    def _apply_params(self, changed) -> None:
        t = ros_now_s(self)
        run = self.run
        if "rate_hz" in changed:
            self._loop.set_rate(changed["rate_hz"])
        # the ramped ones (temporal factor ratio, amplitude) reach the model through _apply_to_model
        settings = {name: changed[name] for name in RUN_SETTINGS if name in changed and name not in RAMPED}
        if settings:
            run.configure(**settings)
        if "world_frame" in changed:
            self._frame_bytes = changed["world_frame"].encode()
        if {"world_frame", "goal_frame", "goal_frame_pose"} & changed.keys():
            self._apply_goal_frame()
            if self._planned_run is not None:
                self._plan(*self._planned_run)  # the run's path again, in the new goal frame
        if set(LIMIT_PARAMS) & changed.keys():
            run.limiter.set_limits(*(self.params[k] for k in LIMIT_PARAMS))
        self._apply_to_model(changed, t)

    def _apply_to_model(self, changed, t: float) -> None:
        """Apply the parameters a run's model takes at run time (ramped): goals, temporal factor ratio, amplitude."""
        run = self.run
        if "leader_goal" in changed:
            run.set_leader_goal(changed["leader_goal"] or None, t)
        if "local_goal_offset" in changed:
            run.set_local_goal_offset(changed["local_goal_offset"], t)
        try:
            if "temporal_factor_ratio" in changed:
                run.set_temporal_factor_ratio(changed["temporal_factor_ratio"], t)
            if "amplitude_scale" in changed:
                run.set_amplitude_scale(changed["amplitude_scale"], t)
        except CCDMPError as exc:
            self._log.error(f"parameter change not applied to the model: {exc}")

    # ------------------------------------------------------------------ services
    def _srv_start(self, request, response):
        with self._lock:
            response.success, response.message = self.run.start(self.get_clock().now().nanoseconds)
        return response

    def _srv_stop(self, request, response):
        with self._lock:
            response.message = self.run.stop(self.get_clock().now().nanoseconds)
        response.success = True
        return response

    def _srv_reset(self, request, response):
        with self._lock:
            response.message = self.run.reset(self.get_clock().now().nanoseconds)
        response.success = True
        return response

    def _srv_reload(self, request, response):
        path = self.params["model_path"]
        if not path:
            response.success = False
            response.message = "model_path is empty: set it to a model file first"
            return response
        ok, message, prepared = self._load(path)  # outside the lock: the control loop runs on meanwhile
        response.success = ok
        if ok:
            with self._lock:  # the new model and the run's restart in one step: no tick in between
                if self._install(path, prepared, autostart=self.params["autostart"]):
                    message += "; run restarts"
        response.message = message
        _log_result(self._log, ok, message)
        return response

    # ------------------------------------------------------------------ shutdown
    def close(self) -> None:
        """Stop the control thread and the planner (before the node is destroyed)."""
        self._loop.stop()
        self.planner.close()

    def destroy_node(self):
        """Stop the threads, then destroy the node."""
        self.close()
        return super().destroy_node()


def _log_result(logger, ok: bool, message: str) -> None:
    """Log ``message`` as info or error (rclpy forbids two severities at one call site)."""
    if ok:
        logger.info(message)
    else:
        logger.error(message)


def main(args=None) -> None:
    """Run the ``ccdmp`` node until SIGINT/SIGTERM (exit 2 on a bad parameter)."""
    sys.exit(node_main(CCDMPNode, args=args, name=NODE_NAME))


if __name__ == "__main__":
    main()
