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
The demo's streams on the shared session (:class:`Probe`) and the in-process recorder (:class:`Recorder`).

The services, parameters and waits are those of :class:`ccdmp_ros.ros.session.RosSession`, the
one harness of the command line, the demo and the tests; the probe only names the demo's topics:
it publishes the partner stream and logs what arrives on the tracker's and the node's topics
(arrival time in ROS ns, stamp, pose). rclpy is imported only when one is created.
"""
from __future__ import annotations

import contextlib
import io
from pathlib import Path
import threading

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.demo.processes import stop_all
from ccdmp_ros.demo.scenario import FRAME, GOAL_TOPIC, LEADER_TOPIC, PARTNER_TOPIC


class Probe:
    """
    The demo's topics on ``session``: the partner publisher, the leader and goal logs.

    Attributes
    ----------
    leader, goals : ccdmp_ros.ros.streams.TopicLog
        Rows ``(arrival ns on the ROS clock, stamp s, pose (7,))``.

    """

    def __init__(self, session):
        from ccdmp_ros.ros.qos import MEASUREMENT_SUB_QOS

        self.session = session
        self.node = session.node
        self.clock = session.clock
        self.partner = session.pose_publisher(PARTNER_TOPIC, FRAME)
        self.partner_pub = self.partner.publisher
        self.msg = self.partner.msg
        ros_ns = lambda: self.clock.now().nanoseconds  # noqa: E731 - the logs' arrival clock
        # a measurement: nothing that arrived may be dropped because this process was busy
        self.leader = session.poses(LEADER_TOPIC, qos=MEASUREMENT_SUB_QOS, clock=ros_ns)
        self.goals = session.poses(GOAL_TOPIC, qos=MEASUREMENT_SUB_QOS, clock=ros_ns)

    @property
    def children(self):
        """Node processes whose death is the reason for any failure (the session's)."""
        return self.session.children

    @children.setter
    def children(self, value):
        self.session.children = list(value)

    def now_s(self) -> float:
        return self.session.now_s()

    def publish(self, pose) -> float:
        """Publish a partner pose stamped now; returns the stamp (s)."""
        return self.partner.publish(pose)

    def spin_until_time(self, deadline: float) -> None:
        self.session.spin_until_time(deadline)

    def wait(self, predicate, timeout: float, what: str, children=()) -> None:
        self.session.wait(predicate, timeout, what, children)

    def set_params(self, node_name: str, values: dict, timeout: float = 10.0) -> None:
        self.session.set_params(node_name, values, timeout, check=True)

    def trigger(self, service: str, timeout: float = 10.0) -> str:
        """Call a Trigger service; its message, or a CCDMPError with the reason it failed."""
        return self.session.trigger(service, timeout, check=True).message


class Recorder:
    """``ccdmp record`` (:func:`ccdmp_ros.cli.record.record`) in a thread, stopped with an event."""

    def __init__(self, path: Path, topics):
        from ccdmp_ros.cli.record import record

        self.stop_event = threading.Event()
        self.ready = threading.Event()
        self.rc = None
        self.output = ""
        self._stdout = io.StringIO()
        topics = list(topics)

        def run():
            self.rc = record(str(path), topics, storage="sqlite3", duration=None, stop_event=self.stop_event,
                             ready_event=self.ready)

        self._run = run
        self.thread = None

    def start(self):
        self.thread = threading.Thread(target=self._run, name="ccdmp-demo-record", daemon=True)
        self.thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        if self.thread is None:
            return
        self.stop_event.set()
        # record() prints one JSON line on stdout when it closes the bag: keep it out of
        # the demo's own JSON output (nothing else prints while this waits).
        with contextlib.redirect_stdout(self._stdout):
            self.thread.join(timeout)
        self.output = self._stdout.getvalue().strip()
        if self.thread.is_alive():
            raise CCDMPError(f"the recorder did not stop within {timeout:g} s")
        self.thread = None


def close_all(recorder, session, children) -> dict:
    """
    Stop ``recorder`` and ``session`` (each if any), stop the children; return their exit statuses.

    The recorder's errors are dropped (a failure is on its way already); the statuses are
    ``{name: status}``.
    """
    if recorder is not None:
        with contextlib.suppress(Exception):
            recorder.stop()
    if session is not None:
        session.close()
    return stop_all(children)
