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

"""msg_adapters: ROS messages <-> numpy, with the physical meaning of every field."""

import array
import math
import tracemalloc

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Pose, PoseStamped
import numpy as np
import pytest
from std_msgs.msg import Float64MultiArray

from ccdmp_ros.core.errors import CCDMPError
from msg_adapters import (check_pose, fill_float64_multi_array, fill_pose_stamped, pose_stamped_to_array,
                          pose_to_pose_stamped, seconds_to_stamp, stamp_to_seconds)


def _msg(x=1.0, y=-2.0, z=0.5, q=(0.0, 0.0, 0.0, 1.0), sec=12, nanosec=250_000_000, frame="world"):
    m = PoseStamped()
    m.header.stamp.sec = sec
    m.header.stamp.nanosec = nanosec
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = x, y, z
    (m.pose.orientation.x, m.pose.orientation.y,
     m.pose.orientation.z, m.pose.orientation.w) = q
    return m


def test_pose_stamped_to_array_reads_ros_order_and_stamp():
    s = math.sqrt(0.5)
    stamp, pose = pose_stamped_to_array(_msg(q=(0.0, 0.0, s, s)))
    assert stamp == pytest.approx(12.25, abs=1e-12)
    np.testing.assert_allclose(pose, [1.0, -2.0, 0.5, 0.0, 0.0, s, s], atol=1e-15)


def test_quaternion_is_normalised_on_the_way_in():
    _, pose = pose_stamped_to_array(_msg(q=(0.0, 0.0, 2.0, 2.0)))
    assert np.linalg.norm(pose[3:]) == pytest.approx(1.0, abs=1e-15)
    np.testing.assert_allclose(pose[3:], [0, 0, math.sqrt(0.5), math.sqrt(0.5)], atol=1e-15)


def test_zero_quaternion_is_passed_through_for_check_pose():
    _, pose = pose_stamped_to_array(_msg(q=(0.0, 0.0, 0.0, 0.0)))
    assert np.all(pose[3:] == 0.0)
    assert "quaternion" in check_pose(pose)


def test_pose_stamped_to_array_fills_out_in_place():
    out = np.zeros(7)
    _, pose = pose_stamped_to_array(_msg(), out=out)
    assert pose is out
    assert out[0] == 1.0 and out[6] == 1.0


def test_plain_pose_is_accepted_with_zero_stamp():
    p = Pose()
    p.position.x = 3.0
    p.orientation.w = 1.0
    stamp, pose = pose_stamped_to_array(p)
    assert stamp == 0.0 and pose[0] == 3.0


def test_fill_and_read_back_round_trip():
    rng = np.random.default_rng(0)
    msg = PoseStamped()
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        pose = np.concatenate([rng.normal(size=3) * 10, q])
        t = float(rng.uniform(0, 2e9))
        fill_pose_stamped(msg, pose, t, "map")
        stamp, back = pose_stamped_to_array(msg)
        np.testing.assert_allclose(back, pose, atol=1e-12)
        assert abs(stamp - t) < 1e-6  # float64 at 2e9 s resolves ~0.24 us
        assert msg.header.frame_id == "map"
        assert 0 <= msg.header.stamp.nanosec < 1_000_000_000


def test_fill_pose_stamped_allocates_nothing_that_stays():
    msg = PoseStamped()
    pose = np.array([1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0])
    fill_pose_stamped(msg, pose, 1.0, "world")
    tracemalloc.start()
    before = tracemalloc.take_snapshot()
    for k in range(5000):
        pose[0] = k * 1e-3
        fill_pose_stamped(msg, pose, 100.0 + k * 1e-3, "world")
    after = tracemalloc.take_snapshot()
    tracemalloc.stop()
    grown = sum(s.size_diff for s in after.compare_to(before, "filename") if s.size_diff > 0)
    assert grown < 4096
    assert msg.pose.position.x == pytest.approx(4.999)


