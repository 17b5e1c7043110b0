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

"""leader_tracker over real DDS: priority, staleness, drop rules, parameters."""

from __future__ import annotations

import math
import signal
import subprocess
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter

from ccdmp_ros.nodes.leader_tracker import LeaderTracker
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from msg_adapters import pose_to_pose_stamped
from node_helpers import PoseStreamer, process_output, RosHarness, start_node_process, stop_process

IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def pose_at(x, y=0.0, z=0.0, q=(0.0, 0.0, 0.0, 1.0)):
    return np.array([x, y, z, *q], dtype=float)


def stream(h, topic, x, rate_hz=200.0):
    """Return a partner pose stream at ``x`` (its ``pose`` can be changed), not started."""
    return PoseStreamer(h.node, topic, pose_at(x), rate_hz=rate_hz)


@pytest.fixture
def harness():
    h = RosHarness(domain_id=80)
    yield h
    h.close()


def make_tracker(h, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return h.add_node(LeaderTracker(context=h.context, parameter_overrides=overrides))


def test_priority_and_staleness(harness):
    h = harness
    tracker = make_tracker(h, partner_topics=["/lt/a", "/lt/b"], output_topic="/lt/out",
                           rate_hz=100.0, stale_timeout_s=0.3)
    out = h.poses("/lt/out", frame=True)
    a = stream(h, "/lt/a", x=1.0)
    b = stream(h, "/lt/b", x=2.0)
    assert h.wait_for(lambda: tracker.count_publishers("/lt/b") >= 1
                      and tracker.count_subscribers("/lt/out") >= 1)

    # Nothing published while no partner was ever seen.
    time.sleep(0.3)
    assert out.last() is None

    # Only the low-priority source: it is tracked.
    b.start()
    assert h.wait_for(lambda: out.last() is not None and out.last()[2][0] == 2.0, 5)
    t0 = time.monotonic()
    time.sleep(1.0)
    got = out.since(t0)
    assert all(it[2][0] == 2.0 for it in got)
    assert all(it[3] == "world" for it in got)
    # Output at rate_hz (100 Hz) regardless of the 200 Hz input: 1 s gives about 100.
    assert 80 <= len(got) <= 115, len(got)

    # The high-priority source appears: it wins.
    a.start()
    assert h.wait_for(lambda: out.last()[2][0] == 1.0, 5)
    assert tracker.active_topic == "/lt/a"
    t0 = time.monotonic()
    time.sleep(0.5)
    assert all(it[2][0] == 1.0 for it in out.since(t0))

    # It goes stale: back to the low-priority one, after about stale_timeout_s.
    a.stop()
    t_stop = time.monotonic()
    assert h.wait_for(lambda: out.last()[2][0] == 2.0, 5)
    switch = next(it[0] for it in out.since(t_stop) if it[2][0] == 2.0) - t_stop
    assert 0.2 <= switch <= 0.8, switch

    # All stale: the output stops.
    b.stop()
    t_stop = time.monotonic()
    time.sleep(1.0)
    late = [it for it in out.since(t_stop) if it[0] > t_stop + 0.5]
    assert late == [], f"{len(late)} poses published while every partner was stale"
    assert tracker.active_topic is None


def test_drop_rules(harness):
    h = harness
    tracker = make_tracker(h, partner_topics=["/ld/a"], output_topic="/ld/out",
                           rate_hz=200.0, stale_timeout_s=5.0)
    out = h.poses("/ld/out", frame=True)
    pub = h.node.create_publisher(PoseStamped, "/ld/a", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1
                      and tracker.count_subscribers("/ld/out") >= 1)

    pub.publish(pose_to_pose_stamped(pose_at(1.0), 10.0, "world"))
    assert h.wait_for(lambda: out.last() is not None and out.last()[1] == 10.0, 5)
    # The output carries the sample's own stamp and frame.
    assert out.last()[3] == "world"
    np.testing.assert_allclose(out.last()[2], pose_at(1.0))

    bad = []
    m = pose_to_pose_stamped(pose_at(1.0), 11.0, "world")
    m.pose.position.x = math.nan
    bad.append(("non_finite", m))
    m = pose_to_pose_stamped(pose_at(1.0), 11.0, "world")
    m.pose.position.z = math.inf
    bad.append(("non_finite", m))
    bad.append(("zero_quaternion",
                pose_to_pose_stamped(pose_at(7.0, q=(0.0, 0.0, 0.0, 0.0)), 11.0, "world")))
    bad.append(("frame", pose_to_pose_stamped(pose_at(8.0), 11.0, "camera")))
    bad.append(("old_stamp", pose_to_pose_stamped(pose_at(9.0), 9.5, "world")))
    # serialized bytes that are no PoseStamped (a truncated message)
    bad.append(("malformed", b"\x00\x01\x00\x00" + bytes(12)))
    for kind, msg in bad:
        before = tracker.dropped[kind]
        pub.publish(msg)
        assert h.wait_for(lambda: tracker.dropped[kind] == before + 1, 5), kind
    # None of them reached the output: still the first pose, still its stamp.
    t0 = time.monotonic()
    time.sleep(0.1)
    recent = out.since(t0)
    assert recent and all(it[1] == 10.0 for it in recent)
    np.testing.assert_allclose(recent[-1][2], pose_at(1.0))
    assert tracker.dropped == {"non_finite": 2, "zero_quaternion": 1, "frame": 1,
                               "old_stamp": 1, "malformed": 1}

    # An equal stamp is not older; a newer one is tracked; quaternions come out normalised.
    pub.publish(pose_to_pose_stamped(pose_at(3.0, q=(0.0, 0.0, 2.0, 0.0)), 12.0, "world"))
    assert h.wait_for(lambda: out.last()[1] == 12.0, 5)
    np.testing.assert_allclose(out.last()[2], pose_at(3.0, q=(0.0, 0.0, 1.0, 0.0)))


def test_bad_parameters_refused_with_reason(harness):
    h = harness
    tracker = make_tracker(h, partner_topics=["/lp/a"], output_topic="/lp/out")
    for name, value, words in [
        ("rate_hz", -5.0, "rate_hz must be a finite number > 0"),
        ("rate_hz", 0, "rate_hz must be a finite number > 0"),
        ("rate_hz", 1e6, "rate_hz must be at most 10000"),
        ("rate_hz", "fast", "rate_hz must be a number"),
        ("stale_timeout_s", math.nan, "stale_timeout_s must be a finite number > 0"),
        ("world_frame", "", "world_frame must be a non-empty string"),
        ("partner_topics", ["/x"], "read-only"),
    ]:
        (res,) = h.set_params("leader_tracker", {name: value})
        assert not res.successful, (name, value)
        assert words in res.reason, res.reason
    assert tracker.params["rate_hz"] == 100.0
    # A good value is accepted, an integer for a double too, and takes effect.
    (res,) = h.set_params("leader_tracker", {"rate_hz": 20})
    assert res.successful, res.reason
    assert h.get_params("leader_tracker", ["rate_hz"]) == [20]
    assert tracker.params["rate_hz"] == 20.0

    out = h.poses("/lp/out", frame=True)
    s = stream(h, "/lp/a", x=0.5)
    s.start()
    try:
        assert h.wait_for(lambda: out.last() is not None, 5)
        t0 = time.monotonic()
        time.sleep(1.0)
        n = len(out.since(t0))
        assert 14 <= n <= 26, n
    finally:
        s.stop()


def test_bad_startup_parameter_exits_2(tmp_path):
    proc = start_node_process("leader_tracker", 81, {"rate_hz": -1.0})
    try:
        proc.wait(timeout=30)
    finally:
        stop_process(proc)
    text = process_output(proc)
    assert proc.returncode == 2, text
    assert "rate_hz must be a finite number > 0" in text


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_tracker_process_clean_exit(signum):
    """The tracker as its own process: tracks, and exits 0 on SIGINT and on SIGTERM."""
    proc = start_node_process("leader_tracker", 82, {"partner_topics": ["/lx/a"],
                                                     "output_topic": "/lx/out",
                                                     "rate_hz": 50.0})
    h = RosHarness(domain_id=82)
    try:
        out = h.poses("/lx/out", frame=True)
        s = stream(h, "/lx/a", x=4.0, rate_hz=100.0)
        assert h.wait_for(lambda: s.pub.get_subscription_count() >= 1, 20), process_output(proc)
        s.start()
        assert h.wait_for(lambda: len(out.items) >= 20, 10), process_output(proc)
        assert out.last()[2][0] == 4.0
        s.stop()
    finally:
        h.close()
        if proc.poll() is None:
            proc.send_signal(signum)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
                raise AssertionError(f"no exit within 10 s of signal {signum}") from None
    assert proc.returncode == 0, process_output(proc)
