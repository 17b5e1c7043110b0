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

"""ccdmp node over real DDS: handover across processes, services, staleness, reload, parameters."""

from __future__ import annotations

import math
import os
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from ccdmp_ros.core.ccdmp import RATIO_RAMP_S
from ccdmp_ros.core.follower_run import RunState
from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.data import angle_between, compose, handover_demo, HANDOVER_OFFSET, partner_motion
from helpers.nodes import PoseStreamer, process_output, REPO, RosHarness, start_node_process, stop_process
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds


@pytest.fixture(scope="module")
def handover_model(tmp_path_factory):
    """Return a discrete-discrete model learned from :func:`handover_demo`."""
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("models") / "handover.yaml"
    t, leader, follower = handover_demo()
    result = jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader),
                                n_basis=30, output=str(path))
    assert result["rmse_m"] < 0.01, result
    return str(path)


class Goals:
    """The node's goals ``(arrival monotonic time, stamp, pose)`` and phases ``(arrival, values)``."""

    def __init__(self, h, topic="/ccdmp/follower_goal"):
        self.goals = h.poses(topic)
        self.phases = h.log("/ccdmp/phase", Float64MultiArray, lambda m: (np.array(m.data),))

    def since(self, t0):
        return self.goals.since(t0)

    def phases_since(self, t0):
        return [p for _m, p in self.phases.since(t0)]

    def count(self):
        return self.goals.count()


def test_handover_across_processes(handover_model, ros_domain):
    """
    Partner poses -> leader_tracker process -> ccdmp process -> goals reach the handover pose.

    The partner's new motion (different start, end and turn than the demonstration) must bring
    the robot's goal to the handover pose relative to the partner's final hand pose.
    """
    domain = ros_domain
    tracker = start_node_process("leader_tracker", domain, {"rate_hz": 100.0, "stale_timeout_s": 1.0})
    ccdmp = start_node_process("ccdmp_node", domain, {"model_path": handover_model, "rate_hz": 100.0,
                                                      "stale_timeout_s": 1.0})
    h = RosHarness(domain_id=ros_domain)
    try:
        goals = Goals(h)
        pub = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
        assert h.wait_for(lambda: pub.get_subscription_count() >= 1, 30), process_output(tracker)
        duration, hold = 2.5, 2.0
        p0, p1 = (1.1, -0.2, 0.95), (0.75, 0.3, 1.2)
        yaw0, yaw1 = np.radians(-20), np.radians(45)
        first = partner_motion(np.array([0.0]), duration, p0, p1, yaw0, yaw1)[0]
        # Hold the start pose until the goal stream is up, then move.
        t_wait = time.monotonic()
        while goals.count() < 5:
            pub.publish(pose_to_pose_stamped(first, time.time(), "world"))
            time.sleep(0.01)
            assert time.monotonic() - t_wait < 30, process_output(ccdmp)
        t0 = time.monotonic()
        k = 0
        while True:
            now = time.monotonic() - t0
            if now > duration + hold:
                break
            pose = partner_motion(np.array([now]), duration, p0, p1, yaw0, yaw1)[0]
            pub.publish(pose_to_pose_stamped(pose, time.time(), "world"))
            k += 1
            time.sleep(max(0.0, t0 + k * 0.01 - time.monotonic()))
        final_leader = partner_motion(np.array([duration]), duration, p0, p1, yaw0, yaw1)[0]
        expected = compose(final_leader, HANDOVER_OFFSET)
        window = goals.since(t0 + duration + hold - 1.0)
        assert len(window) > 80, f"{len(window)} goals in the last second"
        final = window[-1][2]
        err_mm = 1000 * np.linalg.norm(final[:3] - expected[:3])
        assert err_mm < 5.0, f"final goal {err_mm:.1f} mm from the handover pose"
        assert np.degrees(angle_between(final[3:], expected[3:])) < 2.0
        # The robot started far from it: the goal really travelled.
        start_goal = goals.since(t_wait)[0][2]
        assert np.linalg.norm(start_goal[:3] - expected[:3]) > 0.3
        # The stream ran at its rate: period p50 about 10 ms.
        arrivals = np.array([it[0] for it in goals.since(t0)])
        periods = np.diff(arrivals)
        assert 0.008 < np.median(periods) < 0.012, np.median(periods)
        # Stamps are the ROS times of the steps: strictly increasing.
        stamps = np.array([it[1] for it in goals.since(t0)])
        assert np.all(np.diff(stamps) > 0)
        # The phase stream: the follower's discrete phase decays from 1 toward 0.
        phases = goals.phases_since(t0)
        assert phases and phases[-1][1] < 0.05 and phases[-1][2] > duration
    finally:
        h.close()
        rc_c = stop_process(ccdmp)
        rc_t = stop_process(tracker)
    assert rc_c == 0, process_output(ccdmp)
    assert rc_t == 0, process_output(tracker)


