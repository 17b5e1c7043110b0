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
The ccdmp node on a robot, over real DDS: goals in a base frame, a bounded goal stream, visible state, reloads.

* Goals in a static base frame (``goal_frame`` + ``goal_frame_pose``) are the world goals of the
  same model and leader, transformed (1e-6 m / 1e-6 rad at the same stamps); the twist is the
  same velocity rotated. Without the frame's pose (no tf2 here) the value is refused.
* A partner that teleports 2 m (and turns 90 degrees): the goal moves no faster and accelerates no
  harder than the limits allow, arrives in the time they imply, and the hits are counted and
  reported as WARN in ``/diagnostics``; the normal handover hits no limit with the defaults.
* ``~/state`` (latched) through waiting, running, paused, stopped; ``/diagnostics`` at 1 Hz;
  ``~/planned_path`` (latched) in ``goal_frame`` from the run's start to its end.
* A node process at 100 Hz keeps its goal stream through five reloads of a large model.
"""

from __future__ import annotations

import gc
import sys
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped, TwistStamped
from nav_msgs.msg import Path
import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.limits import MAX_TICK_PERIODS
from ccdmp_ros.core.poses import angle_between
from ccdmp_ros.nodes import ccdmp_node
from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from ccdmp_ros.ros.frames import tf2_available
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, yaw_quat
from helpers.nodes import PoseStreamer, process_output, RosHarness, start_node_process, stop_process
from helpers.rates import tick_rate
from msg_adapters import pose_stamped_to_array

pytestmark = pytest.mark.dds

#: The robot's base in the world: on a table 0.75 m high, 40 cm / -25 cm from the world's origin,
#: turned by 90 degrees about z (its x axis is the world's y axis).
BASE_POSE = np.r_[0.4, -0.25, 0.75, yaw_quat(np.pi / 2)]
#: The partner's hand, held still.
LEADER = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
#: Reliable, deep: every goal of a run arrives (an offline replay needs all of them).
ALL_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.VOLATILE)
#: What RViz asks for to get latched topics (Durability "Transient Local"), deep enough to keep every change.
LATCHED_SUB_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100, reliability=ReliabilityPolicy.RELIABLE,
                             durability=DurabilityPolicy.TRANSIENT_LOCAL)
#: The default limits (m/s, rad/s, m/s^2), as the node declares them.
V_MAX, W_MAX, A_MAX = ({s.name: s.default for s in ccdmp_node.PARAMS}[name]
                       for name in ("max_linear_speed", "max_angular_speed", "max_linear_acceleration"))


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    """Return a discrete-discrete model learned from :func:`handover_demo` (2 s, 30 basis functions)."""
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("robot") / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=30,
                       output=str(path))
    return str(path)


def make_node(h, **params):
    """Add a ccdmp node to the harness, its control loop in a thread of its own as in a node process."""
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = h.add_node(CCDMPNode(context=h.context, parameter_overrides=overrides))
    assert node._loop.take_over()
    return node


def stamp_ns(msg) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def goal_log(h, topic="/ccdmp/follower_goal", qos=ALL_QOS):
    """Rows ``(arrival, stamp ns, frame_id, pose (7,))``."""
    return h.log(topic, PoseStamped, lambda m: (stamp_ns(m), m.header.frame_id, pose_stamped_to_array(m)[1].copy()),
                 qos=qos)


def twist_log(h, topic="/ccdmp/follower_twist"):
    """Rows ``(arrival, stamp ns, frame_id, twist (6,))``."""
    def fields(m):
        v, w = m.twist.linear, m.twist.angular
        return stamp_ns(m), m.header.frame_id, np.array([v.x, v.y, v.z, w.x, w.y, w.z])

    return h.log(topic, TwistStamped, fields, qos=ALL_QOS)


def diagnostics_log(h):
    """Rows ``(arrival, level, message, {key: value})`` of the ccdmp node's status."""
    def fields(m):
        (s,) = [s for s in m.status if s.name == "/ccdmp: goal stream"]
        return s.level, s.message, {kv.key: kv.value for kv in s.values}

    return h.log("/diagnostics", DiagnosticArray, fields, qos=ALL_QOS)


def rows_array(rows, column):
    return np.array([r[column] for r in rows])


