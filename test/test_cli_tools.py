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
The command line's tools: help, --version, node executables' options, param, topic, atomic call --set.

``ccdmp param``, ``ccdmp topic`` and ``ccdmp call --set`` run against real nodes over localhost DDS.
Every command runs as the real ``ccdmp`` (or node) executable in a subprocess, on the test's own domain.
"""

import argparse
import importlib
import os
import subprocess
import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
import yaml

from ccdmp_ros.cli import build_parser, VERBS
from ccdmp_ros.ros.session import RosSession
from node_helpers import log_file, PoseStreamer, process_output, stop_process
from ros_env import ros_env

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
BIN = os.path.dirname(sys.executable)
NODE_EXES = {"ccdmp_node": "ccdmp_node", "leader_tracker": "leader_tracker", "ccdmp_learner": "ccdmp_learner"}
PARTNER_POSE = np.array([0.5, -0.25, 1.125, 0.0, 0.0, 0.0, 1.0])


def _exe(name):
    path = os.path.join(BIN, name)
    assert os.path.exists(path), f"console script {name} is not installed in {BIN}"
    return path


def ccdmp(*args, domain=None, timeout=60):
    """Run the real ``ccdmp`` command; return the CompletedProcess."""
    env = ros_env(domain) if domain is not None else dict(os.environ)
    return subprocess.run([_exe("ccdmp"), *[str(a) for a in args]], env=env, capture_output=True, text=True,
                          timeout=timeout, cwd=REPO)


def ccdmp_all(*calls, domain=None):
    """Run independent ``ccdmp`` calls (argument tuples) side by side; return their CompletedProcesses in order."""
    from concurrent.futures import ThreadPoolExecutor

    with ThreadPoolExecutor(max_workers=len(calls)) as pool:
        return list(pool.map(lambda args: ccdmp(*args, domain=domain), calls))


def refused(r, verb, *words):
    """Check a refusal: exit 2, one line ``ccdmp <verb>: error: ...`` with ``words``, no traceback, no output."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stdout, r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"ccdmp {verb}: error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert r.stdout == ""
    return lines[0]


def start_exe(name, domain, *ros_args):
    """Start a node's console script with ``--ros-args *ros_args``; output into a log file."""
    log = log_file(name)
    cmd = [_exe(name)] + (["--ros-args", *ros_args] if ros_args else [])
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT, cwd=REPO)
    proc.log_path = log.name
    return proc


# --------------------------------------------------------------------------- help and version

