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

"""leader_tracker over real DDS: priority, staleness, drop rules, parameters, other frames, replays."""

from __future__ import annotations

import math
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rcl_interfaces.msg import Log
from rclpy.parameter import Parameter

from ccdmp_ros.nodes.leader_tracker import LeaderTracker
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.data import compose, yaw_quat
from helpers.domains import ros_env
from helpers.nodes import PoseStreamer, process_output, REPO, RosHarness, start_node_process, stop_process
from helpers.rates import tick_rate
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds

IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def pose_at(x, y=0.0, z=0.0, q=(0.0, 0.0, 0.0, 1.0)):
    return np.array([x, y, z, *q], dtype=float)


def stream(h, topic, x, rate_hz=200.0):
    """Return a partner pose stream at ``x`` (its ``pose`` can be changed), not started."""
    return PoseStreamer(h.node, topic, pose_at(x), rate_hz=rate_hz)


@pytest.fixture
def harness(ros_domain):
    h = RosHarness(domain_id=ros_domain)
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
                               "old_stamp": 1, "malformed": 1, "out_of_range": 0, "future_stamp": 0}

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


def test_bad_startup_parameter_exits_2(tmp_path, ros_domain):
    proc = start_node_process("leader_tracker", ros_domain, {"rate_hz": -1.0})
    try:
        proc.wait(timeout=30)
    finally:
        stop_process(proc)
    text = process_output(proc)
    assert proc.returncode == 2, text
    assert "rate_hz must be a finite number > 0" in text


@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM])
def test_tracker_process_clean_exit(signum, ros_domain):
    """The tracker as its own process: tracks, and exits 0 on SIGINT and on SIGTERM."""
    proc = start_node_process("leader_tracker", ros_domain, {"partner_topics": ["/lx/a"],
                                                             "output_topic": "/lx/out",
                                                             "rate_hz": 50.0})
    h = RosHarness(domain_id=ros_domain)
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


def frame_entry(frame, pose):
    """Return a ``static_frames`` entry: the frame and its 7 numbers, written to round-trip exactly."""
    return " ".join([frame] + [repr(float(v)) for v in pose])


def test_partner_in_a_static_frame_is_transformed(harness):
    """A pose in a frame of static_frames comes out in world_frame; an unknown frame is dropped, named."""
    h = harness
    camera = np.concatenate([[0.5, -0.2, 1.1], yaw_quat(0.7)])
    tracker = make_tracker(h, partner_topics=["/lf/a"], output_topic="/lf/out", rate_hz=200.0,
                           stale_timeout_s=5.0, static_frames=[frame_entry("camera", camera)])
    assert tracker.params["static_frames"] == [frame_entry("camera", camera)]
    out = h.poses("/lf/out", frame=True)
    rosout = h.log("/rosout", Log, lambda m: (m.name, m.msg))
    pub = h.node.create_publisher(PoseStamped, "/lf/a", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1
                      and tracker.count_subscribers("/lf/out") >= 1)

    seen = np.concatenate([[0.3, 0.1, -0.05], yaw_quat(-0.4)])
    pub.publish(pose_to_pose_stamped(seen, 20.0, "camera"))
    assert h.wait_for(lambda: out.last() is not None and out.last()[1] == 20.0, 5)
    assert out.last()[3] == "world"
    np.testing.assert_allclose(out.last()[2], compose(camera, seen), rtol=0, atol=1e-9)
    assert tracker.transformed == 1

    # A frame with no known pose is still dropped, with a warning that names it.
    pub.publish(pose_to_pose_stamped(pose_at(5.0), 21.0, "gripper_cam"))
    assert h.wait_for(lambda: tracker.dropped["frame"] == 1, 5)
    assert h.wait_for(lambda: any("'gripper_cam'" in m for _t, _n, m in rosout.snapshot()), 5), rosout.snapshot()
    time.sleep(0.05)
    assert out.last()[1] == 20.0
    # World poses pass as before.
    pub.publish(pose_to_pose_stamped(pose_at(1.0), 22.0, "world"))
    assert h.wait_for(lambda: out.last()[1] == 22.0, 5)
    np.testing.assert_allclose(out.last()[2], pose_at(1.0))

    # static_frames at run time: a bad entry is refused with the reason, a good list takes effect.
    for value, words in [(["camera 1 2 3"], "static_frames has a bad entry: static frame 'camera 1 2 3': expected"),
                         (["camera 1 2 x 0 0 0 1"], "are not all numbers"),
                         (["camera 0 0 0 0 0 0 0"], "zero quaternion"),
                         (["camera 0 0 0 0 0 0 1", "camera 1 0 0 0 0 0 1"], "'camera' is listed twice"),
                         ("camera 0 0 0 0 0 0 1", "must be a list")]:
        (res,) = h.set_params("leader_tracker", {"static_frames": value})
        assert not res.successful, value
        assert words in res.reason, res.reason
    assert tracker.params["static_frames"] == [frame_entry("camera", camera)]
    table = np.array([1.0, 2.0, 0.0, 0.0, 0.0, 0.0, 1.0])
    (res,) = h.set_params("leader_tracker", {"static_frames": [frame_entry("table", table)]})
    assert res.successful, res.reason
    pub.publish(pose_to_pose_stamped(seen, 23.0, "table"))
    assert h.wait_for(lambda: out.last()[1] == 23.0, 5)
    np.testing.assert_allclose(out.last()[2], compose(table, seen), rtol=0, atol=1e-9)
    pub.publish(pose_to_pose_stamped(seen, 24.0, "camera"))  # no longer known
    assert h.wait_for(lambda: tracker.dropped["frame"] == 2, 5)