def world_of(frame_pose, poses):
    """Poses (n, 7) given in the frame whose world pose is ``frame_pose``, in the world."""
    return np.array([compose(frame_pose, p) for p in poses])


def replay(model_path, stamps_ns, leader):
    """
    Return the world goals and twists of the same model with the same (still) leader at the node's stamps.

    What the node does on each tick, offline: reset at the run's first tick (no ramp), then one
    step per tick at ``t = stamp_ns * 1e-9``, the float the node computed.
    """
    from ccdmp_ros.io.model_file import load_model

    m = load_model(model_path)
    t = np.asarray(stamps_ns, dtype=np.int64) * 1e-9
    m.reset(t[0], leader_pose=leader.copy())
    m.set_temporal_factor_ratio(1.0, t[0], ramp_s=0.0)
    m.set_amplitude_scale(1.0, t[0])
    poses, twists = np.empty((t.size, 7)), np.empty((t.size, 6))
    for k, tk in enumerate(t):
        poses[k], twists[k] = m.step(tk, leader)  # views of the model's arrays: copied here
    return poses, twists


# --------------------------------------------------------------------------- goals in a base frame

def test_goals_in_static_base_frame_are_world_goals_transformed(model_path, ros_domain):
    """
    A node with ``goal_frame`` "base" at ``goal_frame_pose`` publishes the world goals expressed in "base".

    Composed with the base's pose, each goal is the goal the same model gives in the world with the
    same leader at the same stamp (offline, step by step) within 1e-6 m and 1e-6 rad; each twist
    is that world twist rotated into the base; and it is the derivative of the base positions.
    With the default limits the normal handover hits no limit: the goals are the CCDMP's, unlimited.
    """
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    try:
        goals, twists = goal_log(h), twist_log(h)
        node = make_node(h, model_path=model_path, goal_frame="base", goal_frame_pose=list(BASE_POSE))
        leader.start()
        # the 2 s motion and half a second at rest
        assert h.wait_for(lambda: goals.count() > 250, 15), node.state
        assert h.trigger("/ccdmp/stop").success
        time.sleep(0.3)
        rows, trows = goals.snapshot(), twists.snapshot()
        assert len(rows) == node.stats.goals == len(trows), "goals were lost: the replay needs every one"
        assert node.stats.runs == 1
        assert {r[2] for r in rows} == {"base"} and {r[2] for r in trows} == {"base"}
        ns, base = rows_array(rows, 1), rows_array(rows, 3)
        assert np.array_equal(rows_array(trows, 1), ns), "goal and twist of a tick share its stamp"
        world = world_of(BASE_POSE, base)
        expected, expected_twist = replay(model_path, ns, LEADER)

        err_m = np.linalg.norm(world[:, :3] - expected[:, :3], axis=1).max()
        err_rad = angle_between(world[:, 3:], expected[:, 3:]).max()
        assert err_m < 1e-6 and err_rad < 1e-6, (err_m, err_rad)
        # the limits changed nothing: the CCDMP's goals, unlimited
        assert node.run.limiter.hits.total() == 0, node.run.limiter.hits
        # and "base" really is another frame: the same goals differ by metres there
        assert np.linalg.norm(base[:, :3] - expected[:, :3], axis=1).min() > 0.3
        # physically the handover: from over half a metre away to 12 cm in front of the hand
        handover = compose(LEADER, HANDOVER_OFFSET)
        assert np.linalg.norm(world[0, :3] - handover[:3]) > 0.5
        assert np.linalg.norm(world[-1, :3] - handover[:3]) < 0.005
        assert angle_between(world[-1, 3:], handover[3:]) < np.radians(2.0)

        # Twist: the world twist rotated into the base (R_base^T v, R_base^T w).
        tw = rows_array(trows, 3)
        q_inv = quat.conjugate(BASE_POSE[3:])
        rotated = np.hstack([quat.rotate(q_inv, expected_twist[:, :3]), quat.rotate(q_inv, expected_twist[:, 3:])])
        assert np.abs(tw - rotated).max() < 1e-9, np.abs(tw - rotated).max()
        assert np.abs(tw - expected_twist).max() > 0.5, "a 90 degree turn changes the components"
        # ... and the velocity of the base goal positions: central differences over the ticks. Their
        # error is |h2 - h1| / 2 * |a| + max(h)^2 / 6 * |jerk| for ticks h1, h2 apart; this motion has
        # |a| < 2 m/s^2 and |jerk| < 60 m/s^3 (1.7 and 54 stepped offline at 1 kHz), so 1 mm/s more
        # covers it; a twist not rotated (or rotated the wrong way) is off by up to 1.4 m/s.
        s = ns * 1e-9
        h1, h2 = s[1:-1] - s[:-2], s[2:] - s[1:-1]
        central = (base[2:, :3] - base[:-2, :3]) / (h1 + h2)[:, None]
        tol = 0.5 * np.abs(h2 - h1) * 2.0 + np.maximum(h1, h2) ** 2 / 6 * 60.0 + 1e-3
        err = np.linalg.norm(central - tw[1:-1, :3], axis=1)
        assert np.all(err < tol), (err.max(), int(np.argmax(err - tol)))
        assert np.linalg.norm(tw[:, :3], axis=1).max() > 0.9  # it moved at about 1 m/s
    finally:
        leader.stop()
        h.close()


