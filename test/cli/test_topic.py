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

"""`ccdmp topic list|echo` against a live tracker over localhost DDS: the published values, refusals."""


from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import yaml

from ccdmp_ros.ros.session import RosSession
from helpers.cli import ccdmp, ccdmp_all, refused, refused_in_process, start_exe
from helpers.nodes import PoseStreamer, process_output, stop_process

pytestmark = pytest.mark.dds


PARTNER_POSE = np.array([0.5, -0.25, 1.125, 0.0, 0.0, 0.0, 1.0])


@pytest.fixture
def tracker(ros_domain):
    """Start a leader_tracker process fed by a partner stream at 200 Hz, and a session of the test on its domain."""
    proc = start_exe("leader_tracker", ros_domain, "-p", "stale_timeout_s:=1.0")
    session = RosSession("cli_tools_probe", spin_thread=True)
    streamer = PoseStreamer(session.node, "/partner/pose", PARTNER_POSE, rate_hz=200.0)
    streamer.start()
    try:
        log = session.poses("/ccdmp/leader_pose")
        if not session.wait_for(lambda: len(log) > 5, 30.0):
            raise AssertionError("the tracker published nothing:\n" + process_output(proc))
        yield ros_domain, session, log, proc
    finally:
        streamer.stop()
        session.close()
        stop_process(proc)


def test_topic_list_and_echo_print_the_published_values(tracker, capsys):
    domain, session, log, proc = tracker
    # a fresh participant discovers the others in about a second; under the suite's load it can take longer
    # (the three independent commands side by side: each watches the graph for its --wait)
    r, typed, r_echo = ccdmp_all(("topic", "list", "--wait", "5"), ("topic", "list", "-t", "--wait", "5"),
                                 ("topic", "echo", "/ccdmp/leader_pose", "--count", "3"), domain=domain)
    assert r.returncode == 0, r.stderr
    names = r.stdout.split()
    assert "/ccdmp/leader_pose" in names and "/partner/pose" in names and names == sorted(names)
    assert "/ccdmp/leader_pose [geometry_msgs/msg/PoseStamped]" in typed.stdout.splitlines()

    r = r_echo
    assert r.returncode == 0, r.stderr
    assert r.stdout.endswith("---\n")
    docs = [yaml.safe_load(d) for d in r.stdout.split("---\n") if d.strip()]
    assert len(docs) == 3
    for doc in docs:
        assert doc["header"]["frame_id"] == "world"
        p, q = doc["pose"]["position"], doc["pose"]["orientation"]
        np.testing.assert_allclose([p["x"], p["y"], p["z"], q["x"], q["y"], q["z"], q["w"]], PARTNER_POSE, atol=1e-9)
        assert doc["header"]["stamp"]["sec"] > 0
    stamps = [d["header"]["stamp"]["sec"] + 1e-9 * d["header"]["stamp"]["nanosec"] for d in docs]
    assert stamps == sorted(stamps) and len(set(stamps)) == 3

    # the partner's stream, relayed by name, echoes the values the test publishes
    r = ccdmp("topic", "echo", "partner/pose", "--count", "1", domain=domain)
    doc = yaml.safe_load(r.stdout.split("---\n")[0])
    assert doc["pose"]["position"] == {"x": 0.5, "y": -0.25, "z": 1.125}

    refused(ccdmp("topic", "echo", "/no/such/topic", "--wait", "1", domain=domain), "topic", "/no/such/topic",
            "not found")
    # refusals of the arguments themselves: in process (the same command, no discovery to wait for)
    refused_in_process(capsys, ["topic", "echo", "/ccdmp/leader_pose", "--count", "0"], "topic", "--count")
    refused_in_process(capsys, ["topic", "echo", "/ccdmp/leader_pose", "--timeout", "-1"], "topic", "--timeout")


def test_topic_echo_exits_2_when_no_message_comes(ros_domain):
    session = RosSession("silent_publisher", spin_thread=True)
    session.node.create_publisher(PoseStamped, "/silent", 10)
    try:
        r = ccdmp("topic", "echo", "/silent", "--timeout", "1", domain=ros_domain)
        refused(r, "topic", "no message on /silent")
    finally:
        session.close()