@pytest.fixture
def harness(ros_domain):
    h = RosHarness(domain_id=ros_domain)
    yield h
    h.close()


def make_node(h, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    return h.add_node(CCDMPNode(context=h.context, parameter_overrides=overrides))


def test_services_stale_pause_and_resume(harness, handover_model):
    h = harness
    node = make_node(h, model_path=handover_model, rate_hz=100.0, stale_timeout_s=0.25)
    goals = Goals(h)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0, 0, 0, 1])
    try:
        _services_stale_pause_and_resume(h, node, goals, leader)
    finally:
        leader.stop()


def _services_stale_pause_and_resume(h, node, goals, leader):
    # phase = (leader phase, follower phase u: 1 -> 0.01 over the demonstration, elapsed s)
    # No leader yet: the run waits and publishes nothing.
    time.sleep(0.5)
    assert node.state is RunState.WAITING and goals.count() == 0
    leader.start()
    assert h.wait_for(lambda: goals.count() > 20, 10)
    assert node.state is RunState.RUNNING

    # The leader goes stale: goals stop and the canonical clock is frozen.
    leader.stop()
    t_stop = time.monotonic()
    assert h.wait_for(lambda: node.state is RunState.PAUSED, 3)
    time.sleep(0.8)
    late = [g for g in goals.since(t_stop) if g[0] > t_stop + 0.5]
    assert late == [], "goals published while the leader was stale"
    frozen = goals.phases_since(0)[-1][1]
    assert 0.2 < frozen < 0.95, frozen
    assert node.stats.stale_pauses == 1
    # Fresh again: goals resume, the phase continues from where it froze (the paused 0.8 s
    # would have taken u from about 0.4 down to about 0.05).
    leader.start()
    t_back = time.monotonic()
    assert h.wait_for(lambda: len(goals.since(t_back)) > 10, 5)
    resumed = goals.phases_since(t_back)[0][1]
    assert 0.0 <= frozen - resumed < 0.05, (frozen, resumed)

    # stop: no goals; start: resumes where it stopped.
    assert h.trigger("/ccdmp/stop").success
    t_stop = time.monotonic()
    time.sleep(0.5)
    assert [g for g in goals.since(t_stop) if g[0] > t_stop + 0.1] == []
    before = goals.phases_since(0)[-1][1]
    r = h.trigger("/ccdmp/start")
    assert r.success and "resumed" in r.message
    t_start = time.monotonic()
    assert h.wait_for(lambda: len(goals.phases_since(t_start)) > 5, 5)
    assert 0.0 <= before - goals.phases_since(t_start)[0][1] < 0.05

    # reset: a new run from the beginning (follower phase back near 1, elapsed near 0). Its first
    # phase is the first whose elapsed time went back: the service's reply can reach us a few ticks
    # after the new run's first goals (the reply's latency is not what this checks)
    t_call = time.monotonic()
    assert h.trigger("/ccdmp/reset").success
    t_reset = time.monotonic()
    assert h.wait_for(lambda: len(goals.phases_since(t_reset)) > 5, 5)
    around = goals.phases_since(t_call - 0.05)
    new_run = next(k for k in range(1, len(around)) if around[k][2] < around[k - 1][2])
    first = around[new_run]
    assert first[2] < 0.05 and first[1] > 0.95, first
    assert node.stats.runs == 2