@pytest.mark.skipif(tf2_available(), reason="with tf2 a goal_frame without goal_frame_pose is looked up")
def test_goal_frame_without_its_pose_is_refused_at_start_up(ros_domain):
    proc = start_node_process("ccdmp_node", ros_domain, {"goal_frame": "base"})
    try:
        code = proc.wait(timeout=30)
    finally:
        stop_process(proc)
    out = process_output(proc)
    assert code == 2, out
    lines = [ln for ln in out.splitlines() if "cannot start" in ln]
    assert len(lines) == 1, out
    assert "goal_frame 'base'" in lines[0] and "goal_frame_pose" in lines[0] and "tf2_ros" in lines[0], out
    assert "Traceback" not in out, out


@pytest.mark.skipif(tf2_available(), reason="with tf2 a goal_frame without goal_frame_pose is looked up")
def test_goal_frame_without_its_pose_is_refused_at_run_time(model_path, ros_domain):
    """Refused with the reason; given with its pose (pose first) the goals move to "base", and do not jump."""
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    try:
        goals = goal_log(h)
        node = make_node(h, model_path=model_path)
        leader.start()
        assert h.wait_for(lambda: goals.count() > 50, 15)
        (res,) = h.set_params("ccdmp", {"goal_frame": "base"})
        assert not res.successful
        assert "goal_frame_pose" in res.reason and "tf2_ros is not installed" in res.reason, res.reason
        assert h.get_params("ccdmp", ["goal_frame"]) == [""]
        t0 = time.monotonic()
        assert h.wait_for(lambda: len(goals.since(t0)) > 5, 5)
        assert {r[2] for r in goals.since(t0)} == {"world"}
        # the pose first, then the frame: both accepted, and the goals come in "base"
        results = h.set_params("ccdmp", {"goal_frame_pose": list(BASE_POSE), "goal_frame": "base"})
        assert all(r.successful for r in results), [r.reason for r in results]
        assert h.wait_for(lambda: goals.last()[2] == "base", 5)
        # dropping the pose while the frame needs it: refused too
        (res,) = h.set_params("ccdmp", {"goal_frame_pose": []})
        assert not res.successful and "goal_frame_pose" in res.reason, res.reason
        rows = goals.snapshot()
        k = next(i for i, r in enumerate(rows) if r[2] == "base")
        # the same physical goal stream: the first goal in "base", in the world, is the motion of the
        # ticks between them from the last one in "world": under 20 mm a tick (2 m/s, the default
        # max_linear_speed, over their stamps: a tick the loaded machine skipped puts two periods
        # between two messages)
        step = np.linalg.norm(compose(BASE_POSE, rows[k][3])[:3] - rows[k - 1][3][:3])
        dt = 1e-9 * (rows[k][1] - rows[k - 1][1])
        assert 0 < dt < 0.1 and step < 0.02 * round(dt / 0.01), (step, dt)
        assert node.run.limiter.hits.total() == 0
    finally:
        leader.stop()
        h.close()


# --------------------------------------------------------------------------- a bounded goal stream

