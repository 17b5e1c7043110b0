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

"""The ccdmp node (its own process, over DDS) refuses hostile model files in ~/reload and keeps its goal stream."""

import time

import numpy as np
import pytest

from helpers.data import bomb_text, handover_demo
from helpers.nodes import PoseStreamer, process_output, RosHarness, start_node_process, stop_process

pytestmark = pytest.mark.dds


def test_reload_refuses_a_yaml_bomb_and_an_implausible_model_with_the_stream_running(tmp_path, ros_domain):
    from ccdmp_ros.io import jobs

    model = tmp_path / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=30, output=str(model))
    bomb = tmp_path / "bomb.yaml"
    bomb.write_text(bomb_text())
    tiny_k = tmp_path / "tiny_k.yaml"
    tiny_k.write_text(model.read_text().replace("K: 156.25", "K: 1.0e-300"))
    domain = ros_domain
    node = start_node_process("ccdmp_node", domain, {"model_path": str(model), "rate_hz": 100.0,
                                                     "stale_timeout_s": 2.0})
    h = RosHarness(domain_id=domain)
    streamer = PoseStreamer(h.node, "/ccdmp/leader_pose", [0.6, 0.0, 1.1, 0, 0, 0, 1])
    try:
        goals = h.poses("/ccdmp/follower_goal")
        streamer.start()
        assert h.wait_for(lambda: goals.count() > 20, 30), process_output(node)
        for path, words in ((bomb, "aliases"), (tiny_k, "levels[0].primitive.K: 1e-300 is outside")):
            (res,) = h.set_params("ccdmp", {"model_path": str(path)})
            assert res.successful
            t0 = time.monotonic()
            r = h.trigger("/ccdmp/reload")
            took = time.monotonic() - t0
            time.sleep(0.3)
            assert not r.success and words in r.message and "keeping the running model" in r.message, r.message
            assert "\n" not in r.message
            assert took < 10.0, f"refused after {took:.1f} s"
            stamps = np.array([g[1] for g in goals.since(t0 - 0.3)])
            gaps = np.diff(stamps)
            # 100 Hz: the run went on through the refusal (a restart or a pause would leave a gap)
            assert len(stamps) > 50 * (took + 0.6) and gaps.max() < 0.1, (len(stamps), gaps.max())
        assert node.poll() is None, process_output(node)
    finally:
        streamer.stop()
        h.close()
        rc = stop_process(node)
    assert rc == 0, process_output(node)