def test_reload_with_broken_file_keeps_model(harness, handover_model, tmp_path):
    h = harness
    node = make_node(h, model_path=handover_model, rate_hz=100.0)
    goals = Goals(h)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0, 0, 0, 1])
    leader.start()
    try:
        assert h.wait_for(lambda: goals.count() > 10, 10)
        model_before = node.model
        for content, words in [("this: is: not: yaml: [", "cannot load"),
                               ("format: something-else\n", "cannot load")]:
            broken = tmp_path / "broken.yaml"
            broken.write_text(content)
            (res,) = h.set_params("ccdmp", {"model_path": str(broken)})
            assert res.successful
            r = h.trigger("/ccdmp/reload")
            assert not r.success
            assert words in r.message and "keeping the running model" in r.message, r.message
            assert "\n" not in r.message
            assert node.model is model_before
            t0 = time.monotonic()
            assert h.wait_for(lambda: len(goals.since(t0)) > 10, 5), "goal stream stopped"
        (res,) = h.set_params("ccdmp", {"model_path": str(tmp_path / "missing.yaml")})
        r = h.trigger("/ccdmp/reload")
        assert not r.success and "missing.yaml" in r.message
        # A good file is loaded and the run restarts with it.
        (res,) = h.set_params("ccdmp", {"model_path": handover_model})
        asked = time.monotonic()
        r = h.trigger("/ccdmp/reload")
        assert r.success, r.message
        assert node.model is not model_before
        t0 = time.monotonic()
        assert h.wait_for(lambda: len(goals.phases_since(t0)) > 5, 5)
        # the run restarted within the reload: the first phase after it counts its seconds_since_start
        # from no earlier than the request (under 0.1 s here when the tick is on time; a loaded machine
        # that holds the tick 0.3 s adds those 0.3 s to both)
        arrived, first = goals.phases.since(t0)[0]
        assert 0.0 <= first[2] <= arrived - asked + 0.005 and (first[2] < 0.1 or arrived - t0 > 0.05), \
            (first[2], arrived - asked, arrived - t0)
    finally:
        leader.stop()


def test_parameters_refused_and_applied(harness, handover_model):
    h = harness
    node = make_node(h, model_path=handover_model)
    for name, value, words in [
        ("rate_hz", 0.0, "rate_hz must be a finite number > 0"),
        ("rate_hz", math.inf, "rate_hz must be a finite number > 0"),
        ("leader_source", "camera", "leader_source must be one of auto, topic, model"),
        ("temporal_factor_ratio", -1.0, "temporal_factor_ratio must be a finite number > 0"),
        ("amplitude_scale", math.nan, "amplitude_scale must be a finite number > 0"),
        ("stale_timeout_s", "soon", "stale_timeout_s must be a number"),
        ("goal_topic", "/other", "read-only"),
        ("world_frame", " world", "world_frame must be a non-empty string"),
    ]:
        (res,) = h.set_params("ccdmp", {name: value})
        assert not res.successful, (name, value)
        assert words in res.reason, res.reason
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0, 0, 0, 1])
    goals = Goals(h)
    leader.start()
    try:
        assert h.wait_for(lambda: len(goals.phases_since(0)) > 30, 10)

        def decay_rate(phases):
            # d(-ln u)/dt of the follower's discrete phase u, against elapsed time
            p = np.array(phases)
            return np.polyfit(p[:, 2], -np.log(p[:, 1]), 1)[0]

        before = decay_rate(goals.phases_since(0)[-30:])
        results = h.set_params("ccdmp", {"temporal_factor_ratio": 2, "amplitude_scale": 0.5})
        assert all(r.successful for r in results), [r.reason for r in results]
        t0 = time.monotonic()
        assert node.model.temporal_factor_ratio == 2.0
        assert node.model.amplitude_scale == 0.5
        # the ratio ramps over RATIO_RAMP_S (velocity continuity): measure once it has arrived
        settled = t0 + RATIO_RAMP_S + 0.05
        assert h.wait_for(lambda: len(goals.phases_since(settled)) > 30, 5)
        after = decay_rate(goals.phases_since(settled)[:30])
        # Twice the follower's clock rate: its phase decays twice as fast, from where it was.
        assert after / before == pytest.approx(2.0, rel=0.05), (before, after)
    finally:
        leader.stop()


def test_follower_state_gives_start_pose(harness, handover_model):
    """With follower_state_topic, the run starts from the robot's current pose."""
    h = harness
    node = make_node(h, model_path=handover_model, follower_state_topic="/robot/pose")
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0, 0, 0, 1])
    robot = h.node.create_publisher(PoseStamped, "/robot/pose", STREAM_PUB_QOS)
    goals = Goals(h)
    leader.start()
    try:
        time.sleep(0.5)
        # The leader is there but not the robot's pose: still waiting.
        assert node.state is RunState.WAITING and goals.count() == 0
        start = np.array([0.3, 0.25, 0.7, 0.0, 0.0, 0.0, 1.0])
        assert h.wait_for(lambda: robot.get_subscription_count() >= 1, 5)
        robot.publish(pose_to_pose_stamped(start, 0.0, "world"))
        assert h.wait_for(lambda: goals.count() > 0, 5)
        first = goals.since(0)[0][2]
        # The first goal is where the robot is (it moves on from there), within 1 cm.
        assert np.linalg.norm(first[:3] - start[:3]) < 0.01, first
    finally:
        leader.stop()


