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
Simulated time: leader_tracker + ccdmp stepped in lock-step with /clock, twice, identically.

The recipe (docs: deterministic sim time): one process, one single-threaded executor spun by
the test; publish a /clock value, spin until every node's clock shows it, and wait for exactly
the callbacks that time makes due. /clock advances in half steps of 5 ms: the tracker (200 Hz)
fires at every half step, the ccdmp node (100 Hz) only at full steps, so the leader it uses at
a full step is always the one the tracker published half a step before.
"""

from __future__ import annotations

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import rclpy
from rclpy.parameter import Parameter
from rosgraph_msgs.msg import Clock

from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from ccdmp_ros.nodes.leader_tracker import LeaderTracker
from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, partner_motion
from helpers.nodes import RosHarness
from msg_adapters import pose_stamped_to_array, pose_to_pose_stamped, seconds_to_stamp

pytestmark = [pytest.mark.dds, pytest.mark.slow]

HALF_NS = 5_000_000
STEPS = 400  # 4 s of simulated time
DURATION = 2.5
P0, P1 = (1.0, 0.3, 0.9), (0.7, -0.2, 1.15)
YAW0, YAW1 = np.radians(15), np.radians(-40)


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("simtime") / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader),
                       output=str(path))
    return str(path)


def spin_until(h, predicate, what, max_spins=2000):
    for _ in range(max_spins):
        if predicate():
            return
        h.executor.spin_once(timeout_sec=0.01)
    raise AssertionError(f"lock-step: gave up waiting for {what}")


def lockstep_run(model_path, domain_id):
    """One lock-step run; returns (goal stamps, goal poses, leader poses received)."""
    h = RosHarness(domain_id=domain_id, spin=False)
    try:
        sim = [Parameter("use_sim_time", value=True)]
        tracker = h.add_node(LeaderTracker(context=h.context, parameter_overrides=sim + [
            Parameter("rate_hz", value=200.0), Parameter("stale_timeout_s", value=0.5)]))
        node = h.add_node(CCDMPNode(context=h.context, parameter_overrides=sim + [
            Parameter("model_path", value=model_path), Parameter("rate_hz", value=100.0)]))
        clock_pub = h.node.create_publisher(Clock, "/clock", 10)
        partner = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
        goals, leaders = [], []
        h.node.create_subscription(PoseStamped, "/ccdmp/follower_goal",
                                   lambda m: goals.append(pose_stamped_to_array(m)),
                                   STREAM_SUB_QOS)
        h.node.create_subscription(PoseStamped, "/ccdmp/leader_pose",
                                   lambda m: leaders.append(pose_stamped_to_array(m)),
                                   STREAM_SUB_QOS)
        # All matched while simulated time stands at 0 (no timer is due).
        spin_until(h, lambda: clock_pub.get_subscription_count() >= 2
                   and partner.get_subscription_count() >= 1
                   and tracker.count_subscribers("/ccdmp/leader_pose") >= 2
                   and node.count_subscribers("/ccdmp/follower_goal") >= 1, "discovery")
        msg = Clock()
        sources = tracker._sources
        for k in range(1, STEPS + 1):
            t_full = k * 2 * HALF_NS
            t_half = t_full - HALF_NS
            # the partner's pose for this step
            pose = partner_motion(np.array([t_full * 1e-9]), DURATION, P0, P1, YAW0, YAW1)[0]
            n = sources[0].accepted
            partner.publish(pose_to_pose_stamped(pose, t_half * 1e-9, "world"))
            spin_until(h, lambda: sources[0].accepted == n + 1, "partner pose")
            # half step: only the tracker fires; wait until ccdmp has its output
            n_leader = node.stats.leader_msgs
            seconds_to_stamp(t_half * 1e-9, out=msg.clock)
            clock_pub.publish(msg)
            spin_until(h, lambda: node.stats.leader_msgs == n_leader + 1
                       and node.get_clock().now().nanoseconds == t_half, "leader")
            # full step: the ccdmp node steps and publishes one goal
            n_goals = len(goals)
            seconds_to_stamp(t_full * 1e-9, out=msg.clock)
            clock_pub.publish(msg)
            spin_until(h, lambda: len(goals) == n_goals + 1, f"the goal of step {k}")
        assert node.stats.ticks == STEPS
        assert node.stats.late_ticks == 0
        return (np.array([g[0] for g in goals]), np.array([g[1] for g in goals]),
                np.array([p for _s, p in leaders]))
    finally:
        h.close()
        assert not rclpy.ok(context=h.context)


def test_sim_time_lockstep_is_deterministic_and_reaches_handover(model_path, ros_domain, module_domain):
    # two runs, each on a domain of its own (from the allocator: a fixed id once met another worker's test)
    stamps1, goals1, leaders1 = lockstep_run(model_path, ros_domain)
    stamps2, goals2, leaders2 = lockstep_run(model_path, module_domain)

    # Goals are stamped with simulated time: one per 10 ms step, from the first step on.
    ns = np.arange(1, STEPS + 1) * (2 * HALF_NS)
    np.testing.assert_array_equal(stamps1, ns // 10**9 + (ns % 10**9) * 1e-9)
    # Identical twice, to the bit.
    assert np.array_equal(goals1, goals2)
    assert np.array_equal(stamps1, stamps2)

    # The node is the core, stepped in real time: the same leader sequence fed to the model
    # offline gives the same goals (the leader used at full step k arrived at half step k).
    from ccdmp_ros.io.model_file import load_model

    model = load_model(model_path)
    half = leaders1[0::2][:STEPS]  # tracker outputs at the half steps (it also fires at full)
    model.reset(stamps1[0], leader_pose=half[0].copy())
    model.set_temporal_factor_ratio(1.0, stamps1[0])
    model.set_amplitude_scale(1.0, stamps1[0])
    offline = np.array([model.step(t, half[k])[0].copy() for k, t in enumerate(stamps1)])
    np.testing.assert_allclose(goals1, offline, rtol=0, atol=1e-12)

    # Physical meaning: the partner's new motion ends at P1 turned by YAW1; the goal ends at
    # the handover pose in the partner hand's frame, within 5 mm.
    final_partner = partner_motion(np.array([DURATION]), DURATION, P0, P1, YAW0, YAW1)[0]
    expected = compose(final_partner, HANDOVER_OFFSET)
    assert np.linalg.norm(goals1[-1, :3] - expected[:3]) < 0.005
    # and it got there by moving: the first goal was far away
    assert np.linalg.norm(goals1[0, :3] - expected[:3]) > 0.3