def test_partner_jump_of_2_m_is_followed_within_the_limits(model_path, ros_domain):
    """
    The partner's hand teleports 2 m and turns 90 degrees (a tracker swapping markers) after the handover.

    Before the jump the normal handover hits no limit with the defaults. After it, the goal moves
    between consecutive messages no further than ``max_linear_speed`` and ``max_angular_speed``
    allow over their stamps, its velocity changes no more than ``max_linear_acceleration`` allows,
    it stays finite, and it arrives at the handover pose of the new hand in the time the limits
    imply (distance / speed, plus speed / acceleration to speed up and brake). The hits are
    counted and /diagnostics reports them as WARN.
    """
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    try:
        diags = diagnostics_log(h)
        goals, twists = goal_log(h), twist_log(h)
        node = make_node(h, model_path=model_path, stale_timeout_s=1.0)
        leader.start()
        # the 2 s handover, then at rest at the handover pose
        assert h.wait_for(lambda: goals.count() > 260, 15), node.state
        hits = node.run.limiter.hits
        # none, but where the machine held a tick past MAX_TICK_PERIODS periods: then the limiter bounds
        # the catch-up by design (an acceleration up and down: at most two hits a held tick)
        total = hits.total()  # before the goals are read: a later held tick only adds to the allowance
        ns_before = rows_array(goals.snapshot(), 1)
        held = int(np.sum(np.diff(ns_before) * 1e-9 > MAX_TICK_PERIODS / node.params["rate_hz"]))
        assert total <= 2 * held, f"the normal handover hit a limit: {hits}, largest tick gap " \
            f"{np.diff(ns_before).max() * 1e-6:.1f} ms, {held} ticks held past {MAX_TICK_PERIODS:g} periods"
        rest = goals.last()[3].copy()
        np.testing.assert_allclose(rest[:3], compose(LEADER, HANDOVER_OFFSET)[:3], atol=0.005)
        n_before = goals.count()

        jumped = np.r_[LEADER[:3] + [1.2, -1.6, 0.0], yaw_quat(np.pi / 2)]  # 2 m away, turned 90 degrees
        assert np.linalg.norm(jumped[:3] - LEADER[:3]) == pytest.approx(2.0)
        target = compose(jumped, HANDOVER_OFFSET)
        distance = np.linalg.norm(target[:3] - rest[:3])
        leader.pose = jumped
        # arrival takes distance / V_MAX + V_MAX / A_MAX (about 1.5 s); then one more report
        assert h.wait_for(lambda: np.linalg.norm(goals.last()[3][:3] - target[:3]) < 1e-3, 5), goals.last()
        time.sleep(1.3)
        rows, trows = goals.snapshot(), twists.snapshot()
        n = min(len(rows), len(trows))  # the stream runs on: one log may already hold the next tick
        rows, trows = rows[:n], trows[:n]
        ns, pose = rows_array(rows, 1), rows_array(rows, 3)
        tw = rows_array(trows, 3)
        assert np.array_equal(rows_array(trows, 1), ns)
        assert np.all(np.isfinite(pose)) and np.all(np.isfinite(tw))
        dt = np.diff(ns) * 1e-9
        assert np.all(dt > 0)

        # Steps between consecutive goals, over the whole stream: within the speed limits.
        step = np.linalg.norm(np.diff(pose[:, :3], axis=0), axis=1)
        turn = angle_between(pose[1:, 3:], pose[:-1, 3:])
        assert np.all(step <= V_MAX * dt + 1e-9), (step / dt).max()
        assert np.all(turn <= W_MAX * dt + 1e-9), (turn / dt).max()
        # ... at the limit after the jump, not merely below it
        assert (step / dt).max() > 0.99 * V_MAX and (turn / dt).max() > 0.99 * W_MAX
        # Arrival: from the first goal that moved off the rest pose to the first within 1 mm of
        # the new handover pose (stamps).
        off = np.linalg.norm(pose[:, :3] - rest[:3], axis=1) > 1e-6
        k_jump = n_before + int(np.argmax(off[n_before:]))
        k_arrive = int(np.argmax(np.linalg.norm(pose[:, :3] - target[:3], axis=1) < 1e-3))
        took = (ns[k_arrive] - ns[k_jump]) * 1e-9
        fastest = distance / V_MAX
        assert fastest - 0.03 <= took <= fastest + V_MAX / A_MAX + 0.1, (took, distance)
        # The goal's velocity (its steps over the stamps) changes per tick within the acceleration
        # limit, over the whole stream.
        v = np.diff(pose[:, :3], axis=0) / dt[:, None]
        dv = np.linalg.norm(np.diff(v, axis=0), axis=1)
        assert np.all(dv <= A_MAX * dt[1:] + 1e-6), (dv / dt[1:]).max()
        # While a limit binds, the twist published is that velocity: the step over the limiter's tick,
        # the time since the last goal but at most MAX_TICK_PERIODS periods (a tick the loaded machine
        # held 2.05 periods moved two periods' worth, at the speed limit, not 2/2.05 of it)
        binding = slice(k_jump, k_arrive - 1)
        tick = np.minimum(dt, MAX_TICK_PERIODS / node.params["rate_hz"])
        v_tick = np.diff(pose[:, :3], axis=0) / tick[:, None]
        assert np.abs(tw[binding, :3] - v_tick[k_jump - 1:k_arrive - 2]).max() < 1e-6
        assert np.linalg.norm(tw[binding, :3], axis=1).max() == pytest.approx(V_MAX)
        assert np.linalg.norm(pose[-1, :3] - target[:3]) < 0.005
        assert angle_between(pose[-1, 3:], target[3:]) < np.radians(2.0)

        # Counted: most ticks of the trip at the speed limit, the start and end at the acceleration
        # limit, the 90 degree turn over about pi / 2 / W_MAX = 0.2 s at the angular one.
        period = np.median(dt)
        assert hits.linear_speed >= 0.8 * (distance / V_MAX - V_MAX / A_MAX) / period, hits
        assert hits.linear_acceleration >= 2 and hits.angular_speed >= 0.8 * (np.pi / 2 / W_MAX) / period, hits
        # Reported: WARN while it was limited, with the counts since the last report; the reports
        # together count every hit.
        reports = diags.snapshot()
        limited = [r for r in reports if int(r[3]["limited_linear_speed"]) > 0]
        assert limited, reports
        for _t, level, message, values in limited:
            assert level == DiagnosticStatus.WARN and "goal limited on" in message, (level, message)
        for key in ("linear_speed", "linear_acceleration", "angular_speed"):
            assert sum(int(r[3][f"limited_{key}"]) for r in reports) == getattr(hits, key), (key, hits)
        assert int(reports[-1][3]["limited_total"]) == hits.total()
        # before the jump: nothing limited
        assert all(int(r[3]["limited_total"]) == 0 for r in reports if r[0] < rows[n_before - 1][0])
    finally:
        leader.stop()
        h.close()


