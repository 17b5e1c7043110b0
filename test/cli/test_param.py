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
`ccdmp param get|set|list|describe` against live nodes over localhost DDS, also in a namespace.

The verbs' behaviour is tested in process (``ccdmp_ros.cli.main`` on the test's domain: each call
still discovers the node over DDS, without an interpreter's start-up); the namespace test runs the
installed command end to end.
"""

import time

import numpy as np
import pytest

from ccdmp_ros.ros.session import RosSession
from helpers.cli import ccdmp, ccdmp_in_process, refused, start_exe
from helpers.nodes import PoseStreamer, process_output, stop_process
from helpers.rates import tick_rate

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


def _rate(log, seconds=1.5):
    """Return the tracker's output rate (Hz) over the next ``seconds`` on its tick grid (stamps' median period)."""
    t0 = time.monotonic()
    time.sleep(seconds)
    return tick_rate([r[1] for r in log.since(t0)])


def test_param_get_set_list_describe_on_a_live_tracker(tracker):
    _domain, session, log, proc = tracker  # the domain is this process's (ros_domain): the calls use it
    node = "/leader_tracker"
    r, described, described_topics, rate, frame = (ccdmp_in_process(*c) for c in (
        ("param", "list", node), ("param", "describe", node, "rate_hz"), ("param", "describe", node, "partner_topics"),
        ("param", "get", node, "rate_hz"), ("param", "get", node, "world_frame")))
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line.split(None, 1)[1] for line in r.stdout.splitlines()}
    assert rows["rate_hz"].split() == ["double", "100.0"]
    assert rows["partner_topics"].startswith("string_array, read-only")
    assert rows["partner_topics"].endswith('["/partner/pose"]')
    assert rows["world_frame"].split() == ["string", "world"]

    r = described
    assert r.returncode == 0, r.stderr
    assert "Description: Output rate in Hz." in r.stdout and "Constraints: 0.1 <= rate_hz <= 10000" in r.stdout
    assert "Read only: false" in r.stdout and "Value: 100.0" in r.stdout
    r = described_topics
    assert "Read only: true" in r.stdout and "Type: string_array" in r.stdout

    assert rate.stdout.strip() == "100.0" and frame.stdout.strip() == "world"
    assert 80 < _rate(log) < 120  # the tracker publishes at its rate_hz, 100 Hz
    # set changes what the node reports and what it does
    r = ccdmp_in_process("param", "set", node, "rate_hz", "20")
    assert r.returncode == 0 and r.stdout.strip() == "set leader_tracker:rate_hz=20", r.stderr
    assert ccdmp_in_process("param", "get", node, "rate_hz").stdout.strip() == "20.0"
    assert 15 < _rate(log) < 25

    # refusals: one line with the reason, and the value stays
    negative, word, read_only = (ccdmp_in_process(*c) for c in (
        ("param", "set", node, "rate_hz", "-5"), ("param", "set", node, "rate_hz", "fast"),
        ("param", "set", node, "partner_topics", "[/a]")))
    refused(negative, "param", "rate_hz", "> 0")
    refused(word, "param", "rate_hz", "double")
    refused(read_only, "param", "read-only")
    assert ccdmp_in_process("param", "get", node, "rate_hz").stdout.strip() == "20.0"
    assert 15 < _rate(log, 1.0) < 25
    calls = {("param", "get", node, "no_such_param"): "no parameter 'no_such_param'",
             ("param", "describe", node, "no_such_param"): "no_such_param",
             ("param", "set", node, "no_such_param", "1"): "no_such_param",
             ("param", "get", "/ghost", "rate_hz", "--timeout", "1"): "/ghost not found",
             ("param", "list", "/ghost", "--timeout", "1"): "/ghost not found",
             ("param", "get", "bad name!", "x"): "not a valid ROS node name"}
    for args, words in calls.items():
        r = ccdmp_in_process(*args)
        refused(r, "param", words)


def test_param_reaches_a_node_in_a_namespace(ros_domain):
    proc = start_exe("leader_tracker", ros_domain, "-r", "__ns:=/left", "-p", "rate_hz:=50.0")
    try:
        r = ccdmp("param", "get", "/left/leader_tracker", "rate_hz", "--timeout", "20", domain=ros_domain)
        assert r.returncode == 0 and r.stdout.strip() == "50.0", (r.stderr, process_output(proc))
        assert ccdmp("param", "set", "/left/leader_tracker", "world_frame", "map", domain=ros_domain).returncode == 0
        assert ccdmp("param", "get", "/left/leader_tracker", "world_frame", domain=ros_domain).stdout.strip() == "map"
        refused(ccdmp("param", "get", "/leader_tracker", "rate_hz", "--timeout", "1", domain=ros_domain), "param",
                "/leader_tracker not found")
    finally:
        stop_process(proc)
