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
A run of the follower with the robot in the loop, without rclpy: :class:`FollowerRun`.

The ``ccdmp`` node's logic: it feeds a run the leader's and the robot's poses as they arrive, asks
it for a goal each control tick, and forwards starts, stops, resets and models; the run decides
what happens. Times are ROS times in integer nanoseconds (``now_ns``), as the node's clock gives
them; the model steps on seconds.

States
------
``idle`` -> ``waiting`` (for a model, a fresh leader, a fresh robot pose when the robot's pose
topic is set, the goal frame, a goal subscriber) -> ``running``, with ``holding`` (phase
stopping: the robot is more than ``phase_stop_distance_m`` behind its goal and the follower's
clock slows, :func:`hold_factor`) and ``reached`` (the follower within the goal tolerances of its
local goal in the leader's frame; it goes on following the leader there) -> ``paused`` while the
leader or the robot's pose is stale, and back; ``stopped`` after a stop; ``aborted: <reason>``
when the robot is farther than ``max_tracking_error_m`` from its goal. A run paused longer than
``max_pause_s`` does not resume mid-motion: it starts over (from the robot's pose when it is
known, else from the last goal), as after a reset.

Run-time goals
--------------
``leader_goal`` moves the goal (or a periodic leader's anchor) of the model's own leader primitive,
``local_goal_offset`` adds an offset (in the leader's frame) to the follower's learned local goal (or
anchor). Set before a run they apply from its start; during one they are ramped over
:data:`GOAL_RAMP_S`, in steps of :data:`GOAL_RAMP_STEP_S` (moving a goal rescales the primitive's
forcing table, 0.3 ms for 30 basis functions: not every tick of a fast loop), so the goal never steps.

Goals
-----
Each tick's CCDMP pose is the target of a :class:`ccdmp_ros.core.limits.GoalLimiter` whose tick is
at most :data:`ccdmp_ros.core.limits.MAX_TICK_PERIODS` nominal periods long: after a stall of the
process the goal catches up within the limits instead of jumping.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_freshness import LeaderDelay

__all__ = ["RunState", "ACTIVE", "STEPPING", "RunStats", "RunSettings", "FollowerRun", "state_text", "hold_factor",
           "HOLD_TEXT_REFRESH_S", "GOAL_RAMP_S", "GOAL_RAMP_STEP_S", "GoalRamp"]


class RunState(enum.Enum):
    """The run states; ``.value`` is the name used in messages and the README."""

    IDLE = "idle"
    WAITING = "waiting"
    RUNNING = "running"
    PAUSED = "paused"
    STOPPED = "stopped"
    HOLDING = "holding"
    REACHED = "reached"
    ABORTED = "aborted"


#: States in which the run steps and publishes goals.
STEPPING = (RunState.RUNNING, RunState.HOLDING, RunState.REACHED)
#: States with a run in progress (a reset or reload restarts it).
ACTIVE = STEPPING + (RunState.PAUSED, RunState.WAITING)
#: s: how often the text of ``holding (robot N mm behind)`` may change.
HOLD_TEXT_REFRESH_S = 0.25
#: s: a run-time goal change (``leader_goal``, ``local_goal_offset``) moves the goal over this long.
GOAL_RAMP_S = 0.5
#: s: the ramp's steps.
GOAL_RAMP_STEP_S = 0.02


def state_text(state: RunState, reason: str | None = None) -> str:
    """
    Return the text of the ``~/state`` topic.

    ``"running"``, ``"waiting for a leader pose on /ccdmp/leader_pose"``, ``"holding (robot 120 mm
    behind)"``, ``"aborted: <reason>"``; the reasons of the other states are in the diagnostics and the log.
    """
    if reason and state is RunState.WAITING:
        return f"waiting for {reason}"
    if reason and state is RunState.HOLDING:
        return f"holding ({reason})"
    if state is RunState.ABORTED:
        return f"aborted: {reason or 'no reason given'}"
    return state.value


def hold_factor(error_m: float, distance_m: float) -> float:
    """
    Return the phase-stopping factor of the follower's clock for a tracking error ``error_m``.

    ``k(e) = (1 - (e / 2d)^2)^2`` for ``e < 2d``, else 0, with ``d = distance_m`` (> 0): 1 at no error,
    0.56 at ``e = d``, and 0 with zero slope from ``2d`` on. Ijspeert et al. (2013, Sec. 2.1.5) slow the
    canonical system by ``1 / (1 + alpha e^2)``, which never stops it: a held robot's goal creeps on
    (as ``e^(1/3)`` over time) while the error grows. This law has the same shape near 0 and stops the
    clock once the robot is ``2d`` behind, so a held arm's goal waits within ``2d`` of it.
    """
    x = error_m / (2.0 * distance_m)
    if not x < 1.0:
        return 0.0
    return (1.0 - x * x) ** 2


@dataclasses.dataclass(slots=True)
class RunStats:
    """Counters of a run (read by the tests and the node's 1 Hz report; never reset, but the two maxima per report)."""

    ticks: int = 0  #: control-loop ticks
    goals: int = 0  #: goals given out
    leader_msgs: int = 0  #: leader poses accepted
    overruns: int = 0  #: ticks whose callback took longer than a period
    late_ticks: int = 0  #: gaps between ticks over 1.5 periods (ROS time) while a run is active
    max_callback_s: float = 0.0  #: the longest overrunning callback since the last report
    max_gap_s: float = 0.0  #: the longest late gap since the last report
    stale_pauses: int = 0  #: runs paused by a stale leader
    robot_pauses: int = 0  #: runs paused by a stale robot pose
    dropped_leader: int = 0  #: leader poses refused (NaN, zero quaternion, frame, bytes)
    dropped_robot: int = 0  #: robot poses refused
    runs: int = 0  #: runs begun
    restarts: int = 0  #: runs started over after a pause longer than max_pause_s
    aborts: int = 0  #: runs aborted (tracking error)

    def copy(self) -> RunStats:
        """Return a copy: the counters at the last report."""
        return dataclasses.replace(self)

    def start_report_window(self) -> None:
        """Begin a new report interval: the longest gap and callback count from now on."""
        self.max_callback_s = 0.0
        self.max_gap_s = 0.0

    def overrun_report(self, before: RunStats, rate_hz: float) -> str | None:
        """Return the warning about overruns and late ticks since ``before``, or None if there were none."""
        if self.overruns <= before.overruns and self.late_ticks <= before.late_ticks:
            return None
        return (f"control loop at {rate_hz:g} Hz: {self.overruns - before.overruns} overruns "
                f"(longest callback {self.max_callback_s * 1e3:.2f} ms), "
                f"{self.late_ticks - before.late_ticks} late ticks (longest gap "
                f"{self.max_gap_s * 1e3:.1f} ms) since the last report")


@dataclasses.dataclass(slots=True)
class RunSettings:
    """
    What a run is told by the node's parameters, under their names (SI units; 0 turns a limit off).

    ``follower_state_topic`` is the robot's pose topic, empty when there is none; it and ``leader_topic``
    and ``goal_topic`` name the streams in messages.
    """

    rate_hz: float = 100.0
    stale_timeout_s: float = 0.5
    leader_topic: str = "ccdmp/leader_pose"
    goal_topic: str = "~/follower_goal"
    follower_state_topic: str = ""
    follower_state_timeout_s: float = 0.5
    phase_stop_distance_m: float = 0.0
    max_tracking_error_m: float = 0.0
    goal_tolerance_m: float = 0.01
    goal_tolerance_deg: float = 5.0
    max_pause_s: float = 10.0
    wait_for_subscriber: bool = True
    temporal_factor_ratio: float = 1.0
    amplitude_scale: float = 1.0


class GoalRamp:
    """
    A run-time goal moved to a new value over :data:`GOAL_RAMP_S`, in steps (see the module docstring).

    Parameters
    ----------
    value : array (3,)
        Where it is now (a leader goal position, a local goal offset).
    apply : callable(ndarray (3,))
        Puts a value into the model (:meth:`CCDMP.set_leader_goal`, :meth:`CCDMP.set_local_goal_offset`).

    """

    def __init__(self, value, apply) -> None:
        self.apply = apply
        self.current = np.array(value, dtype=float)
        self._ramp = None  # (from, to, t0)
        self._stepped = -math.inf

    def aim(self, value, t: float | None) -> None:
        """Aim at ``value`` (3,): at once when ``t`` is None (before a run), else ramped from ``t`` on."""
        target = np.array(value, dtype=float)
        if t is None:
            self._ramp = None
            self._apply(target)
        elif not np.array_equal(target, self._ramp[1] if self._ramp else self.current):
            self._ramp = (self.current.copy(), target, t)
            self._stepped = -math.inf

    @property
    def ramping(self) -> bool:
        """Whether a ramp is under way."""
        return self._ramp is not None

    def update(self, t: float) -> None:
        """Move the value along the ramp at ``t`` (at most every :data:`GOAL_RAMP_STEP_S`)."""
        start, target, t0 = self._ramp
        share = (t - t0) / GOAL_RAMP_S
        if share >= 1.0:
            self._ramp = None
            self._apply(target)
        elif t - self._stepped >= GOAL_RAMP_STEP_S:
            self._stepped = t
            self._apply(start + max(share, 0.0) * (target - start))

    def _apply(self, value) -> None:
        self.current = np.array(value, dtype=float)
        self.apply(self.current)


def _finite(pose: list, twist: list) -> bool:
    """Whether a pose and twist are finite, their squares too (1 us: every tick)."""
    x, y, z, qx, qy, qz, qw = pose
    vx, vy, vz, wx, wy, wz = twist
    return math.isfinite(x * x + y * y + z * z + qx * qx + qy * qy + qz * qz + qw * qw
                         + vx * vx + vy * vy + vz * vz + wx * wx + wy * wy + wz * wz)


def _quiet(*_args) -> None:
    """Do nothing: the default of the run's hooks."""


class FollowerRun:
    """
    The ccdmp node's run: states, model swap, staleness, pause and resume, the robot in the loop.

    Parameters
    ----------
    settings : RunSettings
    limiter : GoalLimiter
        Bounds the goals (the node's limits).
    on_state : callable(text), optional
        Called with the new ``~/state`` text whenever it changes.
    on_event : callable(level, key, text), optional
        Log lines: ``level`` ``info``, ``warn`` (``key`` names a throttled warning) or ``error``.
    on_run_begun : callable(follower_start, leader_pose, t), optional
        A run began at ``t`` (s): the node publishes its planned path.

    Attributes
    ----------
    state : RunState
    reason : str or None
        Why the run is in its state (waiting for what, paused, aborted, holding how far behind).
    model : CCDMP or None
    stats : RunStats
    goal, twist : ndarray (7,), ndarray (6,)
        The last goal given out and its twist (world frame; the limiter's arrays).
    readers : callable() -> int
        The goal topic's subscribers (the node's publisher).
    frame_problem : str or None
        What the goal frame still needs (its tf2 pose), or None when it is known.

    """

    def __init__(self, settings: RunSettings, limiter, on_state=_quiet, on_event=_quiet, on_run_begun=_quiet):
        self.settings = settings
        self.limiter = limiter
        self.on_state, self.on_event, self.on_run_begun = on_state, on_event, on_run_begun
        self.state = RunState.IDLE
        self.reason = None
        self._text = None
        self.model = None
        self.use_topic = True
        self.model_path = None
        self.stats = RunStats()
        self.readers = lambda: 1
        self.frame_problem = None
        self.goal, self.twist = limiter.pose, limiter.twist
        self.leader = np.zeros(7)
        self.leader_arrival_ns = None
        self.leader_delay = LeaderDelay(int(settings.stale_timeout_s * 1e9))
        self.robot = np.zeros(7)
        self.robot_arrival_ns = None
        self._reached = False
        self._paused_ns = None
        self._hold_text_ns = None
        self._last_tick_ns = None
        self.leader_goal = None  # the leader_goal asked for (3,), None: the model's
        self.local_goal_offset = np.zeros(3)
        self._leader_ramp = self._follower_ramp = None
        self._learned_leader_goal = None
        self.configure()
        self._publish_state()

    # ------------------------------------------------------------------ settings
    def configure(self, **changes) -> None:
        """Take new settings (RunSettings field names); the derived periods and timeouts follow."""
        s = self.settings
        for name, value in changes.items():
            setattr(s, name, value)
        self.period_s = 1.0 / s.rate_hz
        self._late_ns = int(1.5e9 / s.rate_hz)
        self._stale_ns = int(s.stale_timeout_s * 1e9)
        self.leader_delay.stale_ns = self._stale_ns
        self._robot_stale_ns = int(s.follower_state_timeout_s * 1e9)
        self._max_pause_ns = int(s.max_pause_s * 1e9) if s.max_pause_s > 0 else None
        self._tolerance_rad = math.radians(s.goal_tolerance_deg)
        if "rate_hz" in changes:
            self._last_tick_ns = None
        if "phase_stop_distance_m" in changes and not s.phase_stop_distance_m and self._stepping():
            self.model.set_phase_stop(1.0, self.model.clock.time)  # turned off: not held any more
            if self.state is RunState.HOLDING:
                self._set_state(RunState.REACHED if self._reached else RunState.RUNNING)

    def set_temporal_factor_ratio(self, ratio: float, t: float) -> None:
        """Set the follower/leader temporal factor ratio from ``t`` on (ramped during a run)."""
        self.settings.temporal_factor_ratio = ratio
        if self._has_run():
            self.model.set_temporal_factor_ratio(ratio, t)

    def set_amplitude_scale(self, scale: float, t: float) -> None:
        """Set the periodic follower's amplitude scale from ``t`` on (ramped during a run)."""
        self.settings.amplitude_scale = scale
        if self._has_run():
            self.model.set_amplitude_scale(scale, t)

    def set_leader_goal(self, position, t: float | None = None) -> None:
        """
        Move the goal of the model's own leader primitive to ``position`` (3,), None: the learned one.

        Ramped from ``t`` during a run; the next run starts with it. Raises CCDMPError when the run's
        leader is observed (it comes from the topic: it has no goal to move).
        """
        problem = self.leader_goal_problem(self.use_topic) if position is not None and self.model is not None else None
        if problem is not None:
            raise CCDMPError(problem)
        self.leader_goal = None if position is None else np.array(position, dtype=float)
        if self._leader_ramp is not None:
            target = self._learned_leader_goal if self.leader_goal is None else self.leader_goal
            self._leader_ramp.aim(target, t if self._has_run() else None)

    def leader_goal_problem(self, use_topic: bool) -> str | None:
        """Why a ``leader_goal`` cannot apply to a model whose leader comes from the topic (``use_topic``), or None."""
        if not use_topic:
            return None
        return (f"leader_goal moves the model's own leader primitive; this run's leader comes from "
                f"{self.settings.leader_topic} (leader_source)")

    def set_local_goal_offset(self, offset, t: float | None = None) -> None:
        """Add ``offset`` (3, m, in the leader's frame) to the follower's learned local goal (ramped during a run)."""
        self.local_goal_offset = np.array(offset, dtype=float)
        if self._follower_ramp is not None:
            self._follower_ramp.aim(self.local_goal_offset, t if self._has_run() else None)

    def _has_run(self) -> bool:
        return self.model is not None and self.state in STEPPING + (RunState.PAUSED, RunState.STOPPED)

    def _stepping(self) -> bool:
        return self.model is not None and self.state in STEPPING

    # ------------------------------------------------------------------ inputs
    def take_leader(self, pose, now_ns: int, stamp_ns: int) -> None:
        """Take a leader pose (7, world frame, checked) that arrived at ``now_ns`` stamped ``stamp_ns``."""
        self.leader[:] = pose
        # a pose that waited in a queue counts as having arrived that much earlier: stale if late
        self.leader_arrival_ns = self.leader_delay.effective_arrival_ns(now_ns, stamp_ns)
        self.stats.leader_msgs += 1

    def take_robot(self, pose, now_ns: int) -> None:
        """Take the robot's (the follower's) pose (7, world frame, checked) that arrived at ``now_ns``."""
        self.robot[:] = pose
        self.robot_arrival_ns = now_ns

    def leader_stale(self, now_ns: int) -> bool:
        """Whether the leader is stale (never seen, or its last pose older than the timeout)."""
        return self.leader_arrival_ns is None or now_ns - self.leader_arrival_ns > self._stale_ns

    def robot_age_s(self, now_ns: int) -> float | None:
        """Seconds since the robot's last pose, None if none came."""
        return None if self.robot_arrival_ns is None else (now_ns - self.robot_arrival_ns) * 1e-9

    def _robot_stale(self, now_ns: int) -> bool:
        return (bool(self.settings.follower_state_topic)
                and (self.robot_arrival_ns is None or now_ns - self.robot_arrival_ns > self._robot_stale_ns))

    def _stale_reason(self, now_ns: int) -> str | None:
        """Why a run cannot step now (a stale leader, a stale robot pose), or None."""
        s = self.settings
        if self.use_topic and self.leader_stale(now_ns):
            delay = self.leader_delay
            late = delay.delay_ns * 1e-9
            # late: new poses that waited in a queue; a pose republished unchanged is a partner gone silent
            return (f"leader on {s.leader_topic} stale (no pose for over {s.stale_timeout_s:g} s"
                    + (f"; its poses arrive {late:.2f} s late)" if late > 0.05 and not delay.held else ")"))
        if self._robot_stale(now_ns):
            return (f"robot pose on {s.follower_state_topic} stale (none for over {s.follower_state_timeout_s:g} s): "
                    f"the robot is not heard, no goal is sent")
        return None

    # ------------------------------------------------------------------ states
    def _set_state(self, state: RunState, reason: str | None = None) -> None:
        self.state = state
        self.reason = reason
        self._publish_state()

    def _publish_state(self) -> None:
        text = state_text(self.state, self.reason)
        if text != self._text:
            self._text = text
            self.on_state(text)

    @property
    def text(self) -> str:
        """Return the ``~/state`` text."""
        return self._text

    def waiting_for(self, now_ns: int) -> str | None:
        """Return what a waiting run still needs, or None when it can begin."""
        s = self.settings
        if self.model is None:
            return "a model"
        if self.use_topic and self.leader_stale(now_ns):
            return f"a leader pose on {s.leader_topic}"
        if s.follower_state_topic and self.robot_arrival_ns is None:
            return f"the robot's pose on {s.follower_state_topic}"
        if self._robot_stale(now_ns):
            return (f"a fresh robot pose on {s.follower_state_topic} "
                    f"(the last is {self.robot_age_s(now_ns):.1f} s old, "
                    f"follower_state_timeout_s {s.follower_state_timeout_s:g})")
        if self.frame_problem:
            return self.frame_problem
        if s.wait_for_subscriber and self.readers() == 0:
            return f"a subscriber of {s.goal_topic}"
        return None

    def begin_waiting(self, now_ns: int) -> None:
        """Make a new run wait for what it needs (a start, a reset, a reload, a clock jump)."""
        self._set_state(RunState.WAITING, self.waiting_for(now_ns))
        self._last_tick_ns = None
        self.limiter.hold()

    def _begin_run(self, t: float) -> None:
        m = self.model
        from_robot = bool(self.settings.follower_state_topic)
        start = self.robot.copy() if from_robot else None
        if start is None and self.limiter.has_goal and m.follower.kind == "discrete":
            # where the robot was sent last: a new approach from there (restarted at the goal, it stays)
            start = self.limiter.pose.copy()
        leader = self.leader.copy() if self.use_topic else None
        m.reset(t, follower_start=start, leader_pose=leader)
        # from the run's first instant: no ramp at the beginning
        m.set_temporal_factor_ratio(self.settings.temporal_factor_ratio, t, ramp_s=0.0)
        m.set_amplitude_scale(self.settings.amplitude_scale, t, ramp_s=0.0)
        if from_robot:
            self.limiter.clear()  # the run begins where the robot is
        else:
            self.limiter.hold()  # from the last goal, if any (where a discrete run begins), within the limits
        self._reached = False
        self._set_state(RunState.RUNNING)
        self.stats.runs += 1
        self.on_run_begun(start, leader, t)
        self.on_event("info", None, f"run {self.stats.runs} started at t = {t:.3f} s"
                      + (" from the robot's pose" if from_robot else ""))

    def _end(self, state: RunState, reason: str) -> None:
        """End the run (a model failure: idle; a tracking error: aborted); no goal until a start."""
        self._set_state(state, reason)
        self.limiter.hold()
        self.on_event("error", None, state_text(state, reason))

    # ------------------------------------------------------------------ control tick
    def tick(self, now_ns: int) -> bool:
        """
        Run one control tick at ``now_ns``: True when a goal is given out (:attr:`goal`, :attr:`twist`).

        The model's phase (``model.phase``) is the tick's too.
        """
        self._count_tick(now_ns)
        if self.state not in STEPPING and not self._slow_path(now_ns):
            return False
        t = now_ns * 1e-9
        why = self._stale_reason(now_ns)
        if why is not None:
            self._pause(t, now_ns, why)
            return False
        if not self._follow_robot(t, now_ns):
            return False
        for ramp in (self._leader_ramp, self._follower_ramp):
            if ramp is not None and ramp.ramping:
                ramp.update(t)
        try:
            pose, twist = self.model.step(t, self.leader if self.use_topic else None)
            # a goal that is not finite is never given out (squares overflow beyond 1e154 m too)
            if not _finite(pose.tolist(), twist.tolist()):
                raise CCDMPError("the follower's pose or twist is not finite")
        except Exception as exc:  # noqa: B902 - a model failure must not end the node
            self._end(RunState.IDLE, f"model step failed, run ended: {type(exc).__name__}: {exc}")
            return False
        self.limiter.tick(pose, twist, now_ns, self.period_s)
        self._check_reached()
        self.stats.goals += 1
        return True

    def _count_tick(self, now_ns: int) -> None:
        stats = self.stats
        last = self._last_tick_ns
        self._last_tick_ns = now_ns
        stats.ticks += 1
        # late ticks count while a run is active: a node without one has no deadline to miss
        if last is not None and now_ns - last > self._late_ns and self.state in ACTIVE:
            stats.late_ticks += 1
            gap = (now_ns - last) * 1e-9
            if gap > stats.max_gap_s:
                stats.max_gap_s = gap

    def _pause(self, t: float, now_ns: int, why: str) -> None:
        """Pause the run, the goal at rest: the leader or the robot's pose went stale."""
        self.model.pause(t)
        self.limiter.hold()
        self._paused_ns = now_ns
        self._set_state(RunState.PAUSED, why)
        if why.startswith("leader"):
            self.stats.stale_pauses += 1
        else:
            self.stats.robot_pauses += 1

    def _slow_path(self, now_ns: int) -> bool:
        """Begin a waiting run, resume a paused one (or start it over). True if it now steps."""
        if self.state is RunState.WAITING:
            need = self.waiting_for(now_ns)
            if need is not None:
                if need != self.reason:
                    self._set_state(RunState.WAITING, need)
                self.on_event("warn", "waiting", f"waiting for {need} to start the run")
                return False
            try:
                self._begin_run(now_ns * 1e-9)
            except Exception as exc:  # noqa: B902 - a model failure must not end the node
                self._end(RunState.IDLE, f"cannot start the run: {type(exc).__name__}: {exc}")
                return False
            return True
        if self.state is RunState.PAUSED:
            why = self._stale_reason(now_ns)
            if why is not None:
                self.on_event("warn", "stale", f"{why}: goals paused")
                return False
            return self._resume_or_start_over(now_ns)
        return False

    def _resume_or_start_over(self, now_ns: int) -> bool:
        paused_s = (now_ns - self._paused_ns) * 1e-9
        limit = self._max_pause_ns
        if limit is not None and now_ns - self._paused_ns > limit:
            self.stats.restarts += 1
            where = "the robot's pose" if self.settings.follower_state_topic else "the last goal"
            self.on_event("warn", None, f"paused {paused_s:.1f} s, over max_pause_s {self.settings.max_pause_s:g} s: "
                                        f"the run starts over from {where}, not mid-motion")
            self.begin_waiting(now_ns)
            return self._slow_path(now_ns)
        self.model.resume(now_ns * 1e-9)
        self._set_state(RunState.REACHED if self._reached else RunState.RUNNING)
        self.on_event("info", None, f"fresh again after {paused_s:.2f} s: run resumed")
        return True

    def _follow_robot(self, t: float, now_ns: int) -> bool:
        """
        Put the robot in the loop: abort on a tracking error over the limit, else phase stopping.

        The tracking error is the distance from the last goal given out to the robot's latest
        pose. False when the run was aborted.
        """
        s = self.settings
        if not s.follower_state_topic or not self.limiter.has_goal:
            return True
        e = float(np.linalg.norm(self.limiter.pose[:3] - self.robot[:3]))
        if s.max_tracking_error_m and e > s.max_tracking_error_m:
            self.stats.aborts += 1
            self._end(RunState.ABORTED, f"the robot is {e * 1e3:.0f} mm from its goal, over max_tracking_error_m "
                                        f"{s.max_tracking_error_m:g} m (held, blocked or not following)")
            return False
        d = s.phase_stop_distance_m
        if not d:
            return True
        k = hold_factor(e, d)
        self.model.set_phase_stop(k, t, whole_clock=not self.use_topic)
        if e > d:
            refresh = self._hold_text_ns is None or now_ns - self._hold_text_ns > HOLD_TEXT_REFRESH_S * 1e9
            if self.state is not RunState.HOLDING or refresh:
                self._hold_text_ns = now_ns
                self._set_state(RunState.HOLDING, f"robot {e * 1e3:.0f} mm behind")
        elif self.state is RunState.HOLDING:
            self._hold_text_ns = None
            self._set_state(RunState.REACHED if self._reached else RunState.RUNNING)
        return True

    def _check_reached(self) -> None:
        """``reached`` once the follower (the robot, or else the goal) is within the tolerances of its local goal."""
        if self._reached:
            return
        s = self.settings
        follower = self.robot if s.follower_state_topic else self.limiter.pose
        error = self.model.local_goal_error(follower)
        if error is None or error[0] > s.goal_tolerance_m or error[1] > self._tolerance_rad:
            return
        self._reached = True
        if self.state is RunState.RUNNING:
            self._set_state(RunState.REACHED)
        self.on_event("info", None, f"reached the local goal: {error[0] * 1e3:.1f} mm, "
                                    f"{math.degrees(error[1]):.1f} deg from it in the leader's frame")

    # ------------------------------------------------------------------ commands
    def start(self, now_ns: int) -> tuple[bool, str]:
        """``~/start``: begin a run, or resume a stopped one where it stopped. ``(success, message)``."""
        if self.model is None:
            return False, "no model loaded: set model_path and call ~/reload"
        if self.state in ACTIVE:
            return True, f"already {self.state.value}"
        if self.state is RunState.STOPPED:
            t = now_ns * 1e-9
            self.model.resume(t)
            self._set_state(RunState.REACHED if self._reached else RunState.RUNNING)
            self._last_tick_ns = None
            return True, f"resumed at t = {t:.3f} s"
        self.begin_waiting(now_ns)
        need = self.waiting_for(now_ns)
        return True, "started" + (f", waiting for {need}" if need else "")

    def stop(self, now_ns: int) -> str:
        """``~/stop``: hold a run where it is (``~/start`` resumes it). Returns the message."""
        if self.state in STEPPING or self.state is RunState.PAUSED:
            if self.state in STEPPING:
                self.model.pause(now_ns * 1e-9)
            self.limiter.hold()
            self._set_state(RunState.STOPPED, "by ~/stop: ~/start resumes, ~/reset starts over")
            return "stopped: ~/start resumes, ~/reset starts over"
        if self.state is RunState.WAITING:
            self._set_state(RunState.IDLE)
            return "stopped before the run began"
        return f"not running ({self.state.value})"

    def reset(self, now_ns: int) -> str:
        """``~/reset``: discard the run; an active one starts over at once. Returns the message."""
        if self.state in ACTIVE:
            self.begin_waiting(now_ns)
            return "reset: a new run starts from the beginning"
        self._set_state(RunState.IDLE)
        return "reset: ~/start begins from the beginning"

    def install(self, model, use_topic: bool, path: str | None, now_ns: int, autostart: bool) -> bool:
        """
        Make a prepared model the run's; True when a run (re)starts with it.

        An active run restarts with the new model; an idle node starts one when ``autostart``. The
        run-time goals asked for apply to it from the start (a ``leader_goal`` with a leader from the
        topic is the caller's to refuse: :meth:`set_leader_goal`).
        """
        was_active = self.state in ACTIVE
        self.model, self.use_topic, self.model_path = model, use_topic, path
        # the learned goals, then the run-time ones asked for, from the start
        self._leader_ramp = None
        if not use_topic:
            self._learned_leader_goal = model.leader.primitive.goal_pose()[:3].copy()
            self._leader_ramp = GoalRamp(self._learned_leader_goal, model.set_leader_goal)
            if self.leader_goal is not None:
                self._leader_ramp.aim(self.leader_goal, None)
        self._follower_ramp = GoalRamp(np.zeros(3), model.set_local_goal_offset)
        if self.local_goal_offset.any():
            self._follower_ramp.aim(self.local_goal_offset, None)
        if was_active or (autostart and self.state in (RunState.IDLE, RunState.ABORTED)):
            self.begin_waiting(now_ns)
            return True
        self._set_state(RunState.IDLE)
        return False

    def clock_jumped(self) -> None:
        """Forget the poses after a backward jump of the ROS clock (a restarted simulation); an active run restarts."""
        self.leader_arrival_ns = None
        self.leader_delay.reset()
        self.robot_arrival_ns = None
        self._last_tick_ns = None
        if self.state in ACTIVE:
            self.on_event("warn", None, "ROS clock jumped back: the run restarts")
            self.begin_waiting(0)
        elif self.state is RunState.STOPPED:
            self._set_state(RunState.IDLE)
