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

"""GoalStream and PathPlanner in process, on a stand-in node that keeps what they publish: no DDS."""

import copy
import threading

from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.serialization import deserialize_message
from std_msgs.msg import Float64MultiArray

from ccdmp_ros.core import poses
from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.nodes.goal_stream import GoalStream, PATH_TOPIC, PathPlanner, PHASE_LABEL, PHASE_TOPIC, TWIST_TOPIC
from ccdmp_ros.nodes.run_state import plan_run
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_PUB_QOS
from helpers.data import handover_demo, yaw_quat
from msg_adapters import stamp_to_seconds


class FakePublisher:
    """Keep what is published, in order, as a publisher would send it."""

    def __init__(self, msg_type, topic, qos):
        self.msg_type, self.topic, self.qos = msg_type, topic, qos
        self.sent = []
        self.published = threading.Event()

    def publish(self, msg):
        self.sent.append(msg)
        self.published.set()

    def get_subscription_count(self):
        return 2


class FakeNode:
    """Make stand-in publishers, by topic."""

    def __init__(self):
        self.pubs = {}

    def create_publisher(self, msg_type, topic, qos):
        self.pubs[topic] = FakePublisher(msg_type, topic, qos)
        return self.pubs[topic]


class FakeLogger:
    """Keep the warnings logged."""

    def __init__(self):
        self.warnings = []
        self.warned = threading.Event()

    def warning(self, text):
        self.warnings.append(text)
        self.warned.set()


def last(node, topic, msg_type):
    """Return the last message published on ``topic``, deserialized."""
    return deserialize_message(node.pubs[topic].sent[-1], msg_type)


def fields(msg):
    """Return the pose (7,) of a PoseStamped as sent (not normalized)."""
    p, q = msg.pose.position, msg.pose.orientation
    return np.array([p.x, p.y, p.z, q.x, q.y, q.z, q.w])


def test_a_tick_publishes_goal_twist_and_phase_stamped_with_the_tick():
    node = FakeNode()
    stream = GoalStream(node, "/goal", "world")
    assert {t: (p.msg_type, p.qos) for t, p in node.pubs.items()} == {
        "/goal": (PoseStamped, STREAM_PUB_QOS), TWIST_TOPIC: (TwistStamped, STREAM_PUB_QOS),
        PHASE_TOPIC: (Float64MultiArray, STREAM_PUB_QOS)}
    pose = np.concatenate([[0.4, -0.1, 0.9], yaw_quat(0.3)])
    twist = np.array([0.1, 0.2, -0.3, 0.0, 0.0, 0.5])
    stream.publish(pose, twist, np.array([0.7, 0.6, 1.25, 0.7, 0.5]), 12_345_678_901)
    goal = last(node, "/goal", PoseStamped)
    assert (goal.header.stamp.sec, goal.header.stamp.nanosec, goal.header.frame_id) == (12, 345_678_901, "world")
    np.testing.assert_array_equal(fields(goal), pose)  # the goal as given
    tw = last(node, TWIST_TOPIC, TwistStamped)
    assert (tw.header.stamp.sec, tw.header.stamp.nanosec, tw.header.frame_id) == (12, 345_678_901, "world")
    assert [tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z, tw.twist.angular.z] == [0.1, 0.2, -0.3, 0.5]
    phase = last(node, PHASE_TOPIC, Float64MultiArray)
    assert list(phase.data) == [0.7, 0.6, 1.25, 0.7, 0.5]
    assert [(d.label, d.size) for d in phase.layout.dim] == [(PHASE_LABEL, 5)]
    assert stream.subscription_count() == 2


def test_goals_and_twists_are_expressed_in_the_goal_frame():
    node = FakeNode()
    stream = GoalStream(node, "/goal", "world")
    frame = np.concatenate([[1.0, 2.0, 0.5], yaw_quat(np.radians(90))])
    stream.set_frame_id("base")
    stream.set_frame_pose(frame)
    pose = np.concatenate([[1.5, 2.0, 1.5], yaw_quat(np.radians(120))])
    twist = np.array([0.2, 0.0, 0.1, 0.0, 0.0, 0.4])
    stream.publish(pose, twist, np.zeros(5), 5_000_000_000)
    goal = last(node, "/goal", PoseStamped)
    assert goal.header.frame_id == "base"
    np.testing.assert_allclose(fields(goal), poses.to_frame(frame, pose), atol=1e-12)
    # 0.5 m along the world's x is along the frame's -y (the frame is turned 90 degrees), turned 30 degrees in it
    np.testing.assert_allclose(fields(goal), np.concatenate([[0.0, -0.5, 1.0], yaw_quat(np.radians(30))]), atol=1e-12)
    tw = last(node, TWIST_TOPIC, TwistStamped)
    assert tw.header.frame_id == "base"
    inverse = quat.conjugate(frame[3:])
    np.testing.assert_allclose([tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z],
                               quat.rotate(inverse, twist[:3]), atol=1e-12)
    np.testing.assert_allclose([tw.twist.angular.x, tw.twist.angular.y, tw.twist.angular.z], [0.0, 0.0, 0.4],
                               atol=1e-12)  # a turn about z is one about the frame's z
    stream.set_frame_id("world")
    stream.set_frame_pose(None)
    stream.publish(pose, twist, np.zeros(5), 5_010_000_000)
    goal = last(node, "/goal", PoseStamped)
    assert goal.header.frame_id == "world"
    np.testing.assert_array_equal(fields(goal), pose)


@pytest.fixture(scope="module")
def model():
    t, leader, follower = handover_demo()
    return learn_ccdmp("discrete-discrete", (t, follower), (t, leader), n_basis=30)[0]


def test_the_planner_publishes_the_planned_run_in_the_goal_frame_and_outlives_a_failed_plan(model):
    node, log = FakeNode(), FakeLogger()
    planner = PathPlanner(node, log)
    pub = node.pubs[PATH_TOPIC]
    assert (pub.msg_type, pub.qos) == (Path, LATCHED_QOS)
    frame = np.concatenate([[0.2, -0.3, 0.8], yaw_quat(np.radians(-40))])
    leader = np.concatenate([[0.6, 0.0, 1.1], yaw_quat(np.radians(30))])
    try:
        planner.submit(copy.deepcopy(model), 42.5, "base", frame, leader_pose=leader, ratio=-1.0)
        assert log.warned.wait(10.0)
        assert log.warnings == ["no planned path: CCDMPError: temporal factor ratio must be finite and positive, "
                                "got -1.0"]
        planner.submit(copy.deepcopy(model), 42.5, "base", frame, leader_pose=leader, ratio=0.5)
        assert pub.published.wait(10.0)
    finally:
        planner.close()
    assert planner.published == 1 and len(pub.sent) == 1
    path = pub.sent[0]
    t, plan = plan_run(copy.deepcopy(model), leader_pose=leader, ratio=0.5)
    assert path.header.frame_id == "base" and stamp_to_seconds(path.header.stamp) == 42.5
    assert len(path.poses) == len(t)
    got = np.array([fields(p) for p in path.poses])
    np.testing.assert_allclose(got, poses.to_frame(frame, plan), atol=1e-12)
    stamps = np.array([stamp_to_seconds(p.header.stamp) for p in path.poses])
    np.testing.assert_allclose(stamps, 42.5 + t, atol=2e-9)  # each pose stamped when it is to be reached
    assert {p.header.frame_id for p in path.poses} == {"base"}
