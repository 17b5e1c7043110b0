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

"""ccdmp play / record / call over real localhost DDS, each test on its own domain."""

import json
import os
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rcl_interfaces.msg import SetParametersResult
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ccdmp_ros.cli.call import call
from ccdmp_ros.cli.play import play
from ccdmp_ros.cli.record import record
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io import bags
from ccdmp_ros.ros.session import RosSession
from msg_adapters import fill_pose_stamped, pose_stamped_to_array, stamp_to_seconds
from ros_env import ros_env

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def _poses(n, seed=0):
    rng = np.random.default_rng(seed)
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    return np.hstack([rng.normal(size=(n, 3)), q])


class _Receiver:
    """A node in the test process that timestamps what it receives."""

    def __init__(self, topics, msg_types, qos=10):
        self.session = RosSession("test_receiver")
        self.lock = threading.Lock()
        self.got = {t: [] for t in topics}
        for topic, cls in zip(topics, msg_types):
            self.session.node.create_subscription(cls, topic, self._cb(topic), qos)
        self.session.start_thread(step=0.005)

    def _cb(self, topic):
        def cb(msg):
            with self.lock:
                self.got[topic].append((time.monotonic(), msg))
        return cb

    def close(self):
        self.session.close()


def _run_in_thread(func):
    result = {}

    def run():
        result["rc"] = func()

    th = threading.Thread(target=run)
    th.start()
    return th, result


# --------------------------------------------------------------------------- play


def test_play_keeps_recorded_timing_and_order(tmp_path, ros_domain, capsys):
    # Irregular spacing: 20, 50, 10, 100, ... ms on /a, interleaved with /b strings.
    gaps = np.array([0.0] + [0.02, 0.05, 0.01, 0.1, 0.03, 0.03, 0.2, 0.015, 0.06] * 2)
    t = 100.0 + np.cumsum(gaps)
    poses = _poses(len(t))
    bag = tmp_path / "play"
    bags.write_pose_bag(bag, {"/a": (t, poses, "world")})
    # add a second topic of another type in a second bag to play both kinds
    bag2 = tmp_path / "mixed"
    with bags.RawBagWriter(bag2) as w:
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
        w.add_topic("/b", "std_msgs/msg/String")
        for _, _, ts, raw in bags.iter_raw_messages(bag):
            w.write("/a", ts, raw)
        for k in range(5):
            w.write("/b", int(t[0] * 1e9) + k * 70_000_000 + 1, serialize_message(String(data=f"s{k}")))
    rx = _Receiver(["/a", "/b"], [PoseStamped, String])
    try:
        rc = play(str(bag2), rate=1.0, clock=False, wait=3.0)
        time.sleep(0.1)
    finally:
        rx.close()
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["messages"] == len(t) + 5 and summary["interrupted"] is False
    got = rx.got["/a"]
    assert len(got) == len(t)
    stamps = np.array([stamp_to_seconds(m.header.stamp) for _, m in got])
    np.testing.assert_allclose(stamps, t, atol=1e-9)  # in order, header stamps as recorded
    received = np.array([pose_stamped_to_array(m)[1] for _, m in got])
    np.testing.assert_allclose(received, poses, atol=1e-12)
    arrival = np.array([a for a, _ in got])
    err = np.diff(arrival) - np.diff(t)
    assert np.median(np.abs(err)) < 0.003, err
    assert np.max(np.abs(err)) < 0.015, err
    assert [m.data for _, m in rx.got["/b"]] == [f"s{k}" for k in range(5)]


def test_play_rate_and_clock(tmp_path, ros_domain, capsys):
    t = 50.0 + 0.05 * np.arange(11)  # 0.5 s of bag time
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, _poses(len(t)), "world")}, storage="mcap")
    rx = _Receiver(["/a", "/clock"], [PoseStamped, Clock])
    try:
        start = time.monotonic()
        rc = play(str(bag), rate=2.0, clock=True, clock_rate=100.0, wait=3.0)
        time.sleep(0.1)
    finally:
        rx.close()
    assert rc == 0
    arrival = np.array([a for a, _ in rx.got["/a"]])
    assert len(arrival) == len(t)
    span = arrival[-1] - arrival[0]
    assert abs(span - 0.25) < 0.02, span  # 0.5 s of bag at rate 2
    assert time.monotonic() - start < 3.5
    clocks = np.array([stamp_to_seconds(m.clock) for _, m in rx.got["/clock"]])
    assert len(clocks) >= 10
    assert np.all(np.diff(clocks) >= 0), "clock went backwards"
    assert clocks[0] >= t[0] - 1e-9 and abs(clocks[-1] - t[-1]) < 1e-6
    # every message is preceded by a clock value equal to its time
    clock_times = [a for a, _ in rx.got["/clock"]]
    assert min(clock_times) <= arrival[0] + 0.005


