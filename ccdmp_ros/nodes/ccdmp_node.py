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

A fixed-rate control loop at ``rate_hz`` on the node's ROS clock (:class:`ControlLoop`:
phase-locked deadlines fired by the spin loop; an rclpy timer under ``use_sim_time``) calls
``model.step(t, leader_pose)`` with ``t`` the ROS time in seconds and publishes the follower's
global goal pose, and the canonical clock's state on ``/ccdmp/phase``. All numerics are in the
core (:class:`ccdmp_ros.core.ccdmp.CCDMP`); this node only moves data and keeps the run state.

Parameters
----------
model_path : string
    Model file (``ccdmp learn`` output). Loaded at start-up and by ``/ccdmp/reload``; changing
    the parameter alone does not load it. A missing or bad file at start-up leaves the node
    serving without a model (an error is logged), so a model can be learned and loaded later.
rate_hz : double, default 100.0
    Goal rate in (0, 10000]; may be changed at run time.
leader_topic : string, default ``/ccdmp/leader_pose`` (read-only)
    geometry_msgs/msg/PoseStamped of the leader (``leader_tracker`` output).
leader_source : ``auto`` | ``topic`` | ``model``, default ``auto``
    ``auto``: the model's own leader primitive if its leader is not an observed agent, else the
    topic. Applies at the next start, reset or reload.
goal_topic : string, default ``/ccdmp/follower_goal`` (read-only)
follower_state_topic : string, default empty (read-only)
    If set, each run starts from the follower's latest pose received there (the first message
    is waited for); empty: from the demonstration's start.
world_frame : string, default ``world``
    Frame of the leader (others are dropped) and of the goals.
temporal_factor_ratio : double, default 1.0 (> 0)
    Follower/leader temporal factor ratio; applied at run time without a phase jump.
amplitude_scale : double, default 1.0 (> 0)
    Periodic follower amplitude scale; applied at run time.
autostart : bool, default true
    Start a run as soon as a model is loaded (at start-up or after a reload).
stale_timeout_s : double, default 0.5
    The leader is stale when its last accepted message arrived longer ago (ROS clock); a stale
    leader pauses the run (no goals, the canonical clock stops) until it is fresh again.
wait_for_subscriber : bool, default true
    Begin a run only once ``goal_topic`` has a subscriber: nobody is executing a motion nobody
    hears, and the stream starts after matching (Fast DDS can block ``publish`` while a reader
    is being matched, a stall the control loop would report as late ticks).

Run states
----------
``idle`` (no run) -> ``waiting`` (start requested; waits for the model, the leader, the
follower state and a goal subscriber) -> ``running`` <-> ``paused`` (stale leader);
``stopped`` after ``/ccdmp/stop``. ``/ccdmp/start`` begins a run, or resumes a stopped one
where it stopped; ``/ccdmp/reset`` discards the run (the next one starts from the beginning
at the current time, at once if one was active); ``/ccdmp/reload`` loads ``model_path`` and
restarts an active run with the new model, or keeps the old model and says why it failed.
A backward jump of the ROS clock (a restarted simulation) restarts an active run.

Real-time behaviour
-------------------
The control-loop callback does no logging and allocates only what rclpy's ``clock.now()`` and
``publish`` do: it packs the goal and phase into preallocated serialized messages. It counts overruns
(callback longer than the period) and late ticks (gap between ticks over 1.5 periods, in ROS
time); a 1 Hz wall-clock timer reports them with a throttled warning.

