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

"""ccdmp_ros.io.bags: pose bags through both storages, raw messages, and clear refusals."""

import os
import subprocess
import sys

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import String

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io import bags, sources

STORAGES = ["sqlite3", "mcap"]


def _trajectory(n=200, t0=3.0, dt=0.01, seed=1):
    rng = np.random.default_rng(seed)
    t = t0 + dt * np.arange(n) + rng.uniform(0, dt / 3, n)  # irregular, increasing
    q = rng.normal(size=(n, 4))
    q /= np.linalg.norm(q, axis=1)[:, None]
    p = np.cumsum(rng.normal(scale=0.01, size=(n, 3)), axis=0) + [0.4, -0.1, 1.2]
    return t, np.hstack([p, q])


def _pose_msg(t_ns, pose, frame="world"):
    m = PoseStamped()
    m.header.stamp.sec = int(t_ns // 1_000_000_000)
    m.header.stamp.nanosec = int(t_ns % 1_000_000_000)
    m.header.frame_id = frame
    m.pose.position.x, m.pose.position.y, m.pose.position.z = (float(v) for v in pose[:3])
    (m.pose.orientation.x, m.pose.orientation.y, m.pose.orientation.z,
     m.pose.orientation.w) = (float(v) for v in pose[3:])
    return m


@pytest.mark.parametrize("storage", STORAGES)
def test_pose_round_trip_both_storages(tmp_path, storage):
    t1, p1 = _trajectory(300, seed=1)
    t2, p2 = _trajectory(50, t0=3.005, dt=0.1, seed=2)
    bag = tmp_path / "demo"
    bags.write_pose_bag(bag, {"/partner/pose": (t1, p1, "world"), "/robot/pose": (t2, p2, "map")},
                        storage=storage)
    assert (bag / "metadata.yaml").exists()
    for topic, t, p, frame in (("/partner/pose", t1, p1, "world"), ("/robot/pose", t2, p2, "map")):
        tr, pr, fr = bags.read_pose_topic(bag, topic)
        assert fr == frame
        assert pr.shape == p.shape
        np.testing.assert_allclose(pr, p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(tr, t, rtol=0, atol=1e-9)  # nanosecond stamps
    infos = bags.bag_topics(bag)
    assert infos["/partner/pose"] == (bags.POSE_STAMPED, 300, infos["/partner/pose"].qos)
    assert infos["/robot/pose"].count == 50
    # The single storage file can be read on its own too.
    (storage_file,) = [f for f in bag.iterdir() if f.suffix in (".db3", ".mcap")]
    tr, pr, _ = bags.read_pose_topic(storage_file, "/robot/pose")
    np.testing.assert_allclose(pr, p2, atol=1e-12)


@pytest.mark.parametrize("storage", STORAGES)
def test_written_bag_deserialises_with_rclpy(tmp_path, storage):
    t, p = _trajectory(20)
    bag = tmp_path / "b"
    bags.write_pose_bag(bag, {"/a": (t, p, "world")}, storage=storage)
    raw = list(bags.iter_raw_messages(bag))
    assert len(raw) == 20
    for k, (topic, msgtype, ts, data) in enumerate(raw):
        assert topic == "/a" and msgtype == "geometry_msgs/msg/PoseStamped"
        msg = deserialize_message(data, PoseStamped)
        assert msg.header.frame_id == "world"
        stamp_ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        assert stamp_ns == ts == round(t[k] * 1e9)
        got = [msg.pose.position.x, msg.pose.position.y, msg.pose.position.z,
               msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
               msg.pose.orientation.w]
        np.testing.assert_allclose(got, p[k], atol=1e-12)


@pytest.mark.dds
def test_type_hash_matches_rclpy(tmp_path, ros_domain):
    """The RIHS01 hash stored in the bag is the one rclpy announces on the graph."""
    import rclpy
    from rclpy.context import Context

    t, p = _trajectory(3)
    bags.write_pose_bag(tmp_path / "b", {"/a": (t, p, "world")})
    (conn_hash,) = {c.digest for c in _connections(tmp_path / "b")}
    ctx = Context()
    rclpy.init(context=ctx)
    try:
        node = rclpy.create_node("hash_probe", context=ctx)
        node.create_publisher(PoseStamped, "/hash_probe", 1)
        (info,) = node.get_publishers_info_by_topic("/hash_probe")
        assert str(info.topic_type_hash) == conn_hash
        node.destroy_node()
    finally:
        ctx.try_shutdown()


def _connections(bag):
    from rosbags.rosbag2 import Reader

    with Reader(bag) as r:
        return list(r.connections)


@pytest.mark.parametrize("storage", STORAGES)
def test_raw_writer_round_trip_other_types(tmp_path, storage):
    bag = tmp_path / "raw"
    with bags.RawBagWriter(bag, storage=storage) as w:
        w.add_topic("/chatter", "std_msgs/msg/String")
        for k in range(5):
            w.write("/chatter", 1_000 + k, serialize_message(String(data=f"hello {k}")))
    assert w.counts == {"/chatter": 5}
    got = [(ts, deserialize_message(d, String).data) for _, _, ts, d in bags.iter_raw_messages(bag)]
    assert got == [(1_000 + k, f"hello {k}") for k in range(5)]
    with pytest.raises(CCDMPError, match="has type std_msgs/msg/String"):
        bags.read_pose_topic(bag, "/chatter")


def test_zero_stamps_fall_back_to_log_time(tmp_path):
    bag = tmp_path / "zero"
    _, p = _trajectory(10)
    log = [5_000_000_000 + k * 20_000_000 for k in range(10)]
    with bags.RawBagWriter(bag) as w:
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
        for k in range(10):
            w.write("/a", log[k], serialize_message(_pose_msg(0, p[k])))
    t, poses, _ = bags.read_pose_topic(bag, "/a")
    np.testing.assert_allclose(t, np.array(log) * 1e-9, atol=1e-12)
    np.testing.assert_allclose(poses, p, atol=1e-12)


def test_out_of_order_sorted_and_duplicates_dropped(tmp_path):
    bag = tmp_path / "dup"
    _, p = _trajectory(6)
    stamps = [3_000_000_000, 1_000_000_000, 2_000_000_000, 2_000_000_000, 4_000_000_000, 4_000_000_000]
    with bags.RawBagWriter(bag) as w:
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
        for k, st in enumerate(stamps):
            w.write("/a", 10_000_000_000 + k, serialize_message(_pose_msg(st, p[k])))
    t, poses, _ = bags.read_pose_topic(bag, "/a")
    np.testing.assert_allclose(t, [1.0, 2.0, 3.0, 4.0])
    # the first message at a repeated stamp is kept
    np.testing.assert_allclose(poses, p[[1, 2, 0, 4]], atol=1e-12)


def test_quaternions_normalised_on_read(tmp_path):
    t, p = _trajectory(5)
    p[:, 3:] *= 3.0
    bags.write_pose_bag(tmp_path / "b", {"/a": (t, p, "world")})
    _, poses, _ = bags.read_pose_topic(tmp_path / "b", "/a")
    np.testing.assert_allclose(np.linalg.norm(poses[:, 3:], axis=1), 1.0, atol=1e-15)
    np.testing.assert_allclose(poses[:, 3:] * 3.0, p[:, 3:], atol=1e-12)


def _raw_bag(path, rows, frames=None):
    with bags.RawBagWriter(path) as w:
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
        for k, row in enumerate(rows):
            frame = frames[k] if frames else "world"
            w.write("/a", (k + 1) * 10_000_000, serialize_message(_pose_msg((k + 1) * 10_000_000, row, frame)))
    return path


def test_bad_rows_are_refused_with_their_index(tmp_path):
    good = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0]
    rows = [good, good, [float("nan"), 0, 0, 0, 0, 0, 1], good]
    with pytest.raises(CCDMPError, match=r"message 2 contains NaN"):
        bags.read_pose_topic(_raw_bag(tmp_path / "nan", rows), "/a")
    rows = [good, good, good, [1, 2, 3, 0, 0, 0, 0]]
    with pytest.raises(CCDMPError, match=r"message 3 has a zero quaternion"):
        bags.read_pose_topic(_raw_bag(tmp_path / "zq", rows), "/a")
    with pytest.raises(CCDMPError, match=r"message 1 has frame_id 'map'"):
        bags.read_pose_topic(_raw_bag(tmp_path / "fr", [good, good], ["world", "map"]), "/a")


def test_bad_bags_are_refused_with_the_problem_named(tmp_path):
    t, p = _trajectory(5)
    bag = tmp_path / "ok"
    bags.write_pose_bag(bag, {"/a": (t, p, "world"), "/b": (t, p, "world")})
    with pytest.raises(CCDMPError, match="does not exist"):
        bags.read_pose_topic(tmp_path / "missing", "/a")
    with pytest.raises(CCDMPError, match=r"no topic '/c'; topics: /a \(geometry_msgs/msg/PoseStamped\), /b"):
        bags.read_pose_topic(bag, "/c")
    text = tmp_path / "notes.txt"
    text.write_text("hello")
    with pytest.raises(CCDMPError, match="not a rosbag2 bag"):
        bags.read_pose_topic(text, "/a")
    (tmp_path / "empty_dir").mkdir()
    with pytest.raises(CCDMPError, match="no metadata.yaml"):
        bags.read_pose_topic(tmp_path / "empty_dir", "/a")
    garbage = tmp_path / "garbage.db3"
    garbage.write_bytes(b"\x00not sqlite at all" * 10)
    with pytest.raises(CCDMPError, match="not a readable rosbag2 bag"):
        bags.read_pose_topic(garbage, "/a")
    garbage_mcap = tmp_path / "garbage.mcap"
    garbage_mcap.write_bytes(b"nope")
    with pytest.raises(CCDMPError, match="not a readable rosbag2 bag"):
        bags.read_pose_topic(garbage_mcap, "/a")
    broken = tmp_path / "broken"
    broken.mkdir()
    (broken / "metadata.yaml").write_text("rosbag2_bagfile_information: {version: 9}\n")
    with pytest.raises(CCDMPError, match="not a readable rosbag2 bag"):
        bags.read_pose_topic(broken, "/a")
    with bags.RawBagWriter(tmp_path / "empty") as w:
        w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
    with pytest.raises(CCDMPError, match="'/a' has no messages"):
        bags.read_pose_topic(tmp_path / "empty", "/a")
    with pytest.raises(CCDMPError, match="no topic '/zz'"):
        list(bags.iter_raw_messages(bag, ["/zz"]))


def test_errors_are_one_line(tmp_path):
    for args in ((tmp_path / "x", "/a"), (__file__, "/a")):
        with pytest.raises(CCDMPError) as info:
            bags.read_pose_topic(*args)
        assert "\n" not in str(info.value)


def test_write_refuses_bad_input_before_writing(tmp_path):
    t, p = _trajectory(5)
    bags.write_pose_bag(tmp_path / "exists", {"/a": (t, p, "world")})
    with pytest.raises(CCDMPError, match="exists already"):
        bags.write_pose_bag(tmp_path / "exists", {"/a": (t, p, "world")})
    cases = [
        ({"/a": (t[::-1], p, "world")}, "not after"),
        ({"/a": (t, p[:, :6], "world")}, r"expected \(N,\) and \(N, 7\)"),
        ({"a": (t, p, "world")}, "starting with '/'"),
        ({"/a": (t - 10, p, "world")}, "finite time >= 0"),
        ({"/a": (t, np.where(np.arange(7) == 2, np.nan, p), "world")}, "pose 0 contains NaN"),
        ({"/a": (t, np.hstack([p[:, :3], np.zeros((5, 4))]), "world")}, "zero quaternion"),
        ({}, "non-empty"),
    ]
    for k, (topics, word) in enumerate(cases):
        with pytest.raises(CCDMPError, match=word):
            bags.write_pose_bag(tmp_path / f"bad{k}", topics)
        assert not (tmp_path / f"bad{k}").exists()
    with pytest.raises(CCDMPError, match="storage 'rosbag1'"):
        bags.write_pose_bag(tmp_path / "s", {"/a": (t, p, "world")}, storage="rosbag1")
    with pytest.raises(CCDMPError, match="does not exist"):
        bags.write_pose_bag(tmp_path / "no" / "such" / "dir", {"/a": (t, p, "world")})


def test_parse_source(tmp_path):
    csv = tmp_path / "demo.csv"
    csv.write_text("t,x,y,z,qx,qy,qz,qw\n")
    other = tmp_path / "demo_data"
    other.write_text("t,x,y,z,qx,qy,qz,qw\n")
    bag = tmp_path / "bag"
    t, p = _trajectory(3)
    bags.write_pose_bag(bag, {"/a": (t, p, "world")})
    assert sources.parse_source(str(csv)) == ("csv", str(csv))
    assert sources.parse_source(str(other)) == ("csv", str(other))
    assert sources.parse_source("missing.csv") == ("csv", "missing.csv")
    assert sources.parse_source(f"{bag}:/partner/pose") == ("bag", str(bag), "/partner/pose")
    assert sources.parse_source("x.mcap:/a") == ("bag", "x.mcap", "/a")
    assert sources.parse_source("dir:with:colon:/a/b_c") == ("bag", "dir:with:colon", "/a/b_c")
    for spec, word in [
        ("", "empty"),
        (str(bag), "name the topic"),
        ("b.db3", "name the topic"),
        (f"{bag}:/1abc", "not a valid ROS topic name"),
        (f"{bag}:/a//b", "not a valid ROS topic name"),
        ("something", "neither"),
        (f"{bag}:a", "neither"),
    ]:
        with pytest.raises(CCDMPError, match=word):
            sources.parse_source(spec)


def test_read_source_reads_csv_files_bag_topics_and_arrays(tmp_path):
    from ccdmp_ros.io.pose_csv import write_pose_csv

    t, p = _trajectory(20)
    write_pose_csv(str(tmp_path / "p.csv"), t, p)
    bags.write_pose_bag(tmp_path / "bag", {"/a": (t, p, "world")})
    for source in (str(tmp_path / "p.csv"), f"{tmp_path / 'bag'}:/a"):
        ts, ps = sources.read_source(source)
        np.testing.assert_allclose(ts, t, atol=1e-9)
        np.testing.assert_allclose(ps, p, atol=1e-12)
    got = sources.read_source((t, p))
    assert got[0] is t and got[1] is p  # arrays in memory are the learner's to check
    with pytest.raises(CCDMPError, match="no topic '/b'"):
        sources.read_source(f"{tmp_path / 'bag'}:/b")


def test_valid_topic_names():
    for name in ("/a", "/partner/pose", "/a_1/b2"):
        assert sources.valid_topic_name(name), name
    for name in ("a", "/", "/a/", "//a", "/1a", "/a-b", "/a//b", "/ä"):
        assert not sources.valid_topic_name(name), name


def test_bagio_does_not_import_rclpy():
    code = (
        "import sys, numpy as np, tempfile, os\n"
        "from ccdmp_ros.io import bags\n"
        "d = tempfile.mkdtemp()\n"
        "t = np.arange(3) * 0.1\n"
        "p = np.tile([0, 0, 0, 0, 0, 0, 1.0], (3, 1))\n"
        "bags.write_pose_bag(os.path.join(d, 'b'), {'/a': (t, p, 'world')})\n"
        "bags.read_pose_topic(os.path.join(d, 'b'), '/a')\n"
        "assert 'rclpy' not in sys.modules, 'rclpy was imported'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, env=dict(os.environ), timeout=60)


_KILLED_WRITER = """
import os, signal, sys
from geometry_msgs.msg import PoseStamped
from rclpy.serialization import serialize_message
from ccdmp_ros.io.bags import RawBagWriter

w = RawBagWriter(sys.argv[1])
w.add_topic("/a", "geometry_msgs/msg/PoseStamped")
w.add_topic("/b", "std_msgs/msg/String")
for k in range(int(sys.argv[2]) + int(sys.argv[3])):
    if k == int(sys.argv[2]):
        w.flush()  # the messages before this are committed; the rest never are
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.frame_id = k + 1, "world"
    msg.pose.position.x, msg.pose.orientation.w = float(k), 1.0
    w.write("/a", (k + 1) * 1_000_000_000, serialize_message(msg))
os.kill(os.getpid(), signal.SIGKILL)
"""


def test_a_writer_killed_after_a_flush_leaves_a_bag_rosbags_opens(tmp_path):
    """SIGKILL after 30 flushed and 12 unflushed messages: rosbags opens the folder, with the 30 and their metadata."""
    from rosbags.rosbag2 import Reader

    bag = tmp_path / "killed"
    done = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(bag), "30", "12"], capture_output=True,
                          text=True, timeout=60)
    assert done.returncode == -9, done.stderr
    with Reader(bag) as reader:  # refused before: "Expected metadata file ... does not exist"
        counted = {c.topic: (c.msgtype, c.msgcount) for c in reader.connections}
        stamps = [t for c, t, _raw in reader.messages() if c.topic == "/a"]
        assert (reader.start_time, reader.end_time) == (1_000_000_000, 30_000_000_001)
    assert counted == {"/a": ("geometry_msgs/msg/PoseStamped", 30), "/b": ("std_msgs/msg/String", 0)}
    assert stamps == [(k + 1) * 1_000_000_000 for k in range(30)]
    t, poses, frame = bags.read_pose_topic(bag, "/a")
    assert frame == "world" and np.array_equal(poses[:, 0], np.arange(30.0)) and t[-1] == 30.0
    info = bags.bag_info(bag)
    assert info.message_count == 30 and info.topics["/a"].count == 30 and info.storage == "sqlite3"
