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
Hostile pose streams over real DDS: stamps from the future, zero or out of order, and garbage numbers.

A clock glitch on the tracking computer must not lock the partner out, and no pose -- 1e200, NaN,
Inf, a zero quaternion -- may end ``leader_tracker`` or ``ccdmp``, stop their streams or move the goal.
"""

from __future__ import annotations

import math
import time

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter

from ccdmp_ros.nodes.leader_tracker import LeaderTracker
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.data import handover_demo
from helpers.nodes import process_output, RosHarness, start_node_process, stop_process
from helpers.rates import tick_rate
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds

DAY = 86400.0
#: The tracker's output resumes within this of the first good pose after a bad one (s): a few
#: output periods at 200 Hz, with room for a loaded machine.
RESUME_BOUND_S = 0.1


def pose_at(x, q=(0.0, 0.0, 0.0, 1.0)):
    return np.array([x, 0.0, 1.0, *q], dtype=float)


@pytest.fixture
def harness(ros_domain):
    h = RosHarness(domain_id=ros_domain)
    yield h
    h.close()


def make_tracker(h, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return h.add_node(LeaderTracker(context=h.context, parameter_overrides=overrides))


def test_a_pose_from_the_future_is_dropped_and_holds_nothing_back(harness):
    """
    One pose stamped 11 days ahead, then good ones: it never reaches the output, and the output resumes at once.

    A pose stamped 0.4 s ahead (within ``max_future_stamp_s``) is taken, but the ordering is not
    anchored on its stamp: the good poses after it are not dropped as "older" (they were, for 0.4 s).
    """
    h = harness
    tracker = make_tracker(h, partner_topics=["/bf/a"], output_topic="/bf/out", rate_hz=200.0)
    assert tracker.params["max_future_stamp_s"] == 1.0 and tracker.params["stale_timeout_s"] == 0.5
    clock = h.node.get_clock()

    def now():
        return clock.now().nanoseconds * 1e-9

    out = h.poses("/bf/out", clock=now)  # rows (arrival in ROS time, stamp, pose)
    pub = h.node.create_publisher(PoseStamped, "/bf/a", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1 and tracker.count_subscribers("/bf/out") >= 1)

    def stream(x, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            pub.publish(pose_to_pose_stamped(pose_at(x), now(), "world"))
            time.sleep(0.005)

    def resume_after(bad_x, lead_s, x):
        """Publish one pose at ``bad_x`` stamped ``lead_s`` ahead, then good ones at ``x``: (rows, resume s)."""
        pub.publish(pose_to_pose_stamped(pose_at(bad_x), now() + lead_s, "world"))
        t0 = now()
        stream(x, 0.8)
        rows = out.since(t0)
        first = next((r[0] for r in rows if r[2][0] == x), None)
        assert first is not None, f"the output never came back to x = {x}"
        return rows, first - t0

    stream(1.0, 0.5)
    assert h.wait_for(lambda: out.last() is not None and out.last()[2][0] == 1.0, 5)

    rows, resume = resume_after(5.0, 11 * DAY, 2.0)
    assert tracker.dropped["future_stamp"] == 1
    assert all(r[2][0] != 5.0 for r in rows), "the pose from the future was published"
    assert max(r[1] - r[0] for r in rows) < 1.0, "an output stamp lies in the future"
    assert resume < RESUME_BOUND_S, f"output resumed {resume * 1e3:.0f} ms after the glitch"

    rows, resume = resume_after(6.0, 0.4, 3.0)
    assert tracker.dropped["future_stamp"] == 1  # within max_future_stamp_s: taken
    assert tracker.dropped["old_stamp"] == 0, "good poses after it were dropped as older"
    assert resume < RESUME_BOUND_S, f"output resumed {resume * 1e3:.0f} ms after a pose 0.4 s ahead"

    # max_future_stamp_s 0 at run time: a stamp ahead of the node's clock at all is dropped
    (res,) = h.set_params("leader_tracker", {"max_future_stamp_s": 0.0})
    assert res.successful, res.reason
    rows, resume = resume_after(7.0, 0.4, 4.0)
    assert tracker.dropped["future_stamp"] == 2
    assert all(r[2][0] != 7.0 for r in rows)
    assert resume < RESUME_BOUND_S


def test_zero_and_out_of_order_stamps(harness):
    """
    A zero stamp (a publisher that does not stamp) is taken in arrival order and leaves the ordering alone.

    So a pose out of order after it is still dropped (the zero used to restart the ordering at 0,
    letting it through), and a newer one is taken.
    """
    h = harness
    tracker = make_tracker(h, partner_topics=["/bz/a"], output_topic="/bz/out", rate_hz=200.0,
                           stale_timeout_s=5.0)
    out = h.poses("/bz/out")
    pub = h.node.create_publisher(PoseStamped, "/bz/a", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1 and tracker.count_subscribers("/bz/out") >= 1)

    def send(x, stamp):
        pub.publish(pose_to_pose_stamped(pose_at(x), stamp, "world"))

    send(1.0, 100.0)
    assert h.wait_for(lambda: out.last() is not None and out.last()[1] == 100.0, 5)
    send(3.0, 0.0)  # unstamped: taken, published with its zero stamp
    assert h.wait_for(lambda: out.last()[2][0] == 3.0, 5)
    assert out.last()[1] == 0.0 and tracker.unstamped == 1
    send(4.0, 99.9)  # older than the last stamped pose: out of order
    assert h.wait_for(lambda: tracker.dropped["old_stamp"] == 1, 5)
    send(5.0, 100.1)
    assert h.wait_for(lambda: out.last()[1] == 100.1, 5)
    assert all(r[2][0] != 4.0 for r in out.snapshot())
    # equal stamps are not out of order; an all-zero stream is followed
    for x in (6.0, 7.0):
        send(x, 0.0)
        assert h.wait_for(lambda: out.last()[2][0] == x, 5)
    assert tracker.unstamped == 3 and tracker.fresh_orderings == 0
    assert sum(tracker.dropped.values()) == 1


# --------------------------------------------------------------------------- the two nodes, garbage in

@pytest.fixture(scope="module")
def handover_model(tmp_path_factory):
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("models") / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=30, output=str(path))
    return str(path)


GOOD = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
#: Stamp of the poses sent straight to the CCDMP node (s): tells them from the tracker's output.
DIRECT_STAMP = 7.0


def bad_messages(stamp):
    """Garbage poses stamped ``stamp``: (label, message)."""
    def with_values(**fields):
        m = pose_to_pose_stamped(GOOD, stamp, "world")
        for name, v in fields.items():
            part, field = name.split("_")
            setattr(getattr(m.pose, part), field, v)
        return m

    return [
        ("quaternion 1e200", with_values(orientation_x=1e200)),
        ("quaternion -1e200 in w", with_values(orientation_w=-1e200)),
        ("quaternion NaN", with_values(orientation_w=math.nan)),
        ("quaternion Inf", with_values(orientation_y=math.inf)),
        ("zero quaternion", with_values(orientation_w=0.0)),
        ("subnormal quaternion", with_values(orientation_w=5e-324)),
        ("position 1e200", with_values(position_x=1e200)),
        ("position 1.7e308 x3", with_values(position_x=1.7e308, position_y=1.7e308, position_z=1.7e308)),
        ("position -1e8", with_values(position_y=-1e8)),
        ("position NaN", with_values(position_z=math.nan)),
    ]


def test_garbage_poses_leave_both_nodes_alive_and_the_goal_still(handover_model, ros_domain):
    """
    Partner -> leader_tracker -> ccdmp, as processes; garbage on the partner topic and straight into ccdmp.

    For 1.5 s every good partner pose is followed by a bad one on each topic (a 1e200 or NaN
    quaternion, a 1e200 position, ...), and a good pose stamped 11 days ahead or zero: both nodes
    live, the tracker publishes at its rate, the goals come at theirs, stay finite and do not move
    (the leader did not move): no step larger than the converging goal's own just before.
    """
    domain = ros_domain
    tracker = start_node_process("leader_tracker", domain, {"rate_hz": 100.0})
    ccdmp = start_node_process("ccdmp_node", domain, {"model_path": handover_model, "rate_hz": 100.0})
    h = RosHarness(domain_id=domain)
    try:
        leader = h.poses("/ccdmp/leader_pose")
        goals = h.poses("/ccdmp/follower_goal")
        diagnostics = h.log("/diagnostics", DiagnosticArray, lambda m: (
            {s.name: {kv.key: kv.value for kv in s.values} for s in m.status},
            {s.name: s.hardware_id for s in m.status}))
        partner = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
        direct = h.node.create_publisher(PoseStamped, "/ccdmp/leader_pose", STREAM_PUB_QOS)
        assert h.wait_for(lambda: partner.get_subscription_count() >= 1 and direct.get_subscription_count() >= 1,
                          30), process_output(tracker) + process_output(ccdmp)

        def good():
            partner.publish(pose_to_pose_stamped(GOOD, time.time(), "world"))

        def stream_good(seconds):
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                good()
                time.sleep(0.01)

        start = time.monotonic()
        while goals.count() == 0:
            assert time.monotonic() < start + 20.0, (process_output(tracker), process_output(ccdmp))
            stream_good(0.05)
        # the demonstrated motion (2 s) runs and ends; the goal converges to the handover pose
        stream_good(2.5)
        tb = time.monotonic()
        stream_good(0.5)
        t_base_end = time.monotonic()
        base_rows = [r for r in goals.since(tb) if r[0] <= t_base_end]
        base_tracked = [r for r in leader.since(tb) if r[0] <= t_base_end]
        base = np.array([r[2] for r in goals.since(tb)])
        base_step = np.max(np.linalg.norm(np.diff(base[:, :3], axis=0), axis=1))
        before = goals.last()[2].copy()

        bad = bad_messages(DIRECT_STAMP)
        extra = [pose_to_pose_stamped(GOOD, time.time() + 11 * DAY, "world"),
                 pose_to_pose_stamped(GOOD, 0.0, "world")]
        t0 = time.monotonic()
        i = 0
        while time.monotonic() < t0 + 1.5:
            good()
            label, m = bad[i % len(bad)]
            partner.publish(m)
            direct.publish(m)
            if i % 10 == 0:
                direct.publish(extra[(i // 10) % 2])
            i += 1
            time.sleep(0.01)
        t1 = time.monotonic()
        stream_good(0.3)

        assert tracker.poll() is None, process_output(tracker)
        assert ccdmp.poll() is None, process_output(ccdmp)
        # the tracker's own output (its stamps are the partner's, now): at its rate, every pose the good one
        tracked = [r for r in leader.since(t0) if r[0] <= t1 and abs(r[1] - time.time()) < 60.0]
        # counted against the same stream just before the garbage (the machine's own pace), and on the
        # node's tick grid (its stamps): the garbage neither slows nor stalls the nodes
        rate = len(tracked) / (t1 - t0)
        base_rate = len(base_tracked) / (t_base_end - tb)
        assert 0.85 * base_rate <= rate <= 115.0, \
            f"tracker output at {rate:.1f} Hz during the garbage, {base_rate:.1f} before"
        assert all(np.array_equal(r[2], GOOD) for r in tracked)
        rows = [r for r in goals.since(t0) if r[0] <= t1]
        goal_rate = len(rows) / (t1 - t0)
        base_goal_rate = len(base_rows) / (t_base_end - tb)
        assert 0.85 * base_goal_rate <= goal_rate <= 115.0, \
            f"goals at {goal_rate:.1f} Hz during the garbage, {base_goal_rate:.1f} before"
        assert tick_rate([r[1] for r in rows]) == pytest.approx(100.0, rel=0.02), "goals off the node's 100 Hz grid"
        p = np.array([before] + [r[2] for r in rows])
        assert np.all(np.isfinite(p))
        step = np.max(np.linalg.norm(np.diff(p[:, :3], axis=0), axis=1))
        turn = max(2.0 * math.acos(min(1.0, abs(float(np.dot(a, b))))) for a, b in zip(p[:-1, 3:], p[1:, 3:]))
        # no more than the converging goal's own steps just before (plus 10 um)
        assert step < base_step + 1e-5, (f"the goal stepped {step * 1e3:.3f} mm across {i} bad poses "
                                         f"({base_step * 1e3:.3f} mm before)")
        assert turn < 1e-4, f"the goal turned {math.degrees(turn):.4f} degrees across {i} bad poses"
        text_tracker, text_ccdmp = process_output(tracker), process_output(ccdmp)
        assert "dropped a pose on /partner/pose" in text_tracker
        assert "dropped a leader pose" in text_ccdmp
        assert "Traceback" not in text_tracker + text_ccdmp
        # counted by kind in the diagnostics: the tracker's totals, the ccdmp node's per second
        assert h.wait_for(lambda: any("/leader_tracker: partner tracking" in d[1] for d in diagnostics.since(t1)), 5)
        counts = [d[1]["/leader_tracker: partner tracking"] for d in diagnostics.since(t1)
                  if "/leader_tracker: partner tracking" in d[1]][-1]
        assert int(counts["dropped_out_of_range"]) >= i // len(bad) * 4, counts  # 1e200s, 1.7e308, -1e8
        assert int(counts["dropped_non_finite"]) >= i // len(bad) * 3, counts
        assert int(counts["dropped_zero_quaternion"]) >= i // len(bad) * 2, counts

        # each status names the node it comes from as its hardware id (a monitor groups by it)
        def hardware_ids():
            return {name: hw for d in diagnostics.since(t1) for name, hw in d[2].items()}

        assert h.wait_for(lambda: "/ccdmp: goal stream" in hardware_ids(), 5), hardware_ids()
        ids = hardware_ids()
        assert ids["/leader_tracker: partner tracking"] == "/leader_tracker" and ids["/ccdmp: goal stream"] == "/ccdmp"

        def ccdmp_dropped():
            return sum(int(d[1][k]["dropped_leader_poses"]) for d in diagnostics.since(t0) for k in d[1]
                       if k.startswith("/ccdmp: goal stream"))

        assert h.wait_for(lambda: ccdmp_dropped() >= i, 5), (ccdmp_dropped(), i)
    finally:
        h.close()
        rcs = stop_process(tracker), stop_process(ccdmp)
    assert rcs == (0, 0), process_output(tracker) + process_output(ccdmp)
