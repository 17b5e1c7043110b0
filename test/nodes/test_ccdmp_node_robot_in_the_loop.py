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
The ccdmp node with the robot in the loop, over real DDS: a simulated arm that follows the goals with a lag.

The arm (:class:`SimArm`) subscribes to the goals and publishes its hand's pose on ``/robot/pose`` at
100 Hz, moving towards the last goal with a first-order lag; held, it stays where it is. The node reads
that pose every tick (``follower_state_topic``): phase stopping holds the goal near a held arm and goes
on without a jump on release; a tracking error over ``max_tracking_error_m`` aborts (``/diagnostics``
ERROR); ``reached`` within the tolerances; a stale or missing arm pose never starts or continues a run;
a partner back after ``max_pause_s`` gets the demonstrated approach; a 100 ms stall of the node's
process gives no goal step over the limiter's bound.
"""

from __future__ import annotations

import os
import signal
import time

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import String

from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from ccdmp_ros.ros.qos import LATCHED_SUB_QOS
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, learn_handover_model_file
from helpers.nodes import PoseStreamer, process_output, RosHarness, start_node_process, stop_process
from helpers.robot import ALL_QOS, arm_at, SimArm
from msg_adapters import pose_stamped_to_array

pytestmark = pytest.mark.dds

#: The partner's hand, held out still.
LEADER = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
V_MAX = 2.0  # the node's default max_linear_speed
D = 0.04  # phase_stop_distance_m
HANDOVER = compose(LEADER, HANDOVER_OFFSET)
#: The README's bound on a goal step: max_linear_speed times this many nominal periods, even after a stall.
STATED_PERIODS = 2.0


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    return learn_handover_model_file(tmp_path_factory.mktemp("robot_in_the_loop") / "handover.yaml")


class Scene:
    """The test's harness and the partner's hand (streaming once started); all it made is stopped at the end."""

    def __init__(self, ros_domain):
        self.h = RosHarness(domain_id=ros_domain)
        self.leader = PoseStreamer(self.h.node, "/ccdmp/leader_pose", LEADER)
        self.arms = []

    def arm(self, start):
        """Return a simulated arm whose hand starts at ``start`` (not started)."""
        arm = SimArm(self.h, start)
        self.arms.append(arm)
        return arm

    def close(self):
        for arm in self.arms:
            arm.stop()
        self.leader.stop()
        self.h.close()


@pytest.fixture
def scene(ros_domain):
    scene = Scene(ros_domain)
    try:
        yield scene
    finally:
        scene.close()


def make_node(h, **params):
    overrides = [Parameter(k, value=v) for k, v in params.items()]
    node = h.add_node(CCDMPNode(context=h.context, parameter_overrides=overrides))
    assert node._loop.take_over()
    return node


def states_log(h, topic="/ccdmp/state"):
    return h.log(topic, String, lambda m: (m.data,), qos=LATCHED_SUB_QOS)


def texts(log):
    return [r[1] for r in log.snapshot()]


def test_a_held_arm_holds_the_goal_and_goes_on_without_a_jump(model_path, scene):
    h, leader = scene.h, scene.leader
    t, _lead, follower = handover_demo()
    arm = scene.arm(follower[0])
    states = states_log(h)
    leader.start()
    arm.start()
    node = make_node(h, model_path=model_path, follower_state_topic="/robot/pose",
                     phase_stop_distance_m=D)
    assert h.wait_for(lambda: arm.goals.count() > 0, 10), node.run.text
    t_start = arm.goals.snapshot()[0][0]
    assert np.allclose(arm.goals.snapshot()[0][1][:3], follower[0][:3], atol=0.01)  # from where the arm is
    h.spin_until_time(t_start + 0.5)
    arm.held = True
    t_held = time.monotonic()
    h.spin_until_time(t_held + 1.5)
    during = [(a, g) for a, g in arm.goals.since(t_held + 0.4)]
    gaps = [np.linalg.norm(g[:3] - arm_at(arm, a)[:3]) for a, g in during]
    held_text = states.last()[1]
    arm.held = False
    t_free = time.monotonic()
    assert h.wait_for(lambda: node.run.text == "reached", 8), node.run.text
    # held: the goal waited within 2 d of the arm (and the ~10 ms the arm's pose takes to arrive)
    assert during and max(gaps) < 2 * D + 0.02, max(gaps)
    assert held_text.startswith("holding (robot ") and held_text.endswith(" mm behind)"), held_text
    assert any(s.startswith("holding") for s in texts(states))
    # released: no step over the limiter's bound, and the arm came to the handover pose without turning back
    goals = np.array([g for _a, g in arm.goals.snapshot()])
    step = np.linalg.norm(np.diff(goals[:, :3], axis=0), axis=1)
    assert step.max() <= V_MAX * STATED_PERIODS / 100.0 + 1e-9
    after = [p for a, p in arm.trace if a > t_free + 0.05]
    dist = np.array([np.linalg.norm(to_frame(LEADER, p)[:3] - HANDOVER_OFFSET[:3]) for p in after])
    assert np.all(np.diff(dist) < 2e-3) and dist[-1] < 0.01, (np.diff(dist).max(), dist[-1])


def test_an_arm_held_beyond_max_tracking_error_aborts_with_an_error_diagnostic(model_path, scene):
    h, leader = scene.h, scene.leader
    t, _lead, follower = handover_demo()
    arm = scene.arm(follower[0])
    diags = h.log("/diagnostics", DiagnosticArray, lambda m: tuple(
        (s.level, s.name, s.message, s.hardware_id) for s in m.status if "/ccdmp" in s.name))
    leader.start()
    arm.start()
    node = make_node(h, model_path=model_path, follower_state_topic="/robot/pose", max_tracking_error_m=0.15)
    assert h.wait_for(lambda: arm.goals.count() > 30, 10), node.run.text
    arm.held = True
    assert h.wait_for(lambda: node.run.text.startswith("aborted: "), 5), node.run.text
    n = arm.goals.count()
    h.spin_until_time(time.monotonic() + 1.5)
    assert arm.goals.count() <= n + 1  # no goal after the abort
    assert "max_tracking_error_m 0.15" in node.run.text
    errors = [s for row in diags.snapshot() for s in row[1:] if s[0] == DiagnosticStatus.ERROR]
    assert errors and errors[-1][2].startswith("aborted: ") and errors[-1][3] == "/ccdmp", errors
    # a start begins a new run from where the arm is
    arm.held = False
    assert h.trigger("/ccdmp/start").success
    assert h.wait_for(lambda: arm.goals.count() > n + 20, 5), node.run.text


def test_no_run_starts_or_goes_on_without_a_fresh_arm_pose(model_path, scene):
    """A monitor subscribing to the goals starts nothing while the arm is unheard; a silent arm pauses the run."""
    h, leader = scene.h, scene.leader
    t, _lead, follower = handover_demo()
    monitor = h.log("/ccdmp/follower_goal", PoseStamped, lambda m: (1,), qos=ALL_QOS)
    states = states_log(h)
    leader.start()
    node = make_node(h, model_path=model_path, follower_state_topic="/robot/pose",
                     follower_state_timeout_s=0.3)
    h.spin_until_time(time.monotonic() + 1.5)
    assert monitor.count() == 0 and states.last()[1] == "waiting for the robot's pose on /robot/pose"
    arm = scene.arm(follower[0])
    arm.start()
    assert h.wait_for(lambda: monitor.count() > 50, 10), states.last()
    arm.streamer.stop()  # the arm goes silent
    t_quiet = time.monotonic()
    assert h.wait_for(lambda: states.last()[1] == "paused", 3), states.last()
    h.spin_until_time(time.monotonic() + 0.5)
    last = monitor.last()[0]
    assert last < t_quiet + 0.3 + 0.1, last - t_quiet  # nothing beyond the timeout (and transport)
    assert "robot pose on /robot/pose stale" in node.run.reason
    arm.streamer.start()
    assert h.wait_for(lambda: states.last()[1] in ("running", "reached"), 3), states.last()
    assert node.stats.robot_pauses == 1 and node.stats.runs == 1


def test_a_partner_back_after_max_pause_gets_the_demonstrated_approach(model_path, scene):
    h, leader = scene.h, scene.leader
    t, _lead, follower = handover_demo()
    arm = scene.arm(follower[0])
    leader.start()
    arm.start()
    node = make_node(h, model_path=model_path, follower_state_topic="/robot/pose", max_pause_s=1.0)
    assert h.wait_for(lambda: arm.goals.count() > 0, 10), node.run.text
    h.spin_until_time(arm.goals.snapshot()[0][0] + 0.8)
    leader.stop()  # the partner goes away mid-approach, for 2 s
    assert h.wait_for(lambda: node.run.text == "paused", 3), node.run.text
    h.spin_until_time(time.monotonic() + 2.0)
    t_back = time.monotonic()
    leader.start()
    assert h.wait_for(lambda: node.run.text == "reached", 8), node.run.text
    assert node.stats.restarts == 1 and node.stats.runs == 2
    # the new run begins at the arm's pose and takes the demonstrated approach's time again (2 s)
    first_after = [(a, g) for a, g in arm.goals.since(t_back)]
    a0, g0 = first_after[0]
    assert np.linalg.norm(g0[:3] - arm_at(arm, a0)[:3]) < 0.02
    reached_at = next(a for a, g in first_after if np.linalg.norm(g[:3] - HANDOVER[:3]) < 0.01)
    assert reached_at - a0 > 1.0, reached_at - a0


def test_a_100_ms_stall_of_the_node_process_gives_no_goal_step_over_the_bound(model_path, ros_domain, scene):
    h, leader = scene.h, scene.leader
    goals = h.log("/ccdmp/follower_goal", PoseStamped, lambda m: (pose_stamped_to_array(m)[1].copy(),),
                  qos=ALL_QOS)
    proc = None
    try:
        leader.start()
        proc = start_node_process("ccdmp_node", ros_domain, {"model_path": model_path})
        # held 1 s into the 2 s approach, at its top speed (0.75 m/s: 75 mm in 100 ms), as a loaded machine
        # or a debugger holds a process
        assert h.wait_for(lambda: goals.count() > 95, 20), process_output(proc)
        os.kill(proc.pid, signal.SIGSTOP)
        time.sleep(0.1)
        os.kill(proc.pid, signal.SIGCONT)
        assert h.wait_for(lambda: goals.count() > 250, 10), process_output(proc)
        g = np.array([r[1] for r in goals.snapshot()])
        step = np.linalg.norm(np.diff(g[:, :3], axis=0), axis=1)
        bound = V_MAX * STATED_PERIODS / 100.0
        assert step.max() <= bound + 1e-9, (step.max(), bound)
        assert np.linalg.norm(g[-1, :3] - HANDOVER[:3]) < 0.01  # and it got there
    finally:
        stop_process(proc)


def test_run_time_goals_shift_the_handover_pose_ramped_and_a_topic_leader_refuses_leader_goal(model_path, scene):
    h, leader = scene.h, scene.leader
    goals = h.log("/ccdmp/follower_goal", PoseStamped, lambda m: (pose_stamped_to_array(m)[1].copy(),),
                  qos=ALL_QOS)
    leader.start()
    node = make_node(h, model_path=model_path)
    assert h.wait_for(lambda: node.run.text == "reached", 10), node.run.text
    offset = [0.0, 0.05, 0.03]  # a bigger object: the handover 5 cm aside and 3 cm up in the partner's hand
    t_set = time.monotonic()
    (res,) = h.set_params("/ccdmp", {"local_goal_offset": offset})
    assert res.successful, res.reason
    target = compose(LEADER, np.r_[HANDOVER_OFFSET[:3] + offset, HANDOVER_OFFSET[3:]])
    assert h.wait_for(lambda: np.linalg.norm(goals.last()[1][:3] - target[:3]) < 0.002, 3), goals.last()
    moved = [(a, g) for a, g in goals.since(t_set)]
    g = np.array([p for _a, p in moved])
    assert np.linalg.norm(np.diff(g[:, :3], axis=0), axis=1).max() < 0.004  # ramped, not a step
    there = next(a for a, p in moved if np.linalg.norm(p[:3] - target[:3]) < 0.002)
    assert there - t_set > 0.4
    (res,) = h.set_params("/ccdmp", {"leader_goal": [0.5, 0.0, 1.0]})
    assert not res.successful and "leader_goal moves the model's own leader primitive" in res.reason


def test_an_arm_pose_in_the_goal_frame_is_taken_as_goals_are_given(model_path, scene):
    """The arm reports its hand in its base frame (as its goals come): the run starts where it is, and reaches."""
    base_pose = np.r_[0.4, -0.25, 0.75, 0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4)]  # turned 90 degrees
    h, leader = scene.h, scene.leader
    t, _lead, follower = handover_demo()
    start_in_base = to_frame(base_pose, follower[0])
    arm = scene.arm(start_in_base)
    arm.streamer.frame = "base"
    leader.start()
    arm.start()
    node = make_node(h, model_path=model_path, follower_state_topic="/robot/pose", goal_frame="base",
                     goal_frame_pose=base_pose.tolist())
    assert h.wait_for(lambda: arm.goals.count() > 0, 10), node.run.text
    first = arm.goals.snapshot()[0][1]
    assert np.linalg.norm(first[:3] - start_in_base[:3]) < 0.01  # from where the arm is, in its frame
    assert h.wait_for(lambda: node.run.text == "reached", 8), node.run.text
    assert node.stats.dropped_robot == 0
    assert np.linalg.norm(compose(base_pose, arm.pose)[:3] - HANDOVER[:3]) < 0.012
