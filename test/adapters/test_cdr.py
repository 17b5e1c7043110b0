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

"""The serialized-message codecs of msg_adapters.cdr agree with rclpy's own serialization."""
import math

from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rclpy import serialization as rclpy_serialization
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from ccdmp_ros.core.errors import CCDMPError
from msg_adapters import decode_pose_stamped, Float64ArrayEncoder, PoseStampedEncoder

finite = st.floats(-1e6, 1e6, allow_nan=False)
frames = st.text(alphabet="abcdefghijklmnopqrstuvwxyz_/0123456789", max_size=24)


def message(frame, sec, nsec, values):
    m = PoseStamped()
    m.header.frame_id = frame
    m.header.stamp.sec = sec
    m.header.stamp.nanosec = nsec
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values
    return m


@settings(max_examples=60, deadline=None)
@given(frames, st.integers(0, 2**31 - 1), st.integers(0, 10**9 - 1), st.lists(finite, min_size=7, max_size=7))
def test_decode_reads_what_rclpy_writes(frame, sec, nsec, values):
    raw = rclpy_serialization.serialize_message(message(frame, sec, nsec, values))
    out = np.zeros(7)
    stamp_ns, fid = decode_pose_stamped(raw, out)
    assert stamp_ns == sec * 10**9 + nsec
    assert fid == frame.encode()
    np.testing.assert_array_equal(out[:3], values[:3])
    q = np.array(values[3:])
    n = np.linalg.norm(q)
    if n >= 1e-6:
        np.testing.assert_allclose(out[3:], q / n, rtol=1e-12, atol=1e-15)


@settings(max_examples=60, deadline=None)
@given(frames, st.integers(0, 2**31 * 10**9 - 1), st.lists(finite, min_size=7, max_size=7))
def test_encode_is_read_back_by_rclpy(frame, stamp_ns, values):
    raw = PoseStampedEncoder(frame).encode_ns(np.array(values), stamp_ns)
    m = rclpy_serialization.deserialize_message(raw, PoseStamped)
    assert m.header.frame_id == frame
    assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == stamp_ns
    p, q = m.pose.position, m.pose.orientation
    assert [p.x, p.y, p.z, q.x, q.y, q.z, q.w] == values


def test_big_endian_messages_are_read():
    raw = bytearray(rclpy_serialization.serialize_message(message("world", 5, 7, [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0])))
    # rewrite as big-endian CDR: header, stamp, string length and the doubles
    import struct
    be = bytearray(raw)
    be[1] = 0
    sec, nsec, ln = struct.unpack_from("<iII", raw, 4)
    struct.pack_into(">iII", be, 4, sec, nsec, ln)
    off = len(raw) - 56
    struct.pack_into(">7d", be, off, *struct.unpack_from("<7d", raw, off))
    out = np.zeros(7)
    stamp_ns, fid = decode_pose_stamped(bytes(be), out)
    assert stamp_ns == 5 * 10**9 + 7 and fid == b"world"
    np.testing.assert_array_equal(out, [1, 2, 3, 0, 0, 0, 1])


@pytest.mark.parametrize("raw", [b"", b"\x00\x01\x00\x00", b"\x07\x01\x00\x00" + bytes(80),
                                 b"\x00\x01\x00\x00" + bytes(12), b"\x00\x01\x00\x00" + bytes(8) + b"\xff\xff\x00\x00"])
def test_malformed_bytes_are_refused_with_a_reason(raw):
    with pytest.raises(CCDMPError) as e:
        decode_pose_stamped(raw, np.zeros(7))
    assert "PoseStamped" in str(e.value) and "\n" not in str(e.value)


def test_zero_quaternion_is_passed_through_for_check_pose():
    from msg_adapters import check_pose

    raw = rclpy_serialization.serialize_message(message("world", 1, 0, [0, 0, 0, 0, 0, 0, 0]))
    out = np.zeros(7)
    decode_pose_stamped(raw, out)
    assert "quaternion" in check_pose(out)


def test_float64_array_encoder_keeps_layout_and_writes_values():
    t = Float64MultiArray()
    t.layout.dim = [MultiArrayDimension(label="leader_phase,follower_phase,seconds_since_start", size=3, stride=3)]
    t.data = [0.0, 0.0, 0.0]
    enc = Float64ArrayEncoder(t)
    for values in ([0.5, 1.25, 3.0], [math.pi, -1e300, 0.0]):
        m = rclpy_serialization.deserialize_message(enc.encode(np.array(values)), Float64MultiArray)
        assert list(m.data) == values
        assert m.layout.dim[0].label == t.layout.dim[0].label and m.layout.dim[0].size == 3


def test_stamps_outside_builtin_time_are_refused():
    with pytest.raises(CCDMPError):
        PoseStampedEncoder("world").encode_ns(np.zeros(7), 2**31 * 10**9)
    with pytest.raises(CCDMPError):
        PoseStampedEncoder("world").encode(np.zeros(7), math.nan)


@pytest.mark.parametrize("frame,values,kind", [
    ("world", [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0], None),
    ("camera", [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0], "frame"),
    ("world", [math.nan, 0.2, 0.3, 0.0, 0.0, 0.0, 1.0], "non_finite"),
    ("world", [0.1, 0.2, 0.3, 0.0, 0.0, 0.0, 0.0], "zero_quaternion"),
])
def test_accept_pose_stamped_applies_the_shared_rules(frame, values, kind):
    from msg_adapters import accept_pose_stamped

    raw = rclpy_serialization.serialize_message(message(frame, 3, 4, values))
    stamp_ns, got, reason = accept_pose_stamped(raw, np.zeros(7), b"world")
    assert got == kind
    assert (stamp_ns == 3 * 10**9 + 4) if kind is None else (stamp_ns is None and "\n" not in reason)
    assert accept_pose_stamped(b"\x00\x01", np.zeros(7), b"world")[1] == "malformed"
