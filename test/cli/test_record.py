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

"""`ccdmp record` over real localhost DDS: a stream captured in both storages, SIGTERM closes the bag, refusals."""

import json
import signal
import subprocess
import sys
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from std_msgs.msg import String

from ccdmp_ros.cli.record import record
from ccdmp_ros.io import bags
from ccdmp_ros.ros.session import RosSession
from helpers.data import random_poses
from helpers.domains import ros_env
from helpers.nodes import REPO
from msg_adapters import fill_pose_stamped

pytestmark = pytest.mark.dds


def _run_in_thread(func):
    result = {}

    def run():
        result["rc"] = func()

    th = threading.Thread(target=run)
    th.start()
    return th, result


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
        poses = random_poses(40, seed=3)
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