# --------------------------------------------------------------------------- state you can see

def test_state_diagnostics_and_planned_path(model_path, ros_domain):
    """
    ``~/state`` (latched) through a run; ``/diagnostics`` at 1 Hz; ``~/planned_path`` (latched) in ``goal_frame``.

    The state goes waiting (for the leader, naming its topic) -> running -> paused (the leader went
    stale) -> running -> stopped (~/stop) -> running (~/start) -> waiting -> running (~/reload); a
    subscriber that joins late still gets the current state (a volatile one does not). The path
    of a run goes from the run's first goal to the handover pose its final goal reaches.
    """
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    try:
        states = h.log("/ccdmp/state", String, lambda m: (m.data,), qos=LATCHED_SUB_QOS)
        diags = diagnostics_log(h)
        goals = goal_log(h)
        make_node(h, model_path=model_path, goal_frame="base", goal_frame_pose=list(BASE_POSE), stale_timeout_s=0.3)

        def state():
            last = states.last()
            return last[1] if last else None

        def said_since(t0, text):
            # a loaded machine may hold this process past a short state: the approach's end,
            # ``reached``, can follow ``running`` before a poll sees it
            return any(r[1] == text for r in states.since(t0))

        assert h.wait_for(lambda: (state() or "").startswith("waiting"), 5), state()
        assert state() == "waiting for a leader pose on ccdmp/leader_pose", state()
        time.sleep(0.3)
        # late subscribers: TRANSIENT_LOCAL gets the current state at once, VOLATILE nothing
        late = h.log("/ccdmp/state", String, lambda m: (m.data,), qos=LATCHED_SUB_QOS)
        volatile = h.log("/ccdmp/state", String, lambda m: (m.data,),
                         qos=QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE,
                                        durability=DurabilityPolicy.VOLATILE))
        paths = h.log("/ccdmp/planned_path", Path, lambda m: (m,), qos=LATCHED_SUB_QOS)
        assert h.wait_for(lambda: late.count() == 1, 5)
        assert late.last()[1] == state() and volatile.count() == 0
        assert paths.count() == 0, "no path before the leader is known"

        leader.start()
        assert h.wait_for(lambda: state() == "running", 5), state()
        # the run's planned path, published at its start, latched: a late subscriber has it
        assert h.wait_for(lambda: paths.count() == 1, 5)
        time.sleep(0.9)
        leader.stop()  # the leader goes stale: paused (why: in the diagnostics)
        assert h.wait_for(lambda: state() == "paused", 3), state()
        time.sleep(1.2)  # a report while paused
        t_back = time.monotonic()
        leader.start()
        assert h.wait_for(lambda: said_since(t_back, "running"), 3), state()
        time.sleep(0.3)
        assert h.trigger("/ccdmp/stop").success
        assert h.wait_for(lambda: state() == "stopped", 3), state()
        time.sleep(0.3)
        t_start = time.monotonic()
        r = h.trigger("/ccdmp/start")
        assert r.success and "resumed" in r.message, r.message
        assert h.wait_for(lambda: said_since(t_start, "running"), 3), state()
        # the rest of the motion: the final goal at the handover pose
        time.sleep(2.0)

        (path,) = paths.snapshot()[0][1:]
        rows = goals.snapshot()
        assert path.header.frame_id == "base" and {p.header.frame_id for p in path.poses} == {"base"}
        planned = np.array([pose_stamped_to_array(p)[1] for p in path.poses])
        first, final = rows[0][3], rows[-1][3]
        assert len(planned) > 50
        # it begins where the run began (its first goal), stamped with the run's start
        assert np.linalg.norm(planned[0, :3] - first[:3]) < 1e-6 and angle_between(planned[0, 3:], first[3:]) < 1e-6
        assert abs(stamp_ns(path) - rows[0][1]) < 1000
        # it ends where the follower's goal ends: the handover pose in front of the still hand
        assert np.linalg.norm(planned[-1, :3] - final[:3]) < 0.005, planned[-1] - final
        handover = compose(LEADER, HANDOVER_OFFSET)
        assert np.linalg.norm(compose(BASE_POSE, planned[-1])[:3] - handover[:3]) < 0.005
        assert np.linalg.norm(planned[0, :3] - planned[-1, :3]) > 0.5

        # ~/reload: the run restarts (waiting, then running) and a new path is published
        n_paths = paths.count()
        r = h.trigger("/ccdmp/reload")
        assert r.success and "run restarts" in r.message, r.message
        assert h.wait_for(lambda: paths.count() > n_paths, 5)
        # it restarts from the last goal, the handover pose: running, and at its local goal from the first tick
        assert h.wait_for(lambda: state() == "reached", 3), state()
        assert paths.last()[1].header.frame_id == "base"
        seen = [s for _t, s in states.snapshot()]
        kinds = [s.split()[0] for s in seen]
        dedup = [k for i, k in enumerate(kinds) if i == 0 or k != kinds[i - 1]]
        assert dedup == ["idle", "waiting", "running", "paused", "running", "stopped", "running", "reached",
                         "waiting", "running", "reached"], seen
        assert volatile.count() >= 1  # it hears the changes once it is there

        # /diagnostics about once a second, with the figures of the last second
        reports = diags.snapshot()
        arrivals = rows_array(reports, 0)
        assert len(reports) >= 5
        assert 0.9 < np.median(np.diff(arrivals)) < 1.1, np.diff(arrivals)
        for _t, level, message, values in reports:
            for key in ("state", "model", "rate_hz", "tick_rate_hz", "goal_rate_hz", "late_ticks", "longest_gap_ms",
                        "overruns", "leader_age_s", "limited_linear_speed", "limited_linear_acceleration",
                        "limited_angular_speed", "limited_total"):
                assert key in values, (key, values)
            assert values["model"] == model_path and float(values["rate_hz"]) == 100.0
            quiet = (values["late_ticks"] == "0" and values["overruns"] == "0" and values["limited_total"] == "0")
            if values["state"] in ("running", "reached") and quiet:
                assert level == DiagnosticStatus.OK and message == values["state"], (level, message)
        # the control loop keeps its rate in every state (the first report's second began before it ran)
        # Counted over the ticks the node says it ran: a second short of 100 ticks names its late ticks (a busy
        # machine can hold the process back; the loop then skips rather than bursts), and none has more.
        assert all(abs(float(v["tick_rate_hz"]) - 100.0) < 5.0 or int(v["late_ticks"]) > 0 for _t, _l, _m, v in
                   reports[1:]), reports
        assert all(float(v["tick_rate_hz"]) < 105.0 for _t, _l, _m, v in reports[1:]), reports
        # stepping: on its way (running) or at its local goal (reached)
        running = [v for _t, _l, _m, v in reports if v["state"] in ("running", "reached")]
        paused = [(lv, m, v) for _t, lv, m, v in reports if v["state"] == "paused"]
        assert running and paused
        assert all(float(v["leader_age_s"]) < 0.3 for v in running)
        # while running, every tick the node ran published a goal
        assert max(float(v["goal_rate_hz"]) - float(v["tick_rate_hz"]) for v in running) > -5.0, running
        why = "leader on ccdmp/leader_pose stale (no pose for over 0.3 s)"
        assert all(lv == DiagnosticStatus.WARN and v["reason"] == why and why in m and float(v["leader_age_s"]) > 0.3
                   for lv, m, v in paused), paused
    finally:
        leader.stop()
        h.close()


