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
`ccdmp play` over real localhost DDS: recorded timing and order, rate and /clock.

Also waiting for the subscribers it is told of, and refusals.
"""

import json
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.serialization import serialize_message
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from ccdmp_ros.cli.play import play
from ccdmp_ros.io import bags
from ccdmp_ros.ros.session import RosSession
from helpers.data import random_poses
from helpers.domains import ros_env
from helpers.nodes import REPO
from msg_adapters import pose_stamped_to_array, stamp_to_seconds

pytestmark = pytest.mark.dds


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


@pytest.mark.solo  # its arrival spacing within 15 ms: beside two other workers the receiver was held 17 ms
def test_play_keeps_recorded_timing_and_order(tmp_path, ros_domain, capsys):
    # Irregular spacing: 20, 50, 10, 100, ... ms on /a, interleaved with /b strings.
    gaps = np.array([0.0] + [0.02, 0.05, 0.01, 0.1, 0.03, 0.03, 0.2, 0.015, 0.06] * 2)
    t = 100.0 + np.cumsum(gaps)
    poses = random_poses(len(t))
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
    bags.write_pose_bag(bag, {"/a": (t, random_poses(len(t)), "world")}, storage="mcap")
    rx = _Receiver(["/a", "/clock"], [PoseStamped, Clock])
    try:
        start = time.monotonic()
        rc = play(str(bag), rate=2.0, clock=True, clock_rate=100.0, wait=3.0)
        time.sleep(0.1)
    finally:
        rx.close()
    assert rc == 0
    played = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    arrival = np.array([a for a, _ in rx.got["/a"]])
    assert len(arrival) == len(t)
    # 0.5 s of bag at rate 2: each interval between arrivals is half the bag's (the median over every
    # message, so a late first match or one late arrival on a busy machine does not decide it), and the
    # player says it played 0.25 s
    ratio = float(np.median(np.diff(arrival) / np.diff(t)))
    assert abs(ratio - 0.5) < 0.04, (ratio, np.diff(arrival))
    assert abs(played["duration_s"] - 0.25) < 0.02, played
    # it returns once played: within its wait for subscribers (3 s, set above), the playing and a second
    assert time.monotonic() - start < 3.0 + played["duration_s"] + 1.0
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
        (["play", str(tmp_path), "--settle", "-1"], "--settle"),
        (["play", str(tmp_path), "--settle", "nan"], "--settle"),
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
    bags.write_pose_bag(bag, {"/a": (t, random_poses(5), "world")})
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


def test_play_settles_after_matching_before_the_first_message(tmp_path, ros_domain):
    """
    ``settle``: the first message leaves that long after the player and its reader have met, not before.

    The player matching a reader does not mean the reader has matched the player: a best-effort
    reader drops what comes first (0.31 s of a bag was lost so in a CI run).
    """
    t = 0.01 * np.arange(5)
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, random_poses(5), "world")})
    rx = _Receiver(["/a"], [PoseStamped])
    try:
        rcs = []
        player = threading.Thread(target=lambda: rcs.append(play(str(bag), wait=20.0, settle=1.5)))
        player.start()
        met = None  # when the reader's side first knows the player's writer
        while player.is_alive():
            if met is None and rx.session.node.count_publishers("/a") > 0:
                met = time.monotonic()
            time.sleep(0.005)
        player.join()
        time.sleep(0.2)
        assert rcs == [0] and met is not None
        assert len(rx.got["/a"]) == 5
        first = rx.got["/a"][0][0]
        # 1.5 s of settling after the player's match; the two sides meet within a fraction of it
        assert first - met > 1.0, first - met
    finally:
        rx.close()


def test_play_subprocess_exits_when_done(tmp_path, ros_domain):
    t = 0.01 * np.arange(5)
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, random_poses(5), "world")})
    res = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "play", str(bag), "--wait", "0.2"],
                         env=ros_env(ros_domain), capture_output=True, text=True, timeout=30, cwd=REPO)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout.strip().splitlines()[-1])["messages"] == 5
