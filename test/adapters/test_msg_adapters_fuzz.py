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
Hostile poses into the pose adapters of msg_adapters: a usable pose out, or a refusal with its reason.

Every pose a node accepts goes through :func:`msg_adapters.accept_pose_stamped` (serialized
messages) or :func:`msg_adapters.pose_stamped_to_array` with :func:`msg_adapters.check_pose`
(message objects, bags). Whatever the numbers -- NaN, Inf, 1e200, zero, subnormal, unnormalised or
sign-flipped quaternions -- the outcome is either a pose with finite coordinates within
``MAX_POSITION_M`` and a unit quaternion representing the same rotation as the one sent, or a
refusal of a known kind with a one-line reason; never another exception.
"""

import math

from geometry_msgs.msg import PoseStamped
from hypothesis import given, settings, strategies as st
import numpy as np
from rclpy.serialization import serialize_message

from ccdmp_ros.core import poses
from ccdmp_ros.core.errors import CCDMPError
from msg_adapters import accept_pose_stamped, check_pose, decode_pose_stamped, pose_refusal, pose_stamped_to_array

FUZZ = settings(max_examples=250, deadline=None)
KINDS = {"non_finite", "zero_quaternion", "out_of_range"}
M = poses.MAX_POSITION_M

#: Numbers a broken tracker sends: the edges of float64 and of the package's rules.
edges = st.sampled_from([0.0, -0.0, 1.0, -1.0, 1e-6, 5e-7, 1e-200, 5e-324, 1e150, 1e154, 1e155, 1e200,
                         -1e200, 1.7976931348623157e308, math.nan, math.inf, -math.inf, M,
                         math.nextafter(M, math.inf), -M, math.nextafter(-M, -math.inf)])
anything = st.one_of(edges, st.floats(allow_nan=True, allow_infinity=True), st.floats(-3.0, 3.0))


@st.composite
def quaternions(draw):
    """Draw a unit, scaled (unnormalised), sign-flipped, zero, tiny, huge or arbitrary quaternion."""
    kind = draw(st.sampled_from(["unit", "scaled", "flipped", "zero", "arbitrary"]))
    if kind == "arbitrary":
        return draw(st.lists(anything, min_size=4, max_size=4))
    if kind == "zero":
        return [0.0, 0.0, 0.0, draw(st.sampled_from([0.0, 1e-7, 1e-200, -0.0]))]
    q = np.array(draw(st.lists(st.floats(-1.0, 1.0), min_size=4, max_size=4)))
    n = np.linalg.norm(q)
    q = q / n if n > 1e-3 else np.array([0.0, 0.0, 0.0, 1.0])
    if kind == "scaled":
        q = q * draw(st.sampled_from([1e-5, 0.5, 2.0, 1e3, 1e150, 1e200]))
    elif kind == "flipped":
        q = -q
    return [float(v) for v in q]


positions = st.one_of(st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3),
                      st.lists(anything, min_size=3, max_size=3))


def message(values, sec=5, nsec=0, frame="world"):
    m = PoseStamped()
    m.header.frame_id = frame
    m.header.stamp.sec = sec
    m.header.stamp.nanosec = nsec
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = values
    return m


def assert_usable_or_refused(sent, out, kind, reason):
    """Check the adapters' contract on one pose ``sent`` (7 floats), read into ``out``."""
    expected = poses.pose_problem(sent)
    if kind is None:
        assert expected is None, (sent, expected)
        assert reason is None
        assert all(math.isfinite(v) for v in out)
        assert all(-M <= v <= M for v in out[:3])
        assert list(out[:3]) == list(sent[:3])  # positions pass untouched
        assert abs(math.sqrt(sum(v * v for v in out[3:])) - 1.0) < 1e-12
        # the same rotation, the same sign: the quaternion as sent, divided by its (positive) norm
        q = np.array(sent[3:])
        k = q[np.argmax(np.abs(q))]
        assert np.dot(out[3:], q / abs(k)) > 0.0
        np.testing.assert_allclose(out[3:], q / np.linalg.norm(q / abs(k)) / abs(k), rtol=1e-12, atol=1e-15)
    else:
        assert kind in KINDS, kind
        assert expected is not None, sent
        assert reason == f"pose {expected}"
        assert reason and "\n" not in reason


@FUZZ
@given(positions, quaternions())
def test_serialized_pose_is_usable_or_refused_with_its_reason(position, q):
    sent = [float(v) for v in position + q]
    raw = serialize_message(message(sent))
    out = np.zeros(7)
    stamp, kind, reason = accept_pose_stamped(raw, out, b"world")
    assert (stamp is None) == (kind is not None)
    if stamp is not None:
        assert stamp == 5_000_000_000
    assert_usable_or_refused(sent, out, kind, reason)


@FUZZ
@given(positions, quaternions())
def test_message_object_pose_is_usable_or_refused_with_its_reason(position, q):
    sent = [float(v) for v in position + q]
    stamp, out = pose_stamped_to_array(message(sent))
    assert stamp == 5.0
    kind, reason = pose_refusal(out)
    assert reason == check_pose(out)
    assert_usable_or_refused(sent, out, kind, reason)


@FUZZ
@given(positions, quaternions())
def test_the_scalar_path_gives_a_usable_pose_or_the_packages_error(position, q):
    """normalized_scalar (the node parameters' and the online step's path): a unit pose or a CCDMPError."""
    sent = [float(v) for v in position + q]
    try:
        got = poses.normalized_scalar(sent, "leader pose")
    except CCDMPError as exc:
        assert str(exc) == f"leader pose {poses.pose_problem(sent)}"
        return
    assert_usable_or_refused(sent, np.array(got), None, None)


@settings(max_examples=300, deadline=None)
@given(st.one_of(st.binary(max_size=120),
                 st.tuples(positions, quaternions(), st.integers(0, 100)).map(
                     lambda a: serialize_message(message([float(v) for v in a[0] + a[1]]))[:a[2]])))
def test_broken_bytes_are_malformed_never_an_exception(raw):
    """Random or truncated bytes: decode raises only the package's error; accept refuses them."""
    out = np.zeros(7)
    try:
        decode_pose_stamped(raw, out)
    except CCDMPError:
        pass
    stamp, kind, reason = accept_pose_stamped(raw, out, b"world")
    assert (stamp is None) == (kind is not None)
    if kind is not None:
        assert kind in KINDS | {"malformed", "frame"}
        assert reason and "\n" not in reason


def test_huge_positions_are_refused_with_the_coordinate():
    raw = serialize_message(message([1e200, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]))
    assert accept_pose_stamped(raw, np.zeros(7), b"world") == (
        None, "out_of_range", "pose has a position beyond 1e+07 m of the origin (x = 1e+200 m)")
    raw = serialize_message(message([0.0, 0.0, 0.0, 1e200, 0.0, 0.0, 1.0]))
    assert accept_pose_stamped(raw, np.zeros(7), b"world") == (
        None, "out_of_range", "pose has a quaternion whose norm overflows")
    # the largest accepted coordinate, and just past it
    ok = serialize_message(message([M, -M, 0.0, 0.0, 0.0, 0.0, 1.0]))
    assert accept_pose_stamped(ok, np.zeros(7), b"world")[1] is None
    bad = serialize_message(message([0.0, 0.0, math.nextafter(M, math.inf), 0.0, 0.0, 0.0, 1.0]))
    assert accept_pose_stamped(bad, np.zeros(7), b"world")[1] == "out_of_range"