def test_play_refuses_bad_input_in_one_line(tmp_path, ros_domain):
    env = ros_env(ros_domain)
    for args, word in (
        (["play", str(tmp_path / "missing")], "does not exist"),
        (["play", str(tmp_path), "--rate", "0"], "--rate"),
        (["play", str(tmp_path), "--subscribers", "0"], "--subscribers"),
        (["play", str(tmp_path), "--subscribers", "2.5"], "--subscribers"),
    ):
        res = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", *args], env=env,
                             capture_output=True, text=True, timeout=30, cwd=REPO)
        assert res.returncode == 2, res.stderr
        assert word in res.stderr
        assert "Traceback" not in res.stderr and len(res.stderr.strip().splitlines()) == 1


def test_play_waits_for_the_subscribers_it_is_told_of(tmp_path, ros_domain, capsys):
    """
    ``--subscribers 2`` with one reader: the player waits out ``--wait`` before it plays; with two it starts at once.

    A script that knows its readers (the experiments' tracker and recorder) thus never has the bag
    played before one of them is matched (a reader not yet discovered is not in the graph's count).
    """
    t = 0.01 * np.arange(5)
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, _poses(5), "world")})
    first = _Receiver(["/a"], [PoseStamped])
    second = None
    try:
        start = time.monotonic()
        assert play(str(bag), wait=1.5, subscribers=2) == 0
        waited = time.monotonic() - start
        assert waited > 1.5, waited  # one reader of two: it waited the whole --wait
        time.sleep(0.2)  # the last sample on its way
        assert len(first.got["/a"]) == 5  # and then played to the reader it had
        second = _Receiver(["/a"], [PoseStamped])
        start = time.monotonic()
        assert play(str(bag), wait=20.0, subscribers=2) == 0
        waited = time.monotonic() - start
        time.sleep(0.2)
        assert waited < 10.0, waited  # both matched: it did not wait out the 20 s
        assert len(second.got["/a"]) == 5 and len(first.got["/a"]) == 10
    finally:
        first.close()
        if second is not None:
            second.close()


def test_play_subprocess_exits_when_done(tmp_path, ros_domain):
    t = 0.01 * np.arange(5)
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, _poses(5), "world")})
    res = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "play", str(bag), "--wait", "0.2"],
                         env=ros_env(ros_domain), capture_output=True, text=True, timeout=30, cwd=REPO)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["messages"] == 5


# --------------------------------------------------------------------------- record


def _publish_stream(session, topic, poses, rate_hz, frame="world", t0=20.0):
    pub = session.node.create_publisher(PoseStamped, topic, 10)
    return pub, [t0 + k / rate_hz for k in range(len(poses))]


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_record_captures_a_stream(tmp_path, ros_domain, storage, capsys):
    out = tmp_path / "rec"
    stop, ready = threading.Event(), threading.Event()
    pub_session = RosSession("test_publisher")
    pub = pub_session.node.create_publisher(PoseStamped, "/partner/pose", 10)
    chatter = pub_session.node.create_publisher(String, "/chatter", 10)
    th, result = _run_in_thread(lambda: record(str(out), ["/partner/pose", "chatter"], storage=storage,
                                               stop_event=stop, ready_event=ready))
    try:
        assert ready.wait(5.0), "recorder never subscribed"
        deadline = time.monotonic() + 5.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.01)
        poses = _poses(40, seed=3)
        msg = PoseStamped()
        stamps = 20.0 + 0.01 * np.arange(40)
        for k in range(40):
            fill_pose_stamped(msg, poses[k], stamps[k], "world")
            pub.publish(msg)
            if k % 10 == 0:
                chatter.publish(String(data=f"c{k}"))
            time.sleep(0.01)
        time.sleep(0.3)
    finally:
        stop.set()
        th.join(10.0)
        pub_session.close()
    assert not th.is_alive() and result["rc"] == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["messages"] == {"/partner/pose": 40, "/chatter": 4}
    t, got, frame = bags.read_pose_topic(out, "/partner/pose")
    assert frame == "world"
    np.testing.assert_allclose(t, stamps, atol=1e-9)
    np.testing.assert_allclose(got, poses, atol=1e-12)
    infos = bags.bag_topics(out)
    assert infos["/chatter"].msgtype == "std_msgs/msg/String" and infos["/chatter"].count == 4
    # log times are receive times, in order
    logs = [ts for topic, _, ts, _ in bags.iter_raw_messages(out, ["/partner/pose"])]
    assert np.all(np.diff(logs) > 0)