# --------------------------------------------------------------------------- no stall on load

#: Basis functions of the large model: 0.08-0.13 s to read and prepare on this machine (30: 4 ms).
BIG_N_BASIS = 1000
#: Largest gap allowed in the goal stream's stamps (the node's tick times): three periods at 100 Hz.
MAX_GAP_S = 0.030
#: The node's period at the 100 Hz of this test.
PERIOD_S = 0.010
#: What a Python receiver on this 2-core machine adds to the arrivals' largest gap while the node
#: process loads (both cores busy): measured 7-13 ms above the stamps' largest gap (without reloads
#: 1-5 ms). The arrivals are held to three periods plus that; the stamps to three periods.
RECEIVER_JITTER_S = 0.015


@pytest.fixture(scope="module")
def big_model_path(tmp_path_factory):
    """Return a handover model with :data:`BIG_N_BASIS` basis functions (learned from a 500 Hz demonstration)."""
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("robot_big") / "handover_big.yaml"
    t, leader, follower = handover_demo(rate_hz=500.0)
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=BIG_N_BASIS,
                       output=str(path))
    return str(path)


def largest_gaps(rows, t0, t1):
    """Largest gap between the goals received in [t0, t1]: ``(by arrival, by stamp)`` in seconds."""
    inside = [r for r in rows if t0 <= r[0] <= t1]
    assert len(inside) > 10, f"{len(inside)} goals in {t1 - t0:.2f} s"
    return np.diff(rows_array(inside, 0)).max(), np.diff(rows_array(inside, 1)).max() * 1e-9


