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
Recording live topics into a rosbag2 bag: what ``ccdmp record`` runs (:class:`TopicRecorder`).

A topic is subscribed (serialized messages) as soon as the graph knows its type, with a QoS
that matches its publishers, whose profiles are stored in the bag. Each message is stored with
its receive time (the session node's ROS clock) as log time. Messages are written in the thread
that spins the session (sqlite3 objects may only be used in the thread that created them), so
the recording loop spins the session itself, and committed every :data:`FLUSH_S`.
"""

from __future__ import annotations

import time

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.names import get_message_class
from ccdmp_ros.ros.qos import bag_qos_of_publishers, matching_qos
from ccdmp_ros.ros.tool_support import info

__all__ = ["TopicRecorder"]

#: How often the graph is asked for topics not subscribed yet (s).
GRAPH_CHECK_S = 0.1
#: How often what was recorded is committed to the bag (s): a ``ccdmp record`` killed (SIGKILL,
#: power loss) leaves the messages up to the last commit, read from the lone ``.db3``.
FLUSH_S = 0.25


class TopicRecorder:
    """
    Records ``topics`` through ``session`` into ``writer``.

    Parameters
    ----------
    session : RosSession
        Spun by :meth:`run` (without a spin thread).
    writer : ccdmp_ros.io.bags.RawBagWriter
        An open bag; the caller closes it.
    topics : list of str
        Absolute topic names.
    note : callable
        Where progress and warnings go (default: lines on stderr).

    Attributes
    ----------
    pending : list of str
        Topics not subscribed yet (not seen in the graph).
    skipped : dict[str, str]
        Topics that cannot be recorded (type not installed, ...), with the reason.

    """

    def __init__(self, session, writer, topics, note=info):
        self.session = session
        self.writer = writer
        self.pending = list(topics)
        self.skipped: dict[str, str] = {}
        self.subscriptions: dict = {}
        self._note = note
        self._clock = session.node.get_clock()

    def _write_to(self, topic: str):
        write, clock = self.writer.write, self._clock

        def callback(raw):
            write(topic, clock.now().nanoseconds, raw)

        return callback

    def _subscribe(self, topic: str, types) -> None:
        node = self.session.node
        msgtype = types[0]
        if len(types) > 1:
            self._note(f"warning: {topic} has several types {types}; recording {msgtype}")
        pub_infos = node.get_publishers_info_by_topic(topic)
        self.pending.remove(topic)
        try:
            cls = get_message_class(msgtype)
            self.writer.add_topic(topic, msgtype, qos=bag_qos_of_publishers(pub_infos))
        except CCDMPError as exc:
            self._note(f"warning: not recording {topic}: {exc}")
            self.skipped[topic] = str(exc)
            return
        self.subscriptions[topic] = node.create_subscription(
            cls, topic, self._write_to(topic), matching_qos(pub_infos), raw=True)
        self._note(f"recording {topic} ({msgtype})")

    def poll_graph(self) -> None:
        """Subscribe to every pending topic whose type the graph now knows."""
        known = dict(self.session.node.get_topic_names_and_types())
        for topic in list(self.pending):
            types = known.get(topic)
            if types:
                self._subscribe(topic, types)

    def run(self, stop, duration: float | None = None, ready=None) -> None:
        """
        Record until ``stop`` is set or ``duration`` s have passed.

        ``ready`` (threading.Event) is set once every topic is subscribed (or skipped).
        """
        start = time.monotonic()
        next_check = next_flush = start
        while not stop.is_set():
            now = time.monotonic()
            if duration is not None and now - start >= duration:
                break
            if now >= next_flush:  # committed: a recorder killed now keeps all but the last FLUSH_S
                next_flush = now + FLUSH_S
                self.writer.flush()
            if self.pending and now >= next_check:
                next_check = now + GRAPH_CHECK_S
                self.poll_graph()
                if not self.pending and ready is not None:
                    ready.set()
            self.session.spin_once(0.02)
        for _ in range(5):  # what has already arrived
            self.session.spin_once(0.01)

    def never_appeared(self) -> list[str]:
        """Topics never seen in the graph."""
        return list(self.pending)
