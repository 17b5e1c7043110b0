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

"""RosSession (ccdmp_ros.ros.session): a helper node that shuts down cleanly, with or without a spin thread."""

import json
import time

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.session import RosSession
from helpers.data import random_poses
from helpers.nodes import ParamTarget

pytestmark = pytest.mark.dds


def test_session_helper_shuts_down_cleanly(ros_domain):
    s = RosSession("helper_probe")
    hits = []
    s.node.create_timer(0.01, lambda: hits.append(1))
    s.start_thread(step=0.01)
    time.sleep(0.2)
    s.close()
    assert len(hits) >= 5
    s2 = RosSession("helper_probe2")
    ticks = []
    s2.node.create_timer(0.01, lambda: ticks.append(1))
    assert s2.spin_until(lambda: len(ticks) >= 3, 2.0)
    s2.close()


def test_session_drives_a_node_without_a_thread(ros_domain):
    """
    What the demo's probe does, spun by the caller.

    Set parameters (refusals raise), trigger, publish poses and log what arrives, wait with a reason.
    """
    target = ParamTarget()
    s = RosSession("probe_like")
    try:
        s.set_params("param_target", {"gain": 3.0, "label": "probe"}, timeout=5.0, check=True)
        assert s.get_params("param_target", ["gain", "label"], timeout=5.0) == [3.0, "probe"]
        with pytest.raises(CCDMPError, match="param_target refused gain=-2.0: gain must be >= 0"):
            s.set_params("param_target", {"gain": -2.0}, timeout=5.0, check=True)
        (res,) = s.set_params("param_target", {"gain": -2.0}, timeout=5.0)
        assert not res.successful
        assert s.set_param("/param_target", "gain", 7, "7", timeout=5.0).successful  # int -> double
        reply = s.trigger("/param_target/report", timeout=5.0, check=True)
        assert json.loads(reply.message)["gain"] == 7.0
        s.set_params("param_target", {"gain": 20.0}, timeout=5.0, check=True)
        assert not s.trigger("/param_target/report", timeout=5.0).success
        with pytest.raises(CCDMPError, match="/param_target/report failed"):
            s.trigger("/param_target/report", timeout=5.0, check=True)

        pub = s.pose_publisher("/probe/pose")
        log = s.poses("/probe/pose", clock=lambda: s.clock.now().nanoseconds, frame=True)
        s.wait(lambda: pub.subscription_count() >= 1, 5.0, "the log to match")
        poses = random_poses(5, seed=4)
        stamps = [pub.publish(p) for p in poses]
        assert s.wait_for(lambda: len(log) == 5, 5.0)
        assert [row[1] for row in log] == pytest.approx(stamps, abs=1e-9)
        np.testing.assert_allclose(np.array([row[2] for row in log]), poses, atol=1e-12)
        assert log.last()[3] == "world" and log[0][0] <= log[-1][0]
        with pytest.raises(CCDMPError, match="timed out after 0.1 s waiting for nothing"):
            s.wait(lambda: False, 0.1, "nothing")
    finally:
        s.close()
        target.close()


def test_a_nodes_parameter_services_are_readied_together_with_one_settle(ros_domain):
    """``ccdmp param set`` calls five of a node's services: made together, they wait one SETTLE_S, not five."""
    from ccdmp_ros.ros.remote_parameters import set_parameters_checked
    from ccdmp_ros.ros.session import SETTLE_S

    target = ParamTarget()
    s = RosSession("settle_probe")
    settles = []
    spin_until_time = s.spin_until_time
    s.spin_until_time = lambda end: (settles.append(end), spin_until_time(end))[1]
    try:
        assert set_parameters_checked(s, [("/param_target", "gain", 4.0, "4")], timeout=10.0) == ["param_target:gain=4"]
        assert s.get_params("param_target", ["gain"], timeout=5.0) == [4.0]
        assert len(settles) == 1, settles  # list, describe, types, get and set_atomically: one wait
        assert len(s._clients) == 5
        with pytest.raises(CCDMPError, match=r"^set: node /nobody not found \(no /nobody/list_parameters\)$"):
            s.prepare_parameter_services("nobody", ("list_parameters", "get_parameters"), timeout=0.3, what="set")
        assert len(settles) == 1 and SETTLE_S > 0
    finally:
        s.close()
        target.close()