def test_goal_stream_keeps_its_rate_through_reloads(big_model_path, ros_domain):
    """
    A node process at 100 Hz: its goal stream's largest gap stays within three periods through five reloads.

    ``~/reload`` reads and prepares the model in the service callback (about 0.3 s for this one);
    the control loop runs in a thread of its own meanwhile. The gaps are measured by arrival
    time here and by the goals' stamps (the node's tick times); the same figures without reloads
    are the baseline.
    """
    proc = start_node_process("ccdmp_node", ros_domain, {"model_path": big_model_path, "rate_hz": 100.0,
                                                         "stale_timeout_s": 1.0})
    # This process receives as a controller would: a full collection of its garbage collector
    # (every object pytest holds) or the default 5 ms GIL switch interval of its other threads
    # would delay the arrivals by tens of ms, a gap that is not the node's.
    gc.freeze()
    switch_interval = sys.getswitchinterval()
    sys.setswitchinterval(0.0005)
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    try:
        goals = goal_log(h)
        leader.start()
        assert h.wait_for(lambda: goals.count() > 50, 30), process_output(proc)
        t_base = time.monotonic()
        time.sleep(2.5)  # as long as the five reloads take: the machine's own stalls in a window that long
        t_base_end = time.monotonic()
        baseline = largest_gaps(goals.snapshot(), t_base, t_base_end)
        base_count = len([r for r in goals.snapshot() if t_base <= r[0] <= t_base_end])
        took, calls = [], []
        h.wait_for_service("/ccdmp/reload")
        t_reloads = time.monotonic()
        for _ in range(5):
            t0 = time.monotonic()
            r = h.trigger("/ccdmp/reload")
            took.append(time.monotonic() - t0)
            calls.append((t0, t0 + took[-1]))
            assert r.success and "run restarts" in r.message, r.message
            time.sleep(0.2)
        t_end = time.monotonic()
        rows = goals.snapshot()
        through = largest_gaps(rows, t_reloads, t_end)
        figures = (f"largest gap through the reloads {through[0] * 1e3:.1f} ms by arrival, {through[1] * 1e3:.1f} ms "
                   f"by stamp; without reloads {baseline[0] * 1e3:.1f} / {baseline[1] * 1e3:.1f} ms; reloads took "
                   f"{', '.join(f'{d:.2f}' for d in took)} s")
        # the loads were long enough to stall a loop that waited for them beyond the bound
        assert np.median(took) > 2 * MAX_GAP_S, figures
        # Within three periods, or two periods more than the machine's own largest gap without reloads
        # (a busy machine stalls the process by itself: that is the baseline, measured in this run).
        assert through[1] <= max(MAX_GAP_S, baseline[1] + 2 * PERIOD_S), figures
        assert through[0] <= max(MAX_GAP_S, baseline[0] + 2 * PERIOD_S) + RECEIVER_JITTER_S, figures
        # and the stream kept its rate: the goals a second of the baseline, and on the 100 Hz tick grid
        n = len([r for r in rows if t_reloads <= r[0] <= t_end])
        assert n >= 0.9 * base_count / (t_base_end - t_base) * (t_end - t_reloads), (n, t_end - t_reloads, figures)
        assert tick_rate([r[1] * 1e-9 for r in rows if t_reloads <= r[0] <= t_end]) == pytest.approx(100.0, rel=0.02)
    finally:
        leader.stop()
        h.close()
        gc.unfreeze()
        sys.setswitchinterval(switch_interval)
        rc = stop_process(proc)
    assert rc == 0, process_output(proc)


