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
Playing a bag (ccdmp_ros.ros.bag_player): the playlist, the order and stamps played, ``/clock``, a stop.

On a stand-in session that keeps what is published (no DDS), and to a reader on a test domain.
"""

import threading
from types import SimpleNamespace

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io import bags
from ccdmp_ros.ros.bag_player import BagPlayer, load_playlist, Playlist, PlayResult
from helpers.data import random_poses
from helpers.nodes import RosHarness
from msg_adapters import pose_stamped_to_array, pose_to_pose_stamped

T0_NS = 100_000_000_000
#: Log times (ns after T0_NS) of the poses on /a and the strings on /s: irregular, interleaved.
POSE_NS = [0, 20_000_000, 25_000_000, 70_000_000, 71_000_000, 150_000_000]
TEXT_NS = [10_000_000, 25_000_000, 100_000_000]


@pytest.fixture
def bag(tmp_path):
    path = tmp_path / "bag"
    poses = random_poses(len(POSE_NS), seed=2)
    with bags.RawBagWriter(path) as w:
        w.add_topic("/s", "std_msgs/msg/String")
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
        w.add_topic("/clock", "rosgraph_msgs/msg/Clock")
        w.add_topic("/quiet", "std_msgs/msg/String")
        for k, ns in enumerate(POSE_NS):  # header stamps 1 s before the log times: they are played as recorded
            msg = pose_to_pose_stamped(poses[k], (T0_NS + ns) * 1e-9 - 1.0, "world")
            w.write("/a", T0_NS + ns, serialize_message(msg))
        for k, ns in enumerate(TEXT_NS):
            w.write("/s", T0_NS + ns, serialize_message(String(data=f"s{k}")))
        w.write("/clock", T0_NS, serialize_message(Clock()))
    return str(path), poses


class FakePublisher:
    """Append what is published to the session's one log, a Clock as its time in ns."""

    def __init__(self, log, topic, on_publish=None):
        self.log, self.topic, self.on_publish = log, topic, on_publish

    def publish(self, msg):
        value = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec if isinstance(msg, Clock) else bytes(msg)
        self.log.append((self.topic, value))
        if self.on_publish is not None:
            self.on_publish(self)


class FakeSession:
    """Make stand-in publishers that share one log, in publishing order."""

    def __init__(self, on_publish=None):
        self.log = []
        self.qos = {}
        self.node = SimpleNamespace(create_publisher=self.create_publisher)
        self._on_publish = on_publish

    def create_publisher(self, msg_type, topic, qos):
        self.qos[topic] = (msg_type, qos)
        return FakePublisher(self.log, topic, self._on_publish)


def test_the_playlist_is_the_chosen_topics_in_log_time_order(bag):
    path, _ = bag
    notes = []
    playlist = load_playlist(path, ["a", "/s", "/clock"], without_clock=True, note=notes.append)
    assert playlist.topics == ["/s", "/a"]  # the bag's order, names made absolute, its /clock left out
    assert notes == ["note: the bag's own /clock is not played because --clock publishes /clock"]
    expected = sorted([(T0_NS + ns, "/a") for ns in POSE_NS] + [(T0_NS + ns, "/s") for ns in TEXT_NS])
    assert [(ts, topic) for topic, _, ts, _ in playlist.items] == expected
    assert load_playlist(path).topics == ["/s", "/a", "/clock", "/quiet"]
    with pytest.raises(CCDMPError) as err:
        load_playlist(path, ["/a", "/b"])
    assert str(err.value) == f"bag {path!r} has no topic '/b'; topics: /s, /a, /clock, /quiet"
    with pytest.raises(CCDMPError, match="has no messages to play"):
        load_playlist(path, ["/quiet"])