def test_pose_to_pose_stamped():
    msg = pose_to_pose_stamped([0.1, 0.2, 0.3, 0.0, 1.0, 0.0, 0.0], 5.5, "world")
    assert isinstance(msg, PoseStamped)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (5, 500_000_000)
    assert msg.pose.orientation.y == 1.0 and msg.pose.position.z == 0.3
    with pytest.raises(CCDMPError, match="shape"):
        pose_to_pose_stamped([0.0, 0.0, 0.0], 0.0, "world")


@pytest.mark.parametrize(
    "s, sec, nanosec",
    [
        (0.0, 0, 0),
        (1.5, 1, 500_000_000),
        (-0.25, -1, 750_000_000),
        (2.9999999999, 3, 0),  # rounds up into the next second, never nanosec == 1e9
        (1_700_000_000.123456, 1_700_000_000, 123_456_001),
    ],
)
def test_seconds_to_stamp(s, sec, nanosec):
    st = seconds_to_stamp(s)
    assert st.sec == sec
    assert abs(st.nanosec - nanosec) <= 1
    assert stamp_to_seconds(st) == pytest.approx(s, abs=1e-6)


def test_seconds_to_stamp_in_place_and_refusals():
    out = Time()
    assert seconds_to_stamp(7.25, out=out) is out and out.sec == 7
    for bad in (float("nan"), float("inf"), 3e9):
        with pytest.raises(CCDMPError):
            seconds_to_stamp(bad)


def test_stamp_to_seconds_accepts_rclpy_time():
    from rclpy.time import Time as RclTime

    assert stamp_to_seconds(RclTime(seconds=3, nanoseconds=5)) == pytest.approx(3.000000005)


@pytest.mark.parametrize(
    "pose, word",
    [
        ([0, 0, 0, 0, 0, 0, 1], None),
        ([0, 0, 0, 0, 0, 0, 1e-3], None),
        ([float("nan"), 0, 0, 0, 0, 0, 1], "NaN"),
        ([0, 0, float("inf"), 0, 0, 0, 1], "Inf"),
        ([0, 0, 0, 0, 0, 0, 0], "quaternion"),
        ([0, 0, 0, 1e-9, 0, 0, 0], "quaternion"),
        ([0, 0, 0], "shape"),
        (np.zeros((2, 7)), "shape"),
        ("abc", "numeric"),
    ],
)
def test_check_pose(pose, word):
    reason = check_pose(np.asarray(pose) if not isinstance(pose, str) else pose)
    if word is None:
        assert reason is None
    else:
        assert word in reason and "\n" not in reason


def test_fill_float64_multi_array_in_place_and_resize():
    msg = Float64MultiArray()
    fill_float64_multi_array(msg, np.array([0.1, 0.2, 3.0]), label="phase")
    data = msg.data
    assert isinstance(data, array.array) and list(data) == [0.1, 0.2, 3.0]
    assert msg.layout.dim[0].label == "phase" and msg.layout.dim[0].size == 3
    fill_float64_multi_array(msg, [1.0, 2.0, 4.0], label="phase")
    assert msg.data is data and list(msg.data) == [1.0, 2.0, 4.0]
    fill_float64_multi_array(msg, [5.0])
    assert list(msg.data) == [5.0]


def test_works_on_rosbags_messages_too():
    from ccdmp_ros.io.bags import get_typestore

    store = get_typestore()
    T = store.types
    m = T["geometry_msgs/msg/PoseStamped"](
        header=T["std_msgs/msg/Header"](stamp=T["builtin_interfaces/msg/Time"](sec=2, nanosec=5), frame_id="w"),
        pose=T["geometry_msgs/msg/Pose"](
            position=T["geometry_msgs/msg/Point"](x=1.0, y=2.0, z=3.0),
            orientation=T["geometry_msgs/msg/Quaternion"](x=0.0, y=0.0, z=0.0, w=2.0),
        ),
    )
    stamp, pose = pose_stamped_to_array(m)
    assert stamp == pytest.approx(2.000000005)
    np.testing.assert_allclose(pose, [1, 2, 3, 0, 0, 0, 1])