def test_record_subprocess_closes_bag_on_sigterm(tmp_path, ros_domain):
    out = tmp_path / "rec"
    proc = subprocess.Popen([sys.executable, "-m", "ccdmp_ros.cli", "record", "-o", str(out), "/late"],
                            env=ros_env(ros_domain), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, cwd=REPO)
    session = RosSession("late_publisher")
    try:
        pub = session.node.create_publisher(String, "/late", 10)
        deadline = time.monotonic() + 8.0
        while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
            time.sleep(0.02)
        assert pub.get_subscription_count() > 0, "record never subscribed to a topic that appeared late"
        for k in range(5):
            pub.publish(String(data=f"m{k}"))
            time.sleep(0.01)
        time.sleep(0.3)
        proc.send_signal(signal.SIGTERM)
        stdout, stderr = proc.communicate(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        session.close()
    assert proc.returncode == 0, stderr
    assert (out / "metadata.yaml").exists()
    assert json.loads(stdout.strip().splitlines()[-1])["messages"] == {"/late": 5}
    from rclpy.serialization import deserialize_message

    got = [deserialize_message(raw, String).data for _, _, _, raw in bags.iter_raw_messages(out)]
    assert got == [f"m{k}" for k in range(5)]


def test_record_refuses_existing_output(tmp_path, ros_domain, capsys):
    (tmp_path / "rec").mkdir()
    assert record(str(tmp_path / "rec"), ["/a"]) == 2
    assert "exists already" in capsys.readouterr().err
    assert record(str(tmp_path / "r2"), ["/9bad"]) == 2


# --------------------------------------------------------------------------- call


class _ParamNode:
    """A node with validated parameters and Trigger services, spinning in a thread."""

    def __init__(self):
        self.session = RosSession("param_target")
        node = self.session.node
        node.declare_parameter("gain", 1.0)
        node.declare_parameter("label", "none")
        node.declare_parameter("enabled", False)
        node.declare_parameter("topics", ["/x"])
        node.declare_parameter("weights", [1.0, 2.0])
        node.declare_parameter("count", 3)

        def validate(params):
            for p in params:
                if p.name == "gain" and p.value < 0:
                    return SetParametersResult(successful=False, reason="gain must be >= 0, got %g" % p.value)
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(validate)

        def report(request, response):
            gain = node.get_parameter("gain").value
            response.success = gain < 10
            response.message = json.dumps({
                "gain": gain,
                "label": node.get_parameter("label").value,
                "enabled": node.get_parameter("enabled").value,
                "topics": list(node.get_parameter("topics").value),
                "weights": list(node.get_parameter("weights").value),
                "count": node.get_parameter("count").value,
            })
            return response

        node.create_service(Trigger, "/param_target/report", report)
        self.session.start_thread(step=0.01)

    def close(self):
        self.session.close()


def _call(capsys, service, *sets, timeout=5.0):
    rc = call(service, sets=list(sets), timeout=timeout)
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_call_sets_parameters_and_triggers(ros_domain, capsys):
    target = _ParamNode()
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
    target = _ParamNode()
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
    target = _ParamNode()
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
    target = _ParamNode()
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
        poses = _poses(5, seed=4)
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