def test_every_message_is_played_in_recorded_order_each_just_after_its_clock(bag):
    path, _ = bag
    session = FakeSession()
    playlist = load_playlist(path, ["/a", "/s"])
    player = BagPlayer(session, playlist, rate=4.0, clock_rate=1000.0)
    result = player.play(threading.Event())
    assert (result.sent, result.interrupted, sorted(result.topics)) == (9, False, ["/a", "/s"])
    assert session.qos["/clock"][0] is Clock and session.qos["/a"][0] is PoseStamped
    played = [(topic, value) for topic, value in session.log if topic != "/clock"]
    assert played == [(topic, raw) for topic, _, _, raw in playlist.items]  # the recorded bytes, in order
    clocks = [value for topic, value in session.log if topic == "/clock"]
    assert clocks[0] == T0_NS and clocks[-1] == T0_NS + POSE_NS[-1] and np.all(np.diff(clocks) >= 0)
    upcoming = iter(ts for _, _, ts, _ in playlist.items)
    next_ts = next(upcoming)
    for k, (topic, value) in enumerate(session.log):
        if topic == "/clock":
            assert value <= next_ts  # the clock never runs ahead of the bag
        else:
            assert session.log[k - 1] == ("/clock", next_ts)  # each message just after its own time
            next_ts = next(upcoming, None)


def test_a_stop_ends_the_playback_after_the_message_being_published(bag):
    path, _ = bag
    stop = threading.Event()
    session = FakeSession(on_publish=lambda pub: len(pub.log) == 2 and stop.set())
    result = BagPlayer(session, load_playlist(path, ["/a"])).play(stop)
    assert (result.sent, result.interrupted) == (2, True)
    assert [topic for topic, _ in session.log] == ["/a", "/a"]
    assert PlayResult(path, result.sent, ["/s", "/a"], 0.12345, True).summary() == {
        "bag": path, "messages": 2, "topics": ["/a", "/s"], "duration_s": 0.123, "interrupted": True}


def test_a_topic_whose_type_is_not_installed_is_skipped_and_none_installed_is_refused(bag):
    path, _ = bag
    real = load_playlist(path, ["/s"])
    infos = {"/s": real.infos["/s"], "/n": bags.TopicInfo("nope_msgs/msg/Nope", 1, [])}
    items = [("/n", "nope_msgs/msg/Nope", T0_NS, b"\x00\x01\x00\x00"), *real.items]
    notes, session = [], FakeSession()
    player = BagPlayer(session, Playlist(path, infos, ["/n", "/s"], items), rate=10.0, note=notes.append)
    assert len(notes) == 1 and notes[0].startswith("warning: skipping /n: ") and "\n" not in notes[0]
    result = player.play(threading.Event())
    assert result.sent == 3 and result.topics == ["/s"]
    assert [deserialize_message(raw, String).data for _, raw in session.log] == ["s0", "s1", "s2"]
    with pytest.raises(CCDMPError, match="^no topic of the bag has an installed message type$"):
        BagPlayer(FakeSession(), Playlist(path, infos, ["/n"], items[:1]), note=notes.append)


@pytest.mark.dds
def test_a_reader_receives_the_bag_in_recorded_order_with_the_recorded_stamps(bag, ros_domain):
    path, poses = bag
    harness = RosHarness(domain_id=ros_domain)
    try:
        got = harness.log("/a", PoseStamped, fields=lambda m: pose_stamped_to_array(m))
        texts = harness.log("/s", String, fields=lambda m: (m.data,), qos=10)
        player = BagPlayer(harness, load_playlist(path, ["/a", "/s"]), rate=4.0, subscribers=1)
        assert player.wait_for_subscribers(10.0)
        demanding = BagPlayer(harness, load_playlist(path, ["/s"]), subscribers=2)
        assert not demanding.wait_for_subscribers(0.2)  # one reader of the two it was told of
        result = player.play(threading.Event())
        harness.wait(lambda: len(got) == len(POSE_NS) and len(texts) == len(TEXT_NS), 10.0, "the whole bag")
    finally:
        harness.close()
    assert result.sent == len(POSE_NS) + len(TEXT_NS) and not result.interrupted
    np.testing.assert_allclose([row[1] for row in got], [(T0_NS + ns) * 1e-9 - 1.0 for ns in POSE_NS], atol=1e-9)
    np.testing.assert_allclose(np.array([row[2] for row in got]), poses, atol=1e-12)
    assert [row[1] for row in texts] == ["s0", "s1", "s2"]
