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
The ccdmp node with ``clock_source: partner`` over real DDS (issue 9): in phase with a faster partner.

A periodic-periodic model learned at 1 Hz; the partner stirs at 1.25 Hz elsewhere. On ``~/phase``
the follower's phase must be the partner's true phase within 0.05 cycles three cycles after the
estimator has the partner, and the partner's estimated frequency 1.25 Hz.
"""
import math
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.parameter import Parameter
from std_msgs.msg import Float64MultiArray

from ccdmp_ros.experiments.partner_clock import ellipse as pattern
from ccdmp_ros.nodes.ccdmp_node import CCDMPNode
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.nodes import RosHarness
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds

PARTNER_HZ = 1.25


@pytest.fixture(scope="module")
def periodic_model(tmp_path_factory):
    from ccdmp_ros.io import jobs

    t = np.arange(0, 6.0, 0.01)
    path = tmp_path_factory.mktemp("models") / "stirring.yaml"
    jobs.learn_to_file("periodic-periodic", follower=(t, pattern(t + 0.25, center=(0.5, 0.3, 1.0), radius=0.08)),
                       leader=(t, pattern(t)), n_basis=30, output=str(path))
    return str(path)


class Partner:
    """Publishes the stirring partner at PARTNER_HZ from a thread; its true phase is a function of time."""

    def __init__(self, node, phi0=0.3):
        self.pub = node.create_publisher(PoseStamped, "/ccdmp/leader_pose", STREAM_PUB_QOS)
        self.clock = node.get_clock()
        self.phi0 = phi0
        self.t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def phase(self, t_mono):
        return self.phi0 + PARTNER_HZ * (t_mono - self.t0)

    def _run(self):
        while not self._stop.is_set():
            pose = pattern([self.phase(time.monotonic())], center=(0.2, -0.4, 0.9))[0]
            self.pub.publish(pose_to_pose_stamped(pose, self.clock.now().nanoseconds * 1e-9, "world"))
            time.sleep(0.01)

    def start(self):
        self._thread.start()

    def stop(self):
        self._stop.set()
        self._thread.join()


def test_the_follower_keeps_the_partners_phase_over_dds(periodic_model, ros_domain):
    h = RosHarness(domain_id=ros_domain)
    partner = None
    try:
        node = h.add_node(CCDMPNode(context=h.context, parameter_overrides=[
            Parameter("model_path", value=periodic_model), Parameter("clock_source", value="partner"),
            Parameter("leader_source", value="topic"), Parameter("rate_hz", value=100.0)]))
        assert node.model.clock_source == "partner", node.model.clock_source
        phases = h.log("/ccdmp/phase", Float64MultiArray, lambda m: (np.array(m.data),))
        h.poses("/ccdmp/follower_goal")  # a subscriber: the run begins
        partner = Partner(h.node)
        partner.start()
        assert h.wait_for(lambda: phases.count() > 0, 10), "no phase published"
        t_first = phases.since(0)[0][0]
        # one demonstrated period to acquire the partner, then three of its cycles to lock
        settled = t_first + 1.0 + 3.0 / PARTNER_HZ
        time.sleep(max(0.0, settled + 2.0 - time.monotonic()))
        rows = [(t, v) for t, v in phases.since(settled)]
        assert len(rows) > 100, len(rows)
        err = [((v[1] / (2 * math.pi) - partner.phase(t)) + 0.5) % 1.0 - 0.5 for t, v in rows]
        # the phase message left the node a few ms before it arrived here: 0.01 cycles at most
        assert max(abs(e) for e in err) < 0.05 + 0.01, max(abs(e) for e in err)
        assert np.median([v[4] for _t, v in rows]) == pytest.approx(PARTNER_HZ, rel=0.03)
        assert node.model.estimator.mode == "partner"
    finally:
        if partner is not None:
            partner.stop()
        h.close()