"""

from __future__ import annotations

import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType, JumpThreshold
from rclpy.duration import Duration
from rclpy.node import Node
from std_msgs.msg import Float64MultiArray
from std_srvs.srv import Trigger

from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.nodes.run_state import ACTIVE, load_run_model, RunState, RunStats
from ccdmp_ros.ros.control_loop import ControlLoop
from ccdmp_ros.ros.executor import node_main, ros_now_s
from ccdmp_ros.ros.parameters import (check_non_empty, check_one_of, check_positive, check_topic, DescribedParameters,
                                      ParamSpec)
from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS
from ccdmp_ros.ros.throttle import Throttle
from msg_adapters import accept_pose_stamped, fill_float64_multi_array, Float64ArrayEncoder, PoseStampedEncoder

NODE_NAME = "ccdmp"
PHASE_TOPIC = "~/phase"  # private: /ccdmp/phase, /left/ccdmp/phase under a namespace
PHASE_LABEL = "leader_phase,follower_phase,seconds_since_start"

IDLE, WAITING, RUNNING, PAUSED, STOPPED = (RunState.IDLE, RunState.WAITING, RunState.RUNNING,
                                           RunState.PAUSED, RunState.STOPPED)


PARAMS = (
    ParamSpec("model_path", "", "Model file; loaded at start-up and by /ccdmp/reload.",
              constraints="path of a model YAML file, or empty"),
    ParamSpec("rate_hz", 100.0, "Goal rate in Hz.", check_positive(10000.0),
              constraints="0 < rate_hz <= 10000"),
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
    ParamSpec("world_frame", "world", "Frame of the leader and of the goals.",
              check_non_empty, constraints="non-empty frame id"),
    ParamSpec("temporal_factor_ratio", 1.0, "Follower/leader temporal factor ratio.",
              check_positive(1000.0), constraints="0 < r <= 1000"),
    ParamSpec("amplitude_scale", 1.0, "Scale of the periodic follower's amplitude.",
              check_positive(1000.0), constraints="0 < a <= 1000"),
    ParamSpec("autostart", True, "Start a run as soon as a model is loaded."),
    ParamSpec("stale_timeout_s", 0.5, "Leader staleness timeout in seconds.",
              check_positive(), constraints="> 0"),
    ParamSpec("wait_for_subscriber", True,
              "Begin a run only once the goal topic has a subscriber."),
)


class CCDMPNode(Node):
    """
    The ``ccdmp`` node (see the module docstring).

    Parameters
    ----------
    **kwargs
        Passed to :class:`rclpy.node.Node` (e.g. ``parameter_overrides``, ``context``).

    Attributes
    ----------
    state : RunState
        ``idle``, ``waiting``, ``running``, ``paused`` or ``stopped``.
    model : ccdmp_ros.core.ccdmp.CCDMP or None
        The loaded model.
    stats : RunStats
        The counters.

    """

    def __init__(self, **kwargs):
        super().__init__(NODE_NAME, **kwargs)
        self._log = self.get_logger()
        self._throttle = Throttle(self._log, period_s=5.0)
        self.params = DescribedParameters(self, PARAMS, on_change=self._on_params)
        p = self.params
        self.state = IDLE
        self.model = None
        self._model_path_loaded = None
        self._use_topic = True
        self.stats = RunStats()
        self._reported = RunStats()

        # Hot-path state, preallocated.
        self._frame = p["world_frame"]
        self._stale_ns = int(p["stale_timeout_s"] * 1e9)
        self._leader = np.zeros(7)
        self._leader_scratch = np.zeros(7)
        self._leader_arrival_ns = None
        self._follower = np.zeros(7)
        self._follower_scratch = np.zeros(7)
        self._have_follower = False
        # the goal and phase streams are published serialized, from preallocated buffers
        self._goal_enc = PoseStampedEncoder(self._frame)
        self._frame_bytes = self._frame.encode()
        phase = Float64MultiArray()
        fill_float64_multi_array(phase, [0.0, 0.0, 0.0], label=PHASE_LABEL)
        self._phase_enc = Float64ArrayEncoder(phase)
        self._last_tick_ns = None

        self._goal_pub = self.create_publisher(PoseStamped, p["goal_topic"], STREAM_PUB_QOS)
        self._phase_pub = self.create_publisher(Float64MultiArray, PHASE_TOPIC, STREAM_PUB_QOS)
        self._leader_sub = self.create_subscription(PoseStamped, p["leader_topic"],
                                                    self._on_leader, STREAM_SUB_QOS, raw=True)
        self._follower_sub = None
        if p["follower_state_topic"]:
            self._follower_sub = self.create_subscription(
                PoseStamped, p["follower_state_topic"], self._on_follower, STREAM_SUB_QOS, raw=True)

        for name, cb in (("start", self._srv_start), ("stop", self._srv_stop),
                         ("reset", self._srv_reset), ("reload", self._srv_reload)):
            self.create_service(Trigger, f"~/{name}", cb)

        self._set_period(p["rate_hz"])
        self._loop = ControlLoop(self, p["rate_hz"], self._tick)
        self.control_loops = (self._loop,)
        self._report_timer = self.create_timer(1.0, self._report,
                                               clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._jump = self.get_clock().create_jump_callback(
            JumpThreshold(min_forward=None, min_backward=Duration(nanoseconds=-1),
                          on_clock_change=False),
            post_callback=self._on_jump)

        if p["model_path"]:
            ok, message = self._load(p["model_path"])
            _log_result(self._log, ok, message)
        else:
            self._log.warning("no model_path set: set it and call /ccdmp/reload")
        if self.model is not None and p["autostart"]:
            self._begin_waiting()

    # ------------------------------------------------------------------ model and runs
    def _set_period(self, rate_hz: float) -> None:
        self._period_s = 1.0 / rate_hz
        self._late_ns = int(1.5e9 / rate_hz)

    def _load(self, path: str):
        """Load ``path``; on failure keep the current model. Returns (ok, one-line message)."""
        try:
            model, use_topic = load_run_model(path, self.params["leader_source"])
        except CCDMPError as exc:
            keep = "keeping the running model" if self.model is not None else "no model loaded"
            return False, f"cannot load {path!r} ({keep}): {first_line(exc)}"
        self.model = model
        self._use_topic = use_topic
        self._model_path_loaded = path
        src = f"topic {self.params['leader_topic']}" if use_topic else "the model's primitive"
        return True, f"loaded {path} (mode {model.mode}, leader from {src})"

    def _begin_waiting(self) -> None:
        self.state = WAITING
        self._last_tick_ns = None

    def _waiting_for(self, now_ns: int) -> str | None:
        """Return what a waiting run still needs, or None when it can begin."""
        if self.model is None:
            return "a model"
        if self._use_topic and (self._leader_arrival_ns is None
                                or now_ns - self._leader_arrival_ns > self._stale_ns):
            return f"a leader pose on {self.params['leader_topic']}"
        if self._follower_sub is not None and not self._have_follower:
            return f"the follower's pose on {self.params['follower_state_topic']}"
        if self.params["wait_for_subscriber"] and self._goal_pub.get_subscription_count() == 0:
            return f"a subscriber of {self.params['goal_topic']}"
        return None

    def _begin_run(self, t: float) -> None:
        m = self.model
        m.reset(t, follower_start=self._follower.copy() if self._have_follower else None,
                leader_pose=self._leader.copy() if self._use_topic else None)
        # from the run's first instant: no ramp at the beginning
        m.set_temporal_factor_ratio(self.params["temporal_factor_ratio"], t, ramp_s=0.0)
        m.set_amplitude_scale(self.params["amplitude_scale"], t)
        self.state = RUNNING
        self.stats.runs += 1
        self._log.info(f"run {self.stats.runs} started at t = {t:.3f} s")

    # ------------------------------------------------------------------ control loop
    def _tick(self) -> None:
        c0 = time.perf_counter()
        now_ns = self.get_clock().now().nanoseconds
        stats = self.stats
        last = self._last_tick_ns
        self._last_tick_ns = now_ns
        stats.ticks += 1
        if last is not None and now_ns - last > self._late_ns:
            stats.late_ticks += 1
            gap = (now_ns - last) * 1e-9
            if gap > stats.max_gap_s:
                stats.max_gap_s = gap
        if self.state is not RUNNING and not self._tick_not_running(now_ns):
            return
        t = now_ns * 1e-9
        if self._use_topic and now_ns - self._leader_arrival_ns > self._stale_ns:
            self.model.pause(t)
            self.state = PAUSED
            stats.stale_pauses += 1
            return
        try:
            pose, _twist = self.model.step(t, self._leader if self._use_topic else None)
        except Exception as exc:  # noqa: B902 - a model failure must not kill the node
            self.state = IDLE
            self._log.error(f"model step failed, run ended: {type(exc).__name__}: {exc}")
            return
        self._goal_pub.publish(self._goal_enc.encode_ns(pose, now_ns))
        self._phase_pub.publish(self._phase_enc.encode(self.model.phase))
        stats.goals += 1
        dt = time.perf_counter() - c0
        if dt > self._period_s:
            stats.overruns += 1
            if dt > stats.max_callback_s:
                stats.max_callback_s = dt

    def _tick_not_running(self, now_ns: int) -> bool:
        """Slow path: begin a waiting run, resume a paused one. True if it now runs."""
        if self.state is WAITING:
            need = self._waiting_for(now_ns)
            if need is not None:
                self._throttle.warn("waiting", f"waiting for {need} to start the run")
                return False
            try:
                self._begin_run(now_ns * 1e-9)
            except Exception as exc:  # noqa: B902 - a model failure must not kill the node
                self.state = IDLE
                self._log.error(f"cannot start the run: {type(exc).__name__}: {exc}")
                return False
            return True
        if self.state is PAUSED:
            if now_ns - self._leader_arrival_ns <= self._stale_ns:
                self.model.resume(now_ns * 1e-9)
                self.state = RUNNING
                self._log.info("leader fresh again: run resumed")
                return True
            self._throttle.warn(
                "stale", f"leader on {self.params['leader_topic']} is stale (no pose for "
                f"over {self.params['stale_timeout_s']:g} s): goals paused")
        return False

    def _report(self) -> None:
        message = self.stats.overrun_report(self._reported, self.params["rate_hz"])
        if message is not None:
            self._throttle.warn("overrun", message)
        self._reported = self.stats.copy()

    # ------------------------------------------------------------------ subscriptions
    def _on_leader(self, raw: bytes) -> None:
        # serialized messages (msg_adapters.cdr): a fraction of the cost of message objects
        _stamp, kind, reason = accept_pose_stamped(raw, self._leader_scratch, self._frame_bytes)
        if kind is not None:
            self.stats.dropped_leader += 1
            self._throttle.warn(f"leader_{kind}", f"dropped a leader pose: {reason}")
            return
        self._leader[:] = self._leader_scratch
        self._leader_arrival_ns = self.get_clock().now().nanoseconds
        self.stats.leader_msgs += 1

    def _on_follower(self, raw: bytes) -> None:
        _stamp, kind, reason = accept_pose_stamped(raw, self._follower_scratch, self._frame_bytes)
        if kind is not None:
            self._throttle.warn(f"follower_{kind}", f"dropped a follower state pose: {reason}")
            return
        self._follower[:] = self._follower_scratch
        self._have_follower = True

    def _on_jump(self, info) -> None:
        self._leader_arrival_ns = None
        self._have_follower = False
        self._last_tick_ns = None
        if self.state in ACTIVE:
            self._log.warning("ROS clock jumped back: the run restarts")
            self._begin_waiting()
        elif self.state is STOPPED:
            self.state = IDLE

    # ------------------------------------------------------------------ parameters
    def _on_params(self, changed) -> None:
        t = ros_now_s(self)
        if "rate_hz" in changed:
            self._set_period(changed["rate_hz"])
            self._loop.set_rate(changed["rate_hz"])
            self._last_tick_ns = None
        if "stale_timeout_s" in changed:
            self._stale_ns = int(changed["stale_timeout_s"] * 1e9)
        if "world_frame" in changed:
            self._frame = changed["world_frame"]
            self._frame_bytes = self._frame.encode()
            self._goal_enc = PoseStampedEncoder(self._frame)
        active = self.model is not None and self.state in (RUNNING, PAUSED, STOPPED)
        try:
            if "temporal_factor_ratio" in changed and active:
                self.model.set_temporal_factor_ratio(changed["temporal_factor_ratio"], t)
            if "amplitude_scale" in changed and active:
                self.model.set_amplitude_scale(changed["amplitude_scale"], t)
        except CCDMPError as exc:
            self._log.error(f"parameter change not applied to the model: {exc}")

    # ------------------------------------------------------------------ services
    def _srv_start(self, request, response):
        if self.model is None:
            response.success = False
            response.message = "no model loaded: set model_path and call /ccdmp/reload"
        elif self.state in ACTIVE:
            response.success = True
            response.message = f"already {self.state.value}"
        elif self.state is STOPPED:
            t = ros_now_s(self)
            self.model.resume(t)
            self.state = RUNNING
            self._last_tick_ns = None
            response.success = True
            response.message = f"resumed at t = {t:.3f} s"
        else:
            self._begin_waiting()
            need = self._waiting_for(self.get_clock().now().nanoseconds)
            response.success = True
            response.message = "started" + (f", waiting for {need}" if need else "")
        return response

    def _srv_stop(self, request, response):
        if self.state in (RUNNING, PAUSED):
            if self.state is RUNNING:
                self.model.pause(ros_now_s(self))
            self.state = STOPPED
            response.message = "stopped: /ccdmp/start resumes, /ccdmp/reset starts over"
        elif self.state is WAITING:
            self.state = IDLE
            response.message = "stopped before the run began"
        else:
            response.message = f"not running ({self.state.value})"
        response.success = True
        return response

    def _srv_reset(self, request, response):
        if self.state in ACTIVE:
            self._begin_waiting()
            response.message = "reset: a new run starts from the beginning"
        else:
            self.state = IDLE
            response.message = "reset: /ccdmp/start begins from the beginning"
        response.success = True
        return response

    def _srv_reload(self, request, response):
        path = self.params["model_path"]
        if not path:
            response.success = False
            response.message = "model_path is empty: set it to a model file first"
            return response
        was_active = self.state in ACTIVE
        ok, message = self._load(path)
        response.success = ok
        if ok:
            if was_active or (self.state is IDLE and self.params["autostart"]):
                self._begin_waiting()
                message += "; run restarts"
            else:
                self.state = IDLE
        response.message = message
        _log_result(self._log, ok, message)
        return response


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
