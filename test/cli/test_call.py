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
`ccdmp call` over real localhost DDS: parameters set, then the service triggered.

All or nothing across nodes; refusals in one line.
"""

import json
import subprocess
import sys

import pytest

from ccdmp_ros.cli.call import call
from ccdmp_ros.ros.remote_parameters import format_value
from helpers.cli import ccdmp_in_process, refused, start_exe
from helpers.domains import ros_env
from helpers.nodes import ParamTarget, process_output, REPO, RosHarness, stop_process

pytestmark = pytest.mark.dds


def _call(capsys, service, *sets, timeout=5.0):
    rc = call(service, sets=list(sets), timeout=timeout)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_call_sets_parameters_and_triggers(ros_domain, capsys):
    target = ParamTarget()
    try:
        rc, out, err = _call(
            capsys, "/param_target/report",
            "param_target:gain=2",  # YAML int, coerced to the declared double
            "/param_target:label=hello world",
            "param_target:enabled=true",
            "param_target:topics=[/a, /b]",
            "param_target:weights=[3, 4.5]",
            "param_target:count=7",
        )
        assert rc == 0, err
        reply = json.loads(out.strip().splitlines()[-1])
        assert reply["success"] is True
        state = json.loads(reply["message"])
        assert state == {"gain": 2.0, "label": "hello world", "enabled": True,
                         "topics": ["/a", "/b"], "weights": [3.0, 4.5], "count": 7}

        # a refused value: exit 2 with the node's reason, and the old value stays
        rc, out, err = _call(capsys, "/param_target/report", "param_target:gain=-1")
        assert rc == 2
        assert "gain must be >= 0, got -1" in err and "refused" in err
        assert out == ""
        rc, out, _ = _call(capsys, "/param_target/report")
        assert rc == 0 and json.loads(json.loads(out)["message"])["gain"] == 2.0

        # the wrong type for a declared parameter is refused by rclpy with its reason
        rc, _, err = _call(capsys, "/param_target/report", "param_target:count=abc")
        assert rc == 2 and "refused" in err

        # success false -> exit 1, still prints the response
        rc, out, _ = _call(capsys, "/param_target/report", "param_target:gain=20")
        assert rc == 1 and json.loads(out)["success"] is False
    finally:
        target.close()


def test_call_bad_input_and_timeouts(ros_domain, capsys):
    target = ParamTarget()
    try:
        rc, _, err = _call(capsys, "/param_target/report", "no-colon-here")
        assert rc == 2 and "NODE:NAME=VALUE" in err
        rc, _, err = _call(capsys, "/nobody/home", timeout=0.5)
        assert rc == 2 and "not available" in err
        rc, _, err = _call(capsys, "/param_target/report", "ghost_node:x=1", timeout=0.5)
        assert rc == 2 and "ghost_node not found" in err
        rc, _, err = _call(capsys, "/param_target/get_parameters")
        assert rc == 2 and "not std_srvs/srv/Trigger" in err
        for e in (err,):
            assert "Traceback" not in e and len(e.strip().splitlines()) == 1
    finally:
        target.close()


def test_call_subprocess_prints_json(ros_domain):
    target = ParamTarget()
    try:
        res = subprocess.run(
            [sys.executable, "-m", "ccdmp_ros.cli", "call", "/param_target/report",
             "--set", "param_target:label=from_cli", "--timeout", "5"],
            env=ros_env(ros_domain), capture_output=True, text=True, timeout=30, cwd=REPO)
    finally:
        target.close()
    assert res.returncode == 0, res.stderr
    reply = json.loads(res.stdout)
    assert reply["success"] is True and json.loads(reply["message"])["label"] == "from_cli"


def test_call_set_is_all_or_nothing_across_nodes(ros_domain):
    tracker = start_exe("leader_tracker", ros_domain)
    node = start_exe("ccdmp_node", ros_domain, "-p", "autostart:=false")
    # the values are read by this test's own session, as `ccdmp param get` prints them (that verb has its
    # own tests): one discovery for the whole test instead of one per read
    h = RosHarness(domain_id=ros_domain)
    try:
        def get(*pairs):
            """Return the values of ``(node, name)`` pairs as ``ccdmp param get`` prints them."""
            try:
                return tuple(format_value(h.get_params(n, [name], 20)[0]) for n, name in pairs)
            except AssertionError as exc:
                raise AssertionError(f"{exc}\n{process_output(tracker)}\n{process_output(node)}") from exc

        assert get(("/ccdmp", "temporal_factor_ratio"), ("/leader_tracker", "rate_hz")) == ("1.0", "100.0")
        # the last value is refused by the node: nothing of the list is set, on either node (the command in
        # process: test_call_subprocess_prints_json runs it end to end)
        r = ccdmp_in_process("call", "/ccdmp/stop", "--set", "leader_tracker:rate_hz=50", "--set",
                             "ccdmp:temporal_factor_ratio=2",
                             "--set", "ccdmp:rate_hz=-1")
        line = refused(r, "call", "rate_hz=-1", "refused", "nothing set")
        assert "temporal_factor_ratio" in line  # the node's set, named, and why
        # the tracker's value was set first, then put back
        assert get(("/ccdmp", "temporal_factor_ratio"), ("/ccdmp", "rate_hz"), ("/leader_tracker", "rate_hz")) == (
            "1.0", "100.0", "100.0")
        # a value of the wrong type is found before anything is set
        r = ccdmp_in_process("call", "/ccdmp/stop", "--set", "ccdmp:temporal_factor_ratio=2", "--set",
                             "ccdmp:autostart=maybe")
        refused(r, "call", "autostart", "bool")
        assert get(("/ccdmp", "temporal_factor_ratio")) == ("1.0",)
        # all good: all set, then the service is called
        r = ccdmp_in_process("call", "/ccdmp/stop", "--set", "ccdmp:temporal_factor_ratio=2", "--set",
                             "leader_tracker:rate_hz=50")
        assert r.returncode in (0, 1) and '"success"' in r.stdout, r.stderr
        assert get(("/ccdmp", "temporal_factor_ratio"), ("/leader_tracker", "rate_hz")) == ("2.0", "50.0")
    finally:
        h.close()
        stop_process(node)
        stop_process(tracker)
