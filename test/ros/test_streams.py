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
TopicLog and PosePublisher on a test domain; pose_fields and message_to_yaml in process.

The log's rows and their order, the publisher's stamps (given, or the node's ROS clock, simulated
too) and the YAML that ``ccdmp topic echo`` prints.
"""

import itertools

from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
import numpy as np
import pytest
from rclpy.node import Node
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock
from std_msgs.msg import Float64MultiArray, UInt8MultiArray
import yaml

from ccdmp_ros.ros.streams import (message_to_plain, message_to_yaml, pose_fields, pose_fields_with_frame,
                                   PosePublisher, TopicLog)
from helpers.nodes import RosHarness
from msg_adapters import fill_float64_multi_array, pose_to_pose_stamped


def test_pose_fields_give_the_stamp_a_unit_pose_of_its_own_and_the_frame():
    a = pose_to_pose_stamped([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 2.0], 12.000000005, "world")
    b = pose_to_pose_stamped([4.0, 5.0, 6.0, 0.0, 0.0, 1.0, 0.0], 13.5, "tool")
    stamp, pose, frame = pose_fields_with_frame(a)
    later = pose_fields(b)
    assert (stamp, frame) == (pytest.approx(12.000000005, abs=1e-12), "world")
    np.testing.assert_array_equal(pose, [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0])  # read as a unit quaternion
    np.testing.assert_array_equal(later[1], [4.0, 5.0, 6.0, 0.0, 0.0, 1.0, 0.0])  # and the first row kept
    assert later[0] == 13.5


def test_message_to_yaml_writes_every_field_in_order_as_plain_values():
    text = message_to_yaml(pose_to_pose_stamped([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0], 12.000000005, "world"))
    assert text == ("header:\n  stamp:\n    sec: 12\n    nanosec: 5\n  frame_id: world\npose:\n  position:\n"
                    "    x: 1.0\n    y: 2.0\n    z: 3.0\n  orientation:\n    x: 0.0\n    y: 0.0\n    z: 0.0\n"
                    "    w: 1.0\n")
    phase = Float64MultiArray()
    fill_float64_multi_array(phase, [0.25, -1.5], label="leader_phase,follower_phase")
    assert message_to_plain(phase) == {
        "layout": {"dim": [{"label": "leader_phase,follower_phase", "size": 2, "stride": 2}], "data_offset": 0},
        "data": [0.25, -1.5]}
    assert yaml.safe_load(message_to_yaml(UInt8MultiArray(data=[0, 7, 255])))["data"] == [0, 7, 255]


def test_message_to_yaml_writes_fixed_size_float_arrays():
    odom = Odometry()
    odom.header.frame_id = "odom"
    odom.pose.covariance[0] = 0.5
    odom.twist.covariance[35] = 0.25
    doc = yaml.safe_load(message_to_yaml(odom))
    assert doc["pose"]["covariance"] == [0.5] + [0.0] * 35
    assert doc["twist"]["covariance"] == [0.0] * 35 + [0.25]


@pytest.fixture
def harness(ros_domain):
    h = RosHarness(domain_id=ros_domain)
    yield h
    h.close()


@pytest.mark.dds
def test_the_log_keeps_every_row_in_order_with_its_arrival_on_the_given_clock(harness):
    arrivals = itertools.count()
    log = TopicLog(harness.node, "/streams/pose", PoseStamped, fields=lambda m: (m.header.frame_id, m.pose.position.x),
                   clock=lambda: next(arrivals))
    pub = PosePublisher(harness.node, "/streams/pose", frame="tool")
    harness.wait(lambda: pub.subscription_count() >= 1, 10.0, "the log to match the publisher")
    assert log.last() is None
    for k in range(6):
        pub.publish([0.1 * k, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], stamp=100.0 + k)
        if k == 2:
            harness.wait(lambda: len(log) == 3, 10.0, "the first three poses")
    harness.wait(lambda: len(log) == 6, 10.0, "six poses")
    rows = [(k, "tool", 0.1 * k) for k in range(6)]
    assert log.snapshot() == rows and list(log) == rows and log[1:3] == rows[1:3]
    assert log.since(3) == rows[3:] and log.last() == rows[5] and log.count() == 6
    rows_before = iter(log)
    log.clear()
    assert len(log) == 0 and log.last() is None and list(rows_before) == rows  # iteration is on a copy
    pub.publish([9.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], stamp=200.0)
    harness.wait(lambda: len(log) == 1, 10.0, "the pose after the clear")
    assert log.snapshot() == [(6, "tool", 9.0)]


@pytest.mark.dds
def test_the_publisher_stamps_as_given_or_with_the_nodes_ros_clock(harness):
    sim = harness.add_node(Node("sim_publisher", context=harness.context,
                                parameter_overrides=[Parameter("use_sim_time", value=True)]))
    log = TopicLog(harness.node, "/streams/stamped", PoseStamped,
                   fields=lambda m: (m.header.stamp.sec, m.header.stamp.nanosec, *pose_fields_with_frame(m)[1:]))
    given = PosePublisher(harness.node, "/streams/stamped", frame="base")
    simulated = PosePublisher(sim, "/streams/stamped", frame="world")
    harness.wait(lambda: given.subscription_count() >= 1 and simulated.subscription_count() >= 1, 10.0,
                 "the log to match both publishers")
    clock = harness.node.create_publisher(Clock, "/clock", 10)
    tick = Clock()
    tick.clock.sec, tick.clock.nanosec = 55, 500_000_000
    harness.wait(lambda: clock.publish(tick) or sim.get_clock().now().nanoseconds == 55_500_000_000, 10.0,
                 "the simulated clock to reach 55.5 s")
    pose = np.array([0.3, -0.2, 0.9, 0.0, 0.0, 0.0, 1.0])
    assert given.publish(pose, stamp=1234.567890123) == 1234.567890123
    harness.wait(lambda: len(log) == 1, 10.0, "the pose with the given stamp")
    assert simulated.publish(pose) == 55.5  # the node's ROS time: the simulated clock, not the machine's
    harness.wait(lambda: len(log) == 2, 10.0, "the pose stamped with the simulated clock")
    (_, s1, ns1, p1, f1), (_, s2, ns2, p2, f2) = log.snapshot()
    assert (s1, ns1, f1) == (1234, 567_890_123, "base")
    assert (s2, ns2, f2) == (55, 500_000_000, "world")
    np.testing.assert_array_equal(p1, pose)
    np.testing.assert_array_equal(p2, pose)