def test_no_model_then_start_refused(harness):
    h = harness
    node = make_node(h, model_path="")
    r = h.trigger("/ccdmp/start")
    assert not r.success and "no model loaded" in r.message
    assert node.state is RunState.IDLE
    r = h.trigger("/ccdmp/reload")
    assert not r.success and "model_path is empty" in r.message


def test_model_leader_runs_without_topic(tmp_path, ros_domain):
    """A model whose leader is a primitive (decomposed wiping) runs with leader_source auto."""
    from ccdmp_ros.io import jobs

    t = np.arange(0, 6.0, 0.005)
    # A hand wiping circles of 3 cm at 1 Hz while the arm moves 30 cm along x.
    x = 0.3 * (t / t[-1]) + 0.03 * np.cos(2 * np.pi * t)
    y = 0.03 * np.sin(2 * np.pi * t)
    poses = np.column_stack([x, y, np.full_like(t, 0.8), np.zeros((t.size, 3)),
                             np.ones(t.size)])
    path = tmp_path / "wiping.yaml"
    jobs.learn_to_file("discrete-periodic", follower=(t, poses), n_basis=30, output=str(path))
    h = RosHarness(domain_id=ros_domain)
    try:
        node = make_node(h, model_path=str(path), rate_hz=100.0)
        goals = Goals(h)
        assert h.wait_for(lambda: goals.count() > 150, 10)
        assert node.state is RunState.RUNNING and not node.run.use_topic
        xy = np.array([g[2][:2] for g in goals.since(0)])
        # The wiping circle (6 cm across) is drawn around an anchor that moves along +x.
        assert 0.045 < np.ptp(xy[:, 1]) < 0.075, np.ptp(xy[:, 1])
        assert xy[-1, 0] > xy[0, 0]
        # a scale that draws the pattern out of reach is refused as an int too (`param set ... 1000`),
        # and the parameter and the model keep the scale they had
        for value in (1000, 1000.0):
            (res,) = h.set_params("ccdmp", {"amplitude_scale": value})
            assert not res.successful and "at most 1.5 m" in res.reason, (value, res.reason)
            assert node.params["amplitude_scale"] == 1.0 and node.model.amplitude_scale == 1.0
        (res,) = h.set_params("ccdmp", {"amplitude_scale": 2})  # an int in range: taken
        assert res.successful, res.reason
        assert node.model.amplitude_scale == 2.0
    finally:
        h.close()


@pytest.mark.parametrize("config", ["handover", "wiping"])
def test_config_files_load(config, ros_domain, tmp_path):
    """The shipped parameter files start all three nodes with their values."""
    import yaml

    path = os.path.join(REPO, "config", f"{config}.yaml")
    with open(path) as f:
        doc = yaml.safe_load(f)
    modules = {"leader_tracker": "leader_tracker", "ccdmp": "ccdmp_node",
               "ccdmp_learner": "ccdmp_learner"}
    procs = {name: start_node_process(mod, ros_domain, params_file=path, cwd=str(tmp_path))
             for name, mod in modules.items()}
    h = RosHarness(domain_id=ros_domain)
    try:
        for name in modules:
            expected = doc[f"/**/{name}"]["ros__parameters"]  # keyed to apply in any namespace
            names = sorted(expected)
            got = h.get_params(name, names, timeout=30)
            for n, v in zip(names, got):
                assert v == expected[n], (config, name, n, v, expected[n])
    finally:
        h.close()
        rcs = {name: stop_process(p) for name, p in procs.items()}
    assert all(rc == 0 for rc in rcs.values()), {n: process_output(p) for n, p in procs.items()}