def _walk(parser, path=()):
    """Yield ``(path, action)`` for every action of ``parser`` and of all its subparsers."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help for a in action._choices_actions}
            for name, sub in action.choices.items():
                yield path + (name,), ("subcommand", helps.get(name))
                yield from _walk(sub, path + (name,))
        else:
            yield path, action


def test_every_option_of_every_verb_has_help():
    parser = build_parser()
    missing, seen = [], set()
    for path, action in _walk(parser):
        if isinstance(action, tuple):
            seen.add(path)
            if not action[1] or action[1] == argparse.SUPPRESS:
                missing.append(" ".join(path) + " (the verb)")
            continue
        if not action.help or action.help == argparse.SUPPRESS or not action.help.strip():
            missing.append(" ".join(path) + " " + ("/".join(action.option_strings) or action.dest))
    assert not missing, f"without help: {missing}"
    expected = {(v,) for v in VERBS} | {("param", s) for s in ("get", "set", "list", "describe")} | {
        ("topic", "list"), ("topic", "echo"), ("bag", "info")}
    assert expected <= seen, expected - seen
    # the options named in the issue have help that says what they do
    texts = {(p, tuple(a.option_strings)): a.help for p, a in _walk(parser) if not isinstance(a, tuple)}
    assert "discrete-periodic" in texts[(("learn",), ("--mode",))]
    assert "start" in texts[(("rollout",), ("--follower-start",))]
    assert "goal" in texts[(("rollout",), ("--leader-goal",))]
    assert "folder" in texts[(("demo",), ("--out",))]


def test_help_of_every_verb_exits_0_and_version_is_the_package_version():
    from importlib.metadata import version

    r = ccdmp("--version")
    assert r.returncode == 0 and r.stdout.strip() == f"ccdmp {version('ccdmp_ros')}", (r.stdout, r.stderr)
    assert version("ccdmp_ros") == importlib.import_module("ccdmp_ros").__version__
    for path in [(), *[(v,) for v in VERBS], ("param", "set"), ("topic", "echo"), ("bag", "info")]:
        r = ccdmp(*path, "--help")
        assert r.returncode == 0 and r.stdout.startswith("usage: ccdmp"), (path, r.stderr)
    r = ccdmp("param", "frobnicate")
    assert r.returncode == 2 and "Traceback" not in r.stderr


def test_bad_arguments_are_one_line_with_exit_2():
    for args, verb, words in (
            (["rollout", "m.yaml", "-o", "x.csv", "--dt", "abc"], "rollout", ["--dt", "abc"]),
            (["learn", "--mode", "bogus", "--follower", "f.csv", "-o", "m.yaml"], "learn", ["--mode", "bogus"]),
            (["param", "get"], "param get", ["NODE", "NAME"]),
            (["topic", "echo", "/a", "--count", "many"], "topic echo", ["--count"]),
            (["bag", "info"], "bag info", ["BAG"]),
            ([], "", ["VERB"])):
        r = ccdmp(*args)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert lines[0].startswith(" ".join(["ccdmp", verb]).strip() + ": error: "), lines
        assert all(w in lines[0] for w in words), (words, lines)


def test_an_unexpected_failure_is_one_line_too(monkeypatch, capsys):
    from ccdmp_ros import cli
    from ccdmp_ros.cli import bag

    def broken(path):
        raise RuntimeError("something inside\nbroke")

    monkeypatch.setattr(bag, "info", broken)
    monkeypatch.delenv("CCDMP_DEBUG", raising=False)
    assert cli.main(["bag", "info", "x"]) == 2
    assert capsys.readouterr().err == ("ccdmp bag: error: RuntimeError: something inside broke "
                                       "(CCDMP_DEBUG=1 shows the traceback)\n")
    monkeypatch.setenv("CCDMP_DEBUG", "1")
    with pytest.raises(RuntimeError):
        cli.main(["bag", "info", "x"])


# --------------------------------------------------------------------------- node executables

@pytest.mark.parametrize("exe", sorted(NODE_EXES))
def test_node_help_prints_usage_without_starting_ros(exe, tmp_path, ros_domain):
    module = importlib.import_module(f"ccdmp_ros.nodes.{exe}")
    env = ros_env(ros_domain)
    env["ROS_LOG_DIR"] = str(tmp_path / "log")
    start = time.monotonic()
    for flag in ("--help", "-h"):
        r = subprocess.run([_exe(exe), flag], env=env, capture_output=True, text=True, timeout=30)
        assert r.returncode == 0, r.stderr
        assert r.stdout.startswith(f"usage: {exe} ") and "--ros-args" in r.stdout
        for spec in module.PARAMS:  # every parameter is documented with its default
            assert f"  {spec.name} (" in r.stdout, spec.name
    assert time.monotonic() - start < 20
    assert not (tmp_path / "log").exists(), "rclpy was initialised (it created a log folder)"


@pytest.mark.parametrize("exe", sorted(NODE_EXES))
def test_node_bad_params_file_is_one_line(exe, tmp_path, ros_domain):
    not_yaml = tmp_path / "bad.yaml"
    not_yaml.write_text("a: [\n")
    env = ros_env(ros_domain)
    for args, words in ((["--params-file", "/missing.yaml"], ["/missing.yaml", "no such file"]),
                        (["--params-file", str(not_yaml)], [str(not_yaml), "not YAML"]),
                        (["--params-file", str(tmp_path)], ["not a file"]),
                        (["--bogus-option"], ["--bogus-option"])):
        r = subprocess.run([_exe(exe), "--ros-args", *args], env=env, capture_output=True, text=True, timeout=30)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, (args, r.stderr)
        assert "cannot start" in lines[0] and all(w in lines[0] for w in words), (args, lines)


def test_node_takes_the_params_file_launch_ros_writes(tmp_path, ros_domain):
    """launch_ros writes list values with a python/tuple tag; rcl reads them, so the node must start with them."""
    params = tmp_path / "launch_params.yaml"
    params.write_text("/**:\n  ros__parameters:\n    partner_topics: !!python/tuple\n    - /surface/pose\n"
                      "    rate_hz: 50.0\n")
    proc = start_exe("leader_tracker", ros_domain, "--params-file", str(params))
    try:
        deadline = time.monotonic() + 20
        while time.monotonic() < deadline and "tracking" not in process_output(proc) and proc.poll() is None:
            time.sleep(0.2)
        out = process_output(proc)
        assert proc.poll() is None, out
        assert "tracking /surface/pose -> /ccdmp/leader_pose at 50 Hz" in out, out
    finally:
        stop_process(proc)


# --------------------------------------------------------------------------- param and topic against a live node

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
    """Messages per second arriving in the next ``seconds``."""
    n0 = len(log)
    time.sleep(seconds)
    return (len(log) - n0) / seconds


def test_param_get_set_list_describe_on_a_live_tracker(tracker):
    domain, session, log, proc = tracker
    node = "/leader_tracker"
    r = ccdmp("param", "list", node, domain=domain)
    assert r.returncode == 0, r.stderr
    rows = {line.split()[0]: line.split(None, 1)[1] for line in r.stdout.splitlines()}
    assert rows["rate_hz"].split() == ["double", "100.0"]
    assert rows["partner_topics"].startswith("string_array, read-only")
    assert rows["partner_topics"].endswith('["/partner/pose"]')
    assert rows["world_frame"].split() == ["string", "world"]

    r = ccdmp("param", "describe", node, "rate_hz", domain=domain)
    assert r.returncode == 0, r.stderr
    assert "Description: Output rate in Hz." in r.stdout and "Constraints: 0.1 <= rate_hz <= 10000" in r.stdout
    assert "Read only: false" in r.stdout and "Value: 100.0" in r.stdout
    r = ccdmp("param", "describe", node, "partner_topics", domain=domain)
    assert "Read only: true" in r.stdout and "Type: string_array" in r.stdout

    rate, frame = ccdmp_all(("param", "get", node, "rate_hz"), ("param", "get", node, "world_frame"), domain=domain)
    assert rate.stdout.strip() == "100.0" and frame.stdout.strip() == "world"
    assert 80 < _rate(log) < 120  # the tracker publishes at its rate_hz, 100 Hz
    # set changes what the node reports and what it does
    r = ccdmp("param", "set", node, "rate_hz", "20", domain=domain)
    assert r.returncode == 0 and r.stdout.strip() == "set leader_tracker:rate_hz=20", r.stderr
    assert ccdmp("param", "get", node, "rate_hz", domain=domain).stdout.strip() == "20.0"
    assert 15 < _rate(log) < 25

    # refusals: one line with the reason, and the value stays
    negative, word, read_only = ccdmp_all(("param", "set", node, "rate_hz", "-5"), ("param", "set", node, "rate_hz",
                                          "fast"), ("param", "set", node, "partner_topics", "[/a]"), domain=domain)
    refused(negative, "param", "rate_hz", "> 0")
    refused(word, "param", "rate_hz", "double")
    refused(read_only, "param", "read-only")
    assert ccdmp("param", "get", node, "rate_hz", domain=domain).stdout.strip() == "20.0"
    assert 15 < _rate(log, 1.0) < 25
    calls = {("param", "get", node, "no_such_param"): "no parameter 'no_such_param'",
             ("param", "describe", node, "no_such_param"): "no_such_param",
             ("param", "set", node, "no_such_param", "1"): "no_such_param",
             ("param", "get", "/ghost", "rate_hz", "--timeout", "1"): "/ghost not found",
             ("param", "list", "/ghost", "--timeout", "1"): "/ghost not found",
             ("param", "get", "bad name!", "x"): "not a valid ROS node name"}
    for r, words in zip(ccdmp_all(*calls, domain=domain), calls.values()):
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


def test_topic_list_and_echo_print_the_published_values(tracker):
    domain, session, log, proc = tracker
    # a fresh participant discovers the others in about a second; under the suite's load it can take longer
    r = ccdmp("topic", "list", "--wait", "5", domain=domain)
    assert r.returncode == 0, r.stderr
    names = r.stdout.split()
    assert "/ccdmp/leader_pose" in names and "/partner/pose" in names and names == sorted(names)
    r = ccdmp("topic", "list", "-t", "--wait", "5", domain=domain)
    assert "/ccdmp/leader_pose [geometry_msgs/msg/PoseStamped]" in r.stdout.splitlines()

    r = ccdmp("topic", "echo", "/ccdmp/leader_pose", "--count", "3", domain=domain)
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
    refused(ccdmp("topic", "echo", "/ccdmp/leader_pose", "--count", "0", domain=domain), "topic", "--count")
    refused(ccdmp("topic", "echo", "/ccdmp/leader_pose", "--timeout", "-1", domain=domain), "topic", "--timeout")


def test_topic_echo_exits_2_when_no_message_comes(ros_domain):
    session = RosSession("silent_publisher", spin_thread=True)
    session.node.create_publisher(PoseStamped, "/silent", 10)
    try:
        r = ccdmp("topic", "echo", "/silent", "--timeout", "1", domain=ros_domain)
        refused(r, "topic", "no message on /silent")
    finally:
        session.close()


# --------------------------------------------------------------------------- call --set: all or nothing

def test_call_set_is_all_or_nothing_across_nodes(ros_domain):
    tracker = start_exe("leader_tracker", ros_domain)
    node = start_exe("ccdmp_node", ros_domain, "-p", "autostart:=false")
    try:
        def get(*pairs):
            """Return the values of ``(node, name)`` pairs, read side by side."""
            out = ccdmp_all(*[("param", "get", n, name, "--timeout", "20") for n, name in pairs], domain=ros_domain)
            for r in out:
                assert r.returncode == 0, (r.stderr, process_output(tracker), process_output(node))
            return tuple(r.stdout.strip() for r in out)

        assert get(("/ccdmp", "temporal_factor_ratio"), ("/leader_tracker", "rate_hz")) == ("1.0", "100.0")
        # the last value is refused by the node: nothing of the list is set, on either node
        r = ccdmp("call", "/ccdmp/stop", "--set", "leader_tracker:rate_hz=50", "--set", "ccdmp:temporal_factor_ratio=2",
                  "--set", "ccdmp:rate_hz=-1", domain=ros_domain)
        line = refused(r, "call", "rate_hz=-1", "refused", "nothing set")
        assert "temporal_factor_ratio" in line  # the node's set, named, and why
        # the tracker's value was set first, then put back
        assert get(("/ccdmp", "temporal_factor_ratio"), ("/ccdmp", "rate_hz"), ("/leader_tracker", "rate_hz")) == (
            "1.0", "100.0", "100.0")
        # a value of the wrong type is found before anything is set
        r = ccdmp("call", "/ccdmp/stop", "--set", "ccdmp:temporal_factor_ratio=2", "--set", "ccdmp:autostart=maybe",
                  domain=ros_domain)
        refused(r, "call", "autostart", "bool")
        assert get(("/ccdmp", "temporal_factor_ratio")) == ("1.0",)
        # all good: all set, then the service is called
        r = ccdmp("call", "/ccdmp/stop", "--set", "ccdmp:temporal_factor_ratio=2", "--set", "leader_tracker:rate_hz=50",
                  domain=ros_domain)
        assert r.returncode in (0, 1) and '"success"' in r.stdout, r.stderr
        assert get(("/ccdmp", "temporal_factor_ratio"), ("/leader_tracker", "rate_hz")) == ("2.0", "50.0")
    finally:
        stop_process(node)
        stop_process(tracker)
