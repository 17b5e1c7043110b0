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
The QoS profiles of ccdmp_ros.ros.qos, judged by what matters: which writers and readers they match.

rclpy's ``qos_check_compatible`` is the oracle of matching (ERROR: the pair never connects; WARNING
only says liveliness is left to the system default). The publishers a recorder finds are
stand-ins with the ``qos_profile`` attribute of rclpy's ``TopicEndpointInfo``.
"""

from types import SimpleNamespace

import pytest
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, qos_check_compatible, qos_profile_sensor_data,
                       QoSCompatibility, QoSProfile, ReliabilityPolicy)
from rosbags.interfaces import QosHistory

from ccdmp_ros.io.bags import default_qos
from ccdmp_ros.ros.qos import (bag_qos_of_publishers, LATCHED_QOS, matching_qos, playback_qos, recording_qos,
                               STREAM_PUB_QOS, STREAM_SUB_QOS)

R, BE = ReliabilityPolicy.RELIABLE, ReliabilityPolicy.BEST_EFFORT
VOL, TL = DurabilityPolicy.VOLATILE, DurabilityPolicy.TRANSIENT_LOCAL


def profile(reliability, durability, depth=10):
    """Return a profile with the given policies: KEEP_LAST ``depth``, KEEP_ALL for depth 0."""
    history = HistoryPolicy.KEEP_LAST if depth else HistoryPolicy.KEEP_ALL
    return QoSProfile(history=history, depth=depth, reliability=reliability, durability=durability)


def publisher(reliability, durability, depth=10):
    """Return a stand-in for a TopicEndpointInfo of a publisher with that profile."""
    return SimpleNamespace(qos_profile=profile(reliability, durability, depth))


class Graph:
    """The part of a node that recording_qos asks: the publishers of a topic, and which topics were asked."""

    def __init__(self, infos):
        self.infos, self.asked = infos, []

    def get_publishers_info_by_topic(self, topic):
        self.asked.append(topic)
        return self.infos


def matches(writer, reader) -> bool:
    """Return whether a writer with profile ``writer`` connects to a reader with profile ``reader``."""
    return qos_check_compatible(writer, reader)[0] != QoSCompatibility.ERROR


#: Readers a played-back topic may have: a default one, a sensor-data one, a latched-state one (RViz).
READERS = [profile(R, VOL), profile(BE, VOL), profile(R, TL), profile(BE, TL)]
#: Sets of publishers a recorder may find on one topic.
PUBLISHER_SETS = [
    [publisher(R, VOL)],
    [publisher(BE, VOL)],
    [publisher(R, TL, 1)],
    [publisher(R, VOL), publisher(BE, VOL, 5)],
    [publisher(R, TL, 1), publisher(R, VOL, 50)],
    [publisher(R, TL, 1), publisher(BE, TL, 3)],
]


def test_stream_and_latched_profiles_hold_their_documented_settings():
    settings = {name: (q.reliability, q.history, q.depth, q.durability)
                for name, q in [("pub", STREAM_PUB_QOS), ("sub", STREAM_SUB_QOS), ("latched", LATCHED_QOS)]}
    assert settings == {"pub": (R, HistoryPolicy.KEEP_LAST, 10, VOL),
                        "sub": (BE, HistoryPolicy.KEEP_LAST, 10, VOL),
                        "latched": (R, HistoryPolicy.KEEP_LAST, 1, TL)}


def test_the_stream_profiles_connect_to_every_party_they_are_meant_to():
    # the stream reader takes a motion-capture driver on sensor data as well as any reliable writer
    for writer in (STREAM_PUB_QOS, qos_profile_sensor_data, profile(R, VOL), profile(R, TL)):
        assert matches(writer, STREAM_SUB_QOS)
    # the stream writer serves ros2 topic echo, ros2 bag record and any controller
    for reader in (STREAM_SUB_QOS, qos_profile_sensor_data, profile(R, VOL)):
        assert matches(STREAM_PUB_QOS, reader)
    # a late joiner asking for the last state (RViz "Transient Local") gets it from the latched writer only
    late_joiner = profile(R, TL, 1)
    assert matches(LATCHED_QOS, late_joiner) and matches(LATCHED_QOS, profile(R, VOL))
    assert not matches(STREAM_PUB_QOS, late_joiner)


def test_recording_qos_is_reliable_only_when_every_current_publisher_is():
    cases = [([], BE), ([publisher(R, VOL)], R), ([publisher(R, VOL), publisher(R, TL)], R),
             ([publisher(R, VOL), publisher(BE, VOL)], BE)]
    for infos, expected in cases:
        node = Graph(infos)
        q = recording_qos(node, "/partner/pose", depth=500)
        assert node.asked == ["/partner/pose"]
        assert (q.reliability, q.durability, q.history, q.depth) == (expected, VOL, HistoryPolicy.KEEP_LAST, 500)
        assert all(matches(i.qos_profile, q) for i in infos)


@pytest.mark.parametrize("infos", PUBLISHER_SETS)
def test_matching_qos_connects_to_every_publisher_and_asks_for_all_they_all_offer(infos):
    q = matching_qos(infos, depth=200)
    assert all(matches(i.qos_profile, q) for i in infos)
    assert q.depth == 200 and q.history == HistoryPolicy.KEEP_LAST
    # not weaker than needed: reliable and transient local whenever every publisher offers it
    assert (q.reliability == R) == all(i.qos_profile.reliability == R for i in infos)
    assert (q.durability == TL) == all(i.qos_profile.durability == TL for i in infos)


@pytest.mark.parametrize("infos", PUBLISHER_SETS)
def test_a_played_back_topic_serves_every_reader_its_recorded_publishers_served(infos):
    stored = bag_qos_of_publishers(infos)
    assert len(stored) == len(infos)
    assert [(q.depth, q.reliability.name, q.durability.name) for q in stored] == [
        (i.qos_profile.depth, i.qos_profile.reliability.name, i.qos_profile.durability.name) for i in infos]
    q = playback_qos(stored)
    for reader in READERS:
        if any(matches(i.qos_profile, reader) for i in infos):
            assert matches(q, reader), (reader, q)
    assert q.depth == max(10, *(i.qos_profile.depth for i in infos))


def test_playback_of_unbounded_or_missing_profiles_falls_back_to_the_defaults():
    # a KEEP_ALL publisher reports depth 0: stored as KEEP_LAST 10
    assert [p.depth for p in bag_qos_of_publishers([publisher(R, VOL, 0)])] == [10]
    keep_all = default_qos(depth=5000)._replace(history=QosHistory.KEEP_ALL)
    huge = default_qos(depth=10 ** 6)
    for profiles in ([], [keep_all], [huge], [default_qos(depth=3)]):
        q = playback_qos(profiles, default_depth=20)
        assert (q.reliability, q.durability, q.history, q.depth) == (R, VOL, HistoryPolicy.KEEP_LAST, 20)
    q = playback_qos([default_qos(depth=30, best_effort=True), default_qos(depth=40, best_effort=True)])
    assert (q.reliability, q.depth) == (BE, 40)
