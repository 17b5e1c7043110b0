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
The ``ccdmp`` node's runs, without rclpy: run states, counters, and loading a model for a run.

:class:`RunState` are the states of :mod:`ccdmp_ros.nodes.ccdmp_node` (``idle`` -> ``waiting`` ->
``running`` <-> ``paused``; ``stopped``); :class:`RunStats` its counters, which the node reports
once a second (:func:`diagnostic_status`); :func:`load_run_model` loads a model file and decides
where its leader comes from; :func:`plan_run` is the offline rollout the node publishes as its
planned path.
"""

from __future__ import annotations

import dataclasses
import enum
import math

import numpy as np

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["RunState", "ACTIVE", "RunStats", "leader_from_topic", "load_run_model", "state_text",
           "diagnostic_status", "plan_run", "MAX_PLAN_POINTS"]

#: Poses of a planned path at most (its spacing grows for long motions).
MAX_PLAN_POINTS = 1000


class RunState(enum.Enum):
    """The node's run states; ``.value`` is the name used in messages and the README."""

    IDLE = "idle"
    WAITING = "waiting"
    RUNNING = "running"
    PAUSED = "paused"
    STOPPED = "stopped"


#: States with a run in progress (a reset or reload restarts it).
ACTIVE = (RunState.RUNNING, RunState.PAUSED, RunState.WAITING)


@dataclasses.dataclass(slots=True)
class RunStats:
    """Counters of the node (read by the tests and the 1 Hz report; never reset, but the two maxima per report)."""

    ticks: int = 0  #: control-loop ticks
    goals: int = 0  #: goals published
    leader_msgs: int = 0  #: leader poses accepted
    overruns: int = 0  #: ticks whose callback took longer than a period
    late_ticks: int = 0  #: gaps between ticks over 1.5 periods (ROS time)
    max_callback_s: float = 0.0  #: the longest overrunning callback since the last report
    max_gap_s: float = 0.0  #: the longest late gap since the last report
    stale_pauses: int = 0  #: runs paused by a stale leader
    dropped_leader: int = 0  #: leader poses refused (NaN, zero quaternion, frame, bytes)
    runs: int = 0  #: runs begun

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


def leader_from_topic(model, leader_source: str) -> bool:
    """
    Return True if the leader of ``model`` comes from the topic under ``leader_source``.

    Raises
    ------
    CCDMPError
        ``model`` asked for while the model's leader is an observed agent (it has no primitive).

    """
    if leader_source == "topic":
        return True
    if leader_source == "model":
        if model.leader_is_observed:
            raise CCDMPError("leader_source is 'model' but this model's leader is an "
                             "observed agent: use 'topic' or 'auto'")
        return False
    return bool(model.leader_is_observed)


def load_run_model(path: str, leader_source: str):
    """
    Load the model file ``path`` for a run: ``(model, leader from the topic?)``.

    Raises
    ------
    CCDMPError
        One line: a bad file or a leader source the model cannot have.

    """
    from ccdmp_ros.io.model_file import load_model

    try:
        # parsed in a child process: libyaml holds the interpreter lock while it builds a document,
        # which would hold the control loop's thread (190 ms for a 1.7 MB file)
        model = load_model(path, isolated=True)
    except OSError as exc:
        raise CCDMPError(str(exc.strerror or exc)) from exc
    return model, leader_from_topic(model, leader_source)


def state_text(state: RunState, reason: str | None = None) -> str:
    """
    Return the text of the ``~/state`` topic: the state's name, and what a waiting run waits for.

    ``"running"``, ``"paused"``, ``"waiting for a leader pose on /ccdmp/leader_pose"``; the reasons of
    the other states are in the diagnostics and the log.
    """
    return f"waiting for {reason}" if state is RunState.WAITING and reason else state.value


def diagnostic_status(state: RunState, reason: str | None, stats: RunStats, before: RunStats, elapsed_s: float,
                      rate_hz: float, leader_age_s: float | None, hits, hits_before, model_path: str | None):
    """
    Return the node's diagnostic status since the last report: ``(level, message, values)``.

    ``level`` is ``ok``; ``warn`` when the leader is stale, ticks were late or overran, or a limit
    changed the goal since the last report, or no model is loaded. ``values`` are the figures a
    ``/diagnostics`` reader (rqt_runtime_monitor, a robot's supervisor) shows.
    """
    elapsed_s = max(elapsed_s, 1e-9)
    late = stats.late_ticks - before.late_ticks
    overruns = stats.overruns - before.overruns
    limited = {k: getattr(hits, k) - getattr(hits_before, k)
               for k in ("linear_speed", "linear_acceleration", "angular_speed")}
    values = {
        "state": state_text(state, reason),
        "reason": reason or "",
        "model": model_path or "none",
        "rate_hz": rate_hz,
        "tick_rate_hz": round((stats.ticks - before.ticks) / elapsed_s, 2),
        "goal_rate_hz": round((stats.goals - before.goals) / elapsed_s, 2),
        "late_ticks": late,
        "longest_gap_ms": round(stats.max_gap_s * 1e3, 3),
        "overruns": overruns,
        "longest_callback_ms": round(stats.max_callback_s * 1e3, 3),
        "leader_age_s": "none" if leader_age_s is None else round(leader_age_s, 4),
        "dropped_leader_poses": stats.dropped_leader - before.dropped_leader,
        **{f"limited_{k}": v for k, v in limited.items()},
        "limited_total": hits.total(),
    }
    problems = [text for bad, text in (
        (model_path is None, "no model loaded"),
        (state is RunState.PAUSED, reason or "leader stale"),
        (late or overruns, f"{late} late ticks, {overruns} overruns"),
        (any(limited.values()), f"goal limited on {sum(limited.values())} ticks"),
    ) if bad]
    message = "; ".join(problems) if problems else state_text(state)
    return ("warn" if problems else "ok"), message, values


def plan_run(model, follower_start=None, leader_pose=None, ratio: float = 1.0, amplitude: float = 1.0,
             dt: float = 0.02):
    """
    Return the run's planned follower poses: ``(times from the start (n,), poses (n, 7))``.

    The offline rollout (:meth:`ccdmp_ros.core.ccdmp.CCDMP.rollout`) of ``model`` from the run's
    start, over the motion's natural duration, with the leader held where it is now
    (``leader_pose``) when it is observed, else generated by its primitive; at most
    :data:`MAX_PLAN_POINTS` poses. ``model`` is the planner's own copy: its online state is reset.
    """
    duration = model.natural_duration() * max(1.0, 1.0 / ratio)  # a slower follower takes longer
    dt = max(dt, duration / (MAX_PLAN_POINTS - 1))
    # (a ratio of the two rounds up past MAX_PLAN_POINTS - 1 for some durations: it is capped)
    n = min(MAX_PLAN_POINTS, max(2, int(math.ceil(duration / dt)) + 1))
    t = np.arange(n) * dt
    model.set_temporal_factor_ratio(ratio, 0.0, ramp_s=0.0)
    model.set_amplitude_scale(amplitude, 0.0, ramp_s=0.0)
    leader = None if leader_pose is None else np.tile(np.asarray(leader_pose, dtype=float), (n, 1))
    follower, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower_start)
    return t, follower