def test_the_planned_path_follows_a_change_of_goal_frame(model_path, ros_domain):
    """~/planned_path comes again, in the new goal frame, when goal_frame changes during a run (it stayed in world)."""
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", LEADER)
    paths = h.log("/ccdmp/planned_path", Path, lambda m: (m,), qos=LATCHED_SUB_QOS)
    goals = goal_log(h)
    try:
        leader.start()
        make_node(h, model_path=model_path)
        assert h.wait_for(lambda: paths.count() == 1 and goals.count() > 0, 10)
        world = paths.last()[1]
        assert world.header.frame_id == "world"
        # the frame's pose first (a goal_frame without it is refused, as tf2 is not here), then the frame
        h.set_params("/ccdmp", {"goal_frame_pose": BASE_POSE.tolist()}, check=True)
        h.set_params("/ccdmp", {"goal_frame": "base"}, check=True)
        assert h.wait_for(lambda: paths.last()[1].header.frame_id == "base", 5), paths.count()
        base = paths.last()[1]
        assert base.header.frame_id == "base" and {p.header.frame_id for p in base.poses} == {"base"}
        w = np.array([pose_stamped_to_array(p)[1] for p in world.poses])
        b = np.array([pose_stamped_to_array(p)[1] for p in base.poses])
        assert len(w) == len(b) and np.allclose(world_of(BASE_POSE, b)[:, :3], w[:, :3], atol=1e-9)
    finally:
        leader.stop()
        h.close()
