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
once a second; :func:`load_run_model` loads a model file and decides where its leader comes from.
"""

from __future__ import annotations

import dataclasses
import enum

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["RunState", "ACTIVE", "RunStats", "leader_from_topic", "load_run_model"]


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
    """Counters of the node (read by the tests and the 1 Hz report; never reset)."""

    ticks: int = 0  #: control-loop ticks
    goals: int = 0  #: goals published
    leader_msgs: int = 0  #: leader poses accepted
    overruns: int = 0  #: ticks whose callback took longer than a period
    late_ticks: int = 0  #: gaps between ticks over 1.5 periods (ROS time)
    max_callback_s: float = 0.0  #: the longest overrunning callback
    max_gap_s: float = 0.0  #: the longest late gap
    stale_pauses: int = 0  #: runs paused by a stale leader
    dropped_leader: int = 0  #: leader poses refused (NaN, zero quaternion, frame, bytes)
    runs: int = 0  #: runs begun

    def copy(self) -> RunStats:
        """Return a copy: the counters at the last report."""
        return dataclasses.replace(self)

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
        model = load_model(path)
    except OSError as exc:
        raise CCDMPError(str(exc.strerror or exc)) from exc
    return model, leader_from_topic(model, leader_source)
