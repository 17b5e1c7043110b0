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
TopicRecorder: which topics it subscribes and how, what it writes, with which log times.

The graph's decisions and the recording loop on a stand-in session (no DDS); a live stream and a
latched topic recorded through a RosSession on a test domain.
"""

import threading
from types import SimpleNamespace

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from ccdmp_ros.io import bags
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_PUB_QOS
from ccdmp_ros.ros.recorder import TopicRecorder
from ccdmp_ros.ros.session import RosSession
from helpers.data import random_poses
from helpers.nodes import RosHarness
from msg_adapters import fill_pose_stamped

STRING = "std_msgs/msg/String"


class FakeNode:
    """Answer the graph queries from a table and keep the subscriptions made."""

    def __init__(self, graph, publishers=None, now_ns=7_000_000_000):
        self.graph = graph
        self.publishers = publishers or {}
        self.subscriptions = {}
        self.now_ns = now_ns

    def get_topic_names_and_types(self):
        return list(self.graph.items())

    def get_publishers_info_by_topic(self, topic):
        return [SimpleNamespace(qos_profile=q) for q in self.publishers.get(topic, [])]

    def create_subscription(self, msg_type, topic, callback, qos, raw=False):
        self.subscriptions[topic] = SimpleNamespace(msg_type=msg_type, callback=callback, qos=qos, raw=raw)
        return self.subscriptions[topic]

    def get_clock(self):
        return SimpleNamespace(now=lambda: SimpleNamespace(nanoseconds=self.now_ns))


class FakeSession:
    """Spin by delivering the messages queued for each spin; set ``stop`` at the spin given."""

    def __init__(self, node, stop=None, stop_at=None, deliveries=None):
        self.node = node
        self.spins = 0
        self.stop, self.stop_at = stop, stop_at
        self.deliveries = deliveries or {}

    def spin_once(self, timeout_sec):
        self.spins += 1
        for topic, raw in self.deliveries.pop(self.spins, []):
            self.node.subscriptions[topic].callback(raw)
        if self.spins == self.stop_at:
            self.stop.set()


def strings(bag, topic):
    """Return the ``(log time ns, text)`` of the String messages of ``topic`` in ``bag``."""
    return [(ts, deserialize_message(raw, String).data) for _, _, ts, raw in bags.iter_raw_messages(bag, [topic])]


def test_the_graph_decides_what_is_subscribed_skipped_or_left_pending(tmp_path):
    graph = {"/a": [STRING], "/b": ["nope_msgs/msg/Nope"], "/c": [STRING, "std_msgs/msg/Int32"],
             "/unwanted": [STRING]}
    pubs = {"/a": [QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT),
                   QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)]}
    node, notes = FakeNode(graph, pubs), []
    with bags.RawBagWriter(tmp_path / "bag") as writer:
        rec = TopicRecorder(FakeSession(node), writer, ["/a", "/b", "/c", "/d"], note=notes.append)
        rec.poll_graph()
    assert sorted(node.subscriptions) == ["/a", "/c"]
    assert all(s.msg_type is String and s.raw for s in node.subscriptions.values())
    a = node.subscriptions["/a"].qos  # best effort: one publisher is; volatile: not all are transient local
    assert (a.reliability, a.durability) == (ReliabilityPolicy.BEST_EFFORT, DurabilityPolicy.VOLATILE)
    assert rec.pending == rec.never_appeared() == ["/d"]
    assert list(rec.skipped) == ["/b"] and "nope_msgs" in rec.skipped["/b"]
    assert notes[0] == "recording /a (std_msgs/msg/String)"
    assert notes[1].startswith("warning: not recording /b: ") and "\n" not in notes[1]
    assert notes[2:] == ["warning: /c has several types ['std_msgs/msg/String', 'std_msgs/msg/Int32']; "
                         "recording std_msgs/msg/String", "recording /c (std_msgs/msg/String)"]
    infos = bags.bag_topics(tmp_path / "bag")
    assert sorted(infos) == ["/a", "/c"]  # the skipped type is not in the bag
    # the publishers' profiles are stored as offered: what `ccdmp play` publishes with again
    stored = [(q.reliability.name, q.durability.name, q.depth) for q in infos["/a"].qos]
    assert stored == [("BEST_EFFORT", "VOLATILE", 5), ("RELIABLE", "TRANSIENT_LOCAL", 1)]


def test_the_loop_writes_what_arrived_before_the_stop_with_the_receive_time(tmp_path):
    stop, ready = threading.Event(), threading.Event()
    node = FakeNode({"/a": [STRING], "/b": [STRING]})
    raw = [serialize_message(String(data=f"m{k}")) for k in range(3)]
    # m2 is already in the queue when the stop comes: the loop spins it out
    session = FakeSession(node, stop, stop_at=3, deliveries={2: [("/a", raw[0]), ("/b", raw[1])], 4: [("/a", raw[2])]})
    with bags.RawBagWriter(tmp_path / "bag") as writer:
        rec = TopicRecorder(session, writer, ["/a", "/b"], note=lambda _: None)
        rec.run(stop, ready=ready)
        assert ready.is_set() and rec.never_appeared() == []
    assert strings(tmp_path / "bag", "/a") == [(7_000_000_000, "m0"), (7_000_000_000, "m2")]
    assert strings(tmp_path / "bag", "/b") == [(7_000_000_000, "m1")]


def test_a_topic_that_never_appears_leaves_the_recorder_unready(tmp_path):
    stop, ready = threading.Event(), threading.Event()
    session = FakeSession(FakeNode({"/a": [STRING]}), stop, stop_at=2)
    with bags.RawBagWriter(tmp_path / "bag") as writer:
        rec = TopicRecorder(session, writer, ["/a", "/late"], note=lambda _: None)
        rec.run(stop, ready=ready)
    assert not ready.is_set() and rec.never_appeared() == ["/late"]
    assert bags.bag_topics(tmp_path / "bag")["/a"].count == 0


@pytest.mark.dds
def test_a_live_stream_and_a_latched_topic_are_recorded_as_published(tmp_path, ros_domain):
    harness = RosHarness(domain_id=ros_domain)
    try:
        latched = harness.node.create_publisher(String, "/rec/state", LATCHED_QOS)
        latched.publish(String(data="idle"))  # before the recorder exists: it must ask for transient local
        poses_pub = harness.node.create_publisher(PoseStamped, "/rec/pose", STREAM_PUB_QOS)
        poses = random_poses(20, seed=7)
        stamps = 30.0 + 0.01 * np.arange(20)
        stop, ready = threading.Event(), threading.Event()
        session = RosSession("recorder_under_test", domain_id=ros_domain)
        writer = bags.RawBagWriter(tmp_path / "bag")
        recorder = TopicRecorder(session, writer, ["/rec/pose", "/rec/state"], note=lambda _: None)

        def publish():
            try:
                if not (ready.wait(10.0) and harness.wait_for(lambda: poses_pub.get_subscription_count() >= 1, 10.0)):
                    return
                msg = PoseStamped()
                for pose, stamp in zip(poses, stamps):
                    fill_pose_stamped(msg, pose, stamp, "world")
                    poses_pub.publish(msg)
                harness.wait_for(lambda: writer.counts.get("/rec/pose") == 20 and writer.counts["/rec/state"] == 1,
                                 10.0)
            finally:
                stop.set()

        publisher = threading.Thread(target=publish)
        publisher.start()
        t0 = session.clock.now().nanoseconds
        try:
            recorder.run(stop, ready=ready)  # in this thread: the writer's thread
            t1 = session.clock.now().nanoseconds
        finally:
            publisher.join()
            writer.close()
            session.close()
    finally:
        harness.close()
    assert ready.is_set()
    t, got, frame = bags.read_pose_topic(tmp_path / "bag", "/rec/pose")
    np.testing.assert_array_equal(t, stamps)  # every pose, in order, with its stamp
    np.testing.assert_allclose(got, poses, atol=1e-12)
    assert frame == "world"
    logs = [ts for _, _, ts, _ in bags.iter_raw_messages(tmp_path / "bag", ["/rec/pose"])]
    assert np.all(np.diff(logs) >= 0) and t0 <= logs[0] and logs[-1] <= t1  # the session's clock
    assert [text for _, text in strings(tmp_path / "bag", "/rec/state")] == ["idle"]
    assert [q.durability.name for q in bags.bag_topics(tmp_path / "bag")["/rec/state"].qos] == ["TRANSIENT_LOCAL"]
