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

"""``ccdmp run NODE``: the real command against a ccdmp node with a simulated arm over DDS; its exit status says."""

import numpy as np
import pytest
from rclpy.parameter import Parameter

from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from helpers.cli import ccdmp, ccdmp_all, refused
from helpers.data import handover_demo, HANDOVER_OFFSET, learn_handover_model_file
from helpers.nodes import PoseStreamer, RosHarness
from helpers.robot import SimArm

pytestmark = pytest.mark.dds

LEADER = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])


@pytest.fixture(scope="module")
def model_path(tmp_path_factory):
    return learn_handover_model_file(tmp_path_factory.mktemp("cli_run") / "handover.yaml")


def node_with_arm(h, model_path, **params):
    _t, _lead, follower = handover_demo()
    arm = SimArm(h, follower[0], goal_topic="/left/ccdmp/follower_goal")
    values = {"model_path": model_path, "autostart": False, "follower_state_topic": "/robot/pose", **params}
    overrides = [Parameter(k, value=v) for k, v in values.items()]
    node = h.add_node(CCDMPNode(context=h.context, parameter_overrides=overrides, namespace="/left"))
    assert node._loop.take_over()
    return node, arm


def test_run_exits_0_on_a_handover_and_1_with_the_reason_when_the_arm_is_held(model_path, ros_domain):
    h = RosHarness(domain_id=ros_domain)
    leader = PoseStreamer(h.node, "/left/ccdmp/leader_pose", LEADER)
    node, arm = node_with_arm(h, model_path, max_tracking_error_m=0.15)
    try:
        leader.start()
        arm.start()
        r = ccdmp("run", "/left/ccdmp", "--timeout", "20", domain=ros_domain)
        assert r.returncode == 0, (r.stdout, r.stderr)
        assert r.stdout.strip() == "reached" and "state: running" in r.stderr
        # the arm is where the demonstration handed over, in the partner's frame
        assert np.linalg.norm(to_frame(LEADER, arm.pose)[:3] - HANDOVER_OFFSET[:3]) < 0.012
        # a new run from the beginning with the arm held where the demonstration began: aborted, exit 1 and why
        assert h.trigger("/left/ccdmp/stop").success and h.trigger("/left/ccdmp/reset").success
        _t, _lead, follower = handover_demo()
        arm.held = True
        arm.pose[:] = follower[0]
        r = ccdmp("run", "/left/ccdmp", "--timeout", "20", domain=ros_domain)
        assert r.returncode == 1, (r.stdout, r.stderr)
        last = r.stderr.strip().splitlines()[-1]
        assert last.startswith("ccdmp run: error: aborted: the robot is ") and "max_tracking_error_m" in last, last
        # held, with phase stopping instead: the goal waits, no result in time; exit 1, the timeout and the state
        h.set_params("/left/ccdmp", {"max_tracking_error_m": 0.0, "phase_stop_distance_m": 0.04})
        r = ccdmp("run", "/left/ccdmp", "--timeout", "2", domain=ros_domain)
        assert r.returncode == 1 and "no result within 2 s (the run is holding (robot " in r.stderr, r.stderr
    finally:
        arm.stop()
        leader.stop()
        h.close()


def test_run_refuses_bad_usage_with_exit_2(ros_domain):
    bad_name, ghost, bad_timeout = ccdmp_all(("run", "bad name!"), ("run", "/ghost/ccdmp", "--timeout", "1"),
                                             ("run", "/ccdmp", "--timeout", "-1"), domain=ros_domain)
    refused(bad_name, "run", "not a valid ROS node name")
    refused(ghost, "run", "no ccdmp node /ghost/ccdmp")  # after NODE_WAIT_S: the node is not there
    refused(bad_timeout, "run", "--timeout")