@pytest.mark.parametrize("entry, words", [("camera 1 2 3", "expected 'FRAME x y z qx qy qz qw'"),
                                          ("camera 0 0 0 0 0 0 0", "zero quaternion")])
def test_bad_static_frame_at_startup_exits_2(entry, words, ros_domain):
    proc = start_node_process("leader_tracker", ros_domain, {"static_frames": [entry]})
    try:
        proc.wait(timeout=30)
    finally:
        stop_process(proc)
    text = process_output(proc)
    assert proc.returncode == 2, text
    assert "static_frames has a bad entry" in text and words in text, text


def test_replays_start_a_fresh_ordering(harness):
    """
    Stamps jumping back by more than stale_timeout_s, or a stale source, restart the ordering.

    Small backward steps (messages out of order) are still dropped.
    """
    h = harness
    tracker = make_tracker(h, partner_topics=["/lr/a"], output_topic="/lr/out", rate_hz=200.0,
                           stale_timeout_s=0.4)
    out = h.poses("/lr/out", frame=True)
    pub = h.node.create_publisher(PoseStamped, "/lr/a", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1
                      and tracker.count_subscribers("/lr/out") >= 1)

    def send(x, stamp):
        pub.publish(pose_to_pose_stamped(pose_at(x), stamp, "world"))

    send(1.0, 100.0)
    assert h.wait_for(lambda: out.last() is not None and out.last()[1] == 100.0, 5)
    send(2.0, 99.7)  # 0.3 s back while fresh: out of order
    assert h.wait_for(lambda: tracker.dropped["old_stamp"] == 1, 5)
    send(3.0, 50.0)  # 50 s back: the stamps jumped (a replay restarted)
    assert h.wait_for(lambda: out.last()[1] == 50.0, 5)
    np.testing.assert_allclose(out.last()[2], pose_at(3.0))
    send(4.0, 49.9)  # a small step back from the new ordering: still out of order
    assert h.wait_for(lambda: tracker.dropped["old_stamp"] == 2, 5)
    send(5.0, 50.1)
    assert h.wait_for(lambda: out.last()[1] == 50.1, 5)
    # Stale, then back 0.2 s earlier (less than the timeout): the source starts a fresh ordering.
    assert h.wait_for(lambda: tracker.active_topic is None, 5)
    send(6.0, 49.9)
    assert h.wait_for(lambda: out.last()[1] == 49.9, 5)
    np.testing.assert_allclose(out.last()[2], pose_at(6.0))
    assert tracker.fresh_orderings == 2
    assert tracker.dropped["old_stamp"] == 2


def partner_bag(path, t0=1000.0, duration=1.5, rate_hz=100.0):
    """Write a partner moving along x from 0.2 to 0.7 m as /partner/pose; return (stamps, poses)."""
    from ccdmp_ros.io.bags import write_pose_bag

    t = t0 + np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    poses = np.array([pose_at(0.2 + 0.5 * (s - t0) / duration, 0.1, 1.0) for s in t])
    write_pose_bag(str(path), {"/partner/pose": (t, poses, "world")})
    return t, poses


@pytest.mark.solo  # a best-effort tracker fed by a player: beside another worker it lost a fifth of a pass
def test_bag_played_twice_is_followed_twice(harness, tmp_path):
    """``ccdmp play`` of the same bag twice: the tracker's output follows the partner both times."""
    h = harness
    tracker = make_tracker(h, rate_hz=100.0, stale_timeout_s=0.5)
    out = h.poses("/ccdmp/leader_pose", frame=True)
    stamps, poses = partner_bag(tmp_path / "partner")
    span = stamps[-1] - stamps[0]
    env = ros_env(h.domain_id)
    passes = []
    for k in range(2):
        t_start = time.monotonic()
        run = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "play", str(tmp_path / "partner"),
                              "--wait", "10", "--settle", "1.0"],
                             env=env, cwd=REPO, capture_output=True, text=True, timeout=60)
        assert run.returncode == 0, run.stdout + run.stderr
        # the pass is over once the source went stale and the output stopped
        assert h.wait_for(lambda: tracker.active_topic is None, 5), k
        passes.append(out.since(t_start))
    for k, got in enumerate(passes):
        got_stamps = np.array([it[1] for it in got])
        assert len(got) > 0, f"pass {k + 1}: no output"
        # The pass's poses come out: its stamps cover the bag, in order, at the tracker's rate.
        assert got_stamps[0] - stamps[0] < 0.1 and stamps[-1] - got_stamps[-1] < 0.05, (k, got_stamps[[0, -1]])
        assert np.all(np.diff(got_stamps) >= 0), k
        moving = [it for it in got if it[1] < stamps[-1]]
        # at the tracker's rate: its outputs carry the bag's 100 Hz stamps, one per tick (counted on that grid)
        rate = tick_rate([it[1] for it in moving])
        assert 85 <= rate <= 115, (k, rate)
        assert len(np.unique(got_stamps)) >= 0.8 * len(stamps), (k, len(np.unique(got_stamps)))
        # Each output is the partner's pose of its stamp.
        for it in got[::10]:
            i = int(np.argmin(np.abs(stamps - it[1])))
            np.testing.assert_allclose(it[2], poses[i], atol=1e-12)
        assert got[-1][2][0] == pytest.approx(0.7, abs=0.02)  # the end of the motion
        assert span > 1.0
    assert tracker.fresh_orderings >= 1
    assert tracker.dropped["old_stamp"] == 0
