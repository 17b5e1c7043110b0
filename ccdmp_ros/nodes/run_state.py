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
The ``ccdmp`` node's runs around :class:`ccdmp_ros.core.follower_run.FollowerRun`, without rclpy.

:func:`diagnostic_status` is the node's 1 Hz report of a run's counters; :func:`load_run_model` loads
a model file and decides where its leader comes from; :func:`plan_run` is the offline rollout the
node publishes as its planned path.
"""

from __future__ import annotations

import math

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.follower_run import RunState, RunStats, state_text

__all__ = ["leader_from_topic", "load_run_model", "diagnostic_status", "plan_run", "MAX_PLAN_POINTS"]

#: Poses of a planned path at most (its spacing grows for long motions).
MAX_PLAN_POINTS = 1000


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


def diagnostic_status(state: RunState, reason: str | None, stats: RunStats, before: RunStats, elapsed_s: float,
                      rate_hz: float, leader_age_s: float | None, hits, hits_before, model_path: str | None,
                      robot_age_s: float | None = None):
    """
    Return the node's diagnostic status since the last report: ``(level, message, values)``.

    ``level`` is ``ok``; ``warn`` when the run is paused or holding, ticks were late or overran, a
    limit changed the goal since the last report, or no model is loaded; ``error`` when the run was
    aborted. ``values`` are the figures a ``/diagnostics`` reader (rqt_runtime_monitor, a robot's
    supervisor) shows; ``robot_age_s`` is the age of the robot's last pose when its topic is set.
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
        "leader_age_s": _age(leader_age_s),
        "robot_age_s": _age(robot_age_s),
        "dropped_leader_poses": stats.dropped_leader - before.dropped_leader,
        **{f"limited_{k}": v for k, v in limited.items()},
        "limited_total": hits.total(),
    }
    problems = [text for bad, text in (
        (model_path is None, "no model loaded"),
        (state is RunState.PAUSED, reason or "leader stale"),
        (state in (RunState.HOLDING, RunState.ABORTED), state_text(state, reason)),
        (late or overruns, f"{late} late ticks, {overruns} overruns"),
        (any(limited.values()), f"goal limited on {sum(limited.values())} ticks"),
    ) if bad]
    message = "; ".join(problems) if problems else state_text(state)
    level = "error" if state is RunState.ABORTED else "warn" if problems else "ok"
    return level, message, values


def _age(seconds: float | None):
    """Return an age for the diagnostics: seconds to 0.1 ms, or ``"none"``."""
    return "none" if seconds is None else round(seconds, 4)


def plan_run(model, follower_start=None, leader_pose=None, ratio: float = 1.0, amplitude: float = 1.0,
             dt: float = 0.02, leader_goal=None, local_goal_offset=None):
    """
    Return the run's planned follower poses: ``(times from the start (n,), poses (n, 7))``.

    The offline rollout (:meth:`ccdmp_ros.core.ccdmp.CCDMP.rollout`) of ``model`` from the run's
    start, over the motion's natural duration, with the leader held where it is now
    (``leader_pose``) when it is observed, else generated by its primitive; at most
    :data:`MAX_PLAN_POINTS` poses. ``model`` is the planner's own copy: its online state is reset.
    ``leader_goal`` (3,) and ``local_goal_offset`` (3,) are the run-time goals (the node's parameters),
    applied to the copy (both are absolute: the same ones again change nothing).
    """
    duration = model.natural_duration() * max(1.0, 1.0 / ratio)  # a slower follower takes longer
    dt = max(dt, duration / (MAX_PLAN_POINTS - 1))
    # (a ratio of the two rounds up past MAX_PLAN_POINTS - 1 for some durations: it is capped)
    n = min(MAX_PLAN_POINTS, max(2, int(math.ceil(duration / dt)) + 1))
    t = np.arange(n) * dt
    if leader_goal is not None:
        model.set_leader_goal(leader_goal)
    if local_goal_offset is not None:
        model.set_local_goal_offset(local_goal_offset)
    model.set_temporal_factor_ratio(ratio, 0.0, ramp_s=0.0)
    model.set_amplitude_scale(amplitude, 0.0, ramp_s=0.0)
    leader = None if leader_pose is None else np.tile(np.asarray(leader_pose, dtype=float), (n, 1))
    follower, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower_start)
    return t, follower