def test_bad_leader_poses_are_dropped_and_change_nothing(harness, handover_model):
    """
    Drop a leader pose with NaN/Inf, a zero quaternion, another frame or broken bytes.

    Such a pose is counted and warned about, and the goals keep following the last good leader pose.
    """
    h = harness
    node = make_node(h, model_path=handover_model, rate_hz=100.0, stale_timeout_s=5.0)
    goals = Goals(h)
    good = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
    pub = h.node.create_publisher(PoseStamped, "/ccdmp/leader_pose", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pub.get_subscription_count() >= 1, 10)
    stop = threading.Event()

    def stream():
        while not stop.is_set():
            pub.publish(pose_to_pose_stamped(good, time.time(), "world"))
            time.sleep(0.01)

    th = threading.Thread(target=stream, daemon=True)
    th.start()
    try:
        # past the demonstration's 2 s: the local motion has ended, the goal is at rest
        assert h.wait_for(lambda: goals.count() > 300, 15)
        stop.set()
        th.join()
        time.sleep(0.1)
        settled = goals.since(0)[-1][2].copy()
        bad = []
        for field, value in (("x", math.nan), ("z", math.inf)):
            m = pose_to_pose_stamped(good, time.time(), "world")
            setattr(m.pose.position, field, value)
            bad.append(m)
        bad.append(pose_to_pose_stamped(np.r_[good[:3], 0.0, 0.0, 0.0, 0.0], time.time(), "world"))
        bad.append(pose_to_pose_stamped(good + np.r_[1.0, 0, 0, 0, 0, 0, 0], time.time(), "camera"))
        bad.append(b"\x00\x01\x00\x00" + bytes(12))
        before = node.stats.dropped_leader
        t0 = time.monotonic()
        for m in bad:
            pub.publish(m)
            time.sleep(0.05)
        assert h.wait_for(lambda: node.stats.dropped_leader == before + len(bad), 5)
        after = goals.since(t0)
        assert after, "goals keep coming"
        # every goal is still the one of the last good leader pose: no NaN, no jump towards the
        # shifted "camera" pose
        assert all(np.all(np.isfinite(p)) for _, _, p in after)
        assert max(np.linalg.norm(p[:3] - settled[:3]) for _, _, p in after) < 1e-3
    finally:
        stop.set()


def test_a_restart_at_the_handover_pose_stays_there(harness, handover_model):
    """
    ~/reset once the follower is at the handover pose (no follower_state_topic): the goal stays.

    The new run begins where the robot was sent last, so its approach has nothing left to do:
    the goal keeps within 2 mm and 1 degree of the handover pose for the whole new run. (From
    the demonstrated start it swung back 0.5 m and round by the demonstration's turn, then came
    again.)
    """
    h = harness
    hand = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
    node = make_node(h, model_path=handover_model, rate_hz=100.0)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", hand)
    goals = Goals(h)
    leader.start()
    try:
        handover = compose(hand, HANDOVER_OFFSET)
        assert h.wait_for(lambda: goals.count() > 0, 10)
        # the first run's approach (2 s) ends at the handover pose
        assert h.wait_for(lambda: np.linalg.norm(goals.since(0)[-1][2][:3] - handover[:3]) < 0.002, 8)
        time.sleep(0.5)
        t_reset = time.monotonic()
        assert h.trigger("/ccdmp/reset").success
        time.sleep(3.0)
        after = np.array([g for _t, _s, g in goals.since(t_reset)])
        assert len(after) > 200
        dist = np.linalg.norm(after[:, :3] - handover[:3], axis=1).max()
        turn = max(angle_between(q, handover[3:]) for q in after[:, 3:])
        print(f"after ~/reset at the handover pose: farthest {dist * 1e3:.2f} mm, {np.degrees(turn):.3f} deg away")
        assert dist < 0.002 and np.degrees(turn) < 1.0
        assert node.state is RunState.REACHED and node.stats.runs == 2  # at the goal from its first tick
    finally:
        leader.stop()


def test_under_sim_time_a_slow_clock_is_said_to_cap_the_goal_rate(handover_model, ros_domain):
    """/clock at 20 Hz (50 ms steps, real-time pace) for a 100 Hz loop: 20 goals a second, and the node says why."""
    from rosgraph_msgs.msg import Clock

    from msg_adapters import seconds_to_stamp

    proc = start_node_process("ccdmp_node", ros_domain, {"model_path": handover_model, "use_sim_time": True})
    h = RosHarness(domain_id=ros_domain)
    try:
        clock = h.node.create_publisher(Clock, "/clock", 10)
        leader = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
        msg = Clock()
        sim = 100.0
        leader.start()
        h.wait_for_service("/ccdmp/start", timeout=30)  # the node is up: its 1 Hz reports begin
        end = time.monotonic() + 10.0
        while time.monotonic() < end and "use_sim_time: " not in process_output(proc):
            sim += 0.05
            seconds_to_stamp(sim, out=msg.clock)
            clock.publish(msg)
            time.sleep(0.05)
        leader.stop()
        out = process_output(proc)
        assert "the control loop ticks at most once per /clock message" in out, out[-2000:]
        assert "Hz, rate_hz 100)" in out
    finally:
        h.close()
        stop_process(proc)
