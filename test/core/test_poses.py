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
One pose toolkit: a pose is refused with the same one-line reason wherever it comes from.

A quaternion of norm 5e-7 (below MIN_QUATERNION_NORM = 1e-6) used to be accepted from a CSV file
and by the CCDMP API and refused from a bag or a topic; it now meets the one rule of
``ccdmp_ros.core.poses`` through every door: a CSV file, a bag (read and write), a ROS message, a
serialized message, ``learn_ccdmp``, ``CCDMP.reset``/``step``/``rollout`` and ``ccdmp learn``.
"""
import csv

import numpy as np
import pytest

from ccdmp_ros.core import poses, quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.io.bags import RawBagWriter, read_pose_topic, write_pose_bag
from ccdmp_ros.io.pose_csv import read_pose_csv

BAD = [0.1, 0.2, 0.3, 5e-7, 0.0, 0.0, 0.0]
REASON = "has a zero quaternion (norm 5e-07, below 1e-06)"
ROW = 7  # the bad sample's index


def demo(n=101):
    """Return a leader moving and turning, a follower reaching a pose in its frame: (t, leader, follower)."""
    t = np.linspace(0.0, 2.0, n)
    s = t / t[-1]
    m = 10 * s**3 - 15 * s**4 + 6 * s**5
    leader = np.hstack([np.outer(m, [0.2, 0.1, 0.0]) + [0.6, 0.0, 1.0], quat.exp(np.outer(m, [0.0, 0.0, 0.5]))])
    local = np.hstack([np.outer(1 - m, [-0.4, 0.2, -0.1]) + [0.0, 0.0, 0.1], np.tile(quat.IDENTITY, (n, 1))])
    return t, leader, poses.compose(leader, local)


def with_bad(p, k=ROW):
    p = p.copy()
    p[k] = BAD
    return p


def refused(f):
    """Return the message of the CCDMPError ``f()`` raises, checked to be one line."""
    with pytest.raises(CCDMPError) as e:
        f()
    msg = str(e.value)
    assert "\n" not in msg, msg
    return msg


def test_the_reason():
    assert poses.MIN_QUATERNION_NORM == quat.MIN_QUATERNION_NORM == 1e-6
    assert poses.pose_problem(BAD) == REASON
    assert poses.first_pose_problem(with_bad(demo()[1])) == (ROW, REASON)


def test_refused_from_a_csv_file(tmp_path):
    t, _, follower = demo()
    path = tmp_path / "bad.csv"
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["t", "x", "y", "z", "qx", "qy", "qz", "qw"])
        w.writerows([[repr(float(tt))] + [repr(float(v)) for v in p] for tt, p in zip(t, with_bad(follower))])
    msg = refused(lambda: read_pose_csv(str(path)))
    assert msg == f"{path}: row {ROW + 2}: pose {REASON}"


def test_refused_from_a_bag_and_by_the_bag_writer(tmp_path):
    from msg_adapters import PoseStampedEncoder

    t, _, follower = demo()
    enc = PoseStampedEncoder("world")
    with RawBagWriter(tmp_path / "bag") as w:  # written raw: the pose writer refuses it (below)
        w.add_topic("/robot/pose", "geometry_msgs/msg/PoseStamped")
        for k, (tt, p) in enumerate(zip(t, with_bad(follower))):
            w.write("/robot/pose", int(1e9 + tt * 1e9), enc.encode_ns(p, int(1e9 + tt * 1e9)))
    msg = refused(lambda: read_pose_topic(tmp_path / "bag", "/robot/pose"))
    assert msg.endswith(f"topic '/robot/pose' message {ROW} {REASON}"), msg
    msg = refused(lambda: write_pose_bag(tmp_path / "bag2", {"/robot/pose": (t, with_bad(follower), "world")}))
    assert msg == f"topic '/robot/pose': pose {ROW} {REASON}"
    assert not (tmp_path / "bag2").exists()


def test_refused_from_a_message_and_a_serialized_message():
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import PoseStamped

    from msg_adapters import accept_pose_stamped, check_pose, pose_stamped_to_array, PoseStampedEncoder

    m = PoseStamped()
    m.header.frame_id = "world"
    p, q = m.pose.position, m.pose.orientation
    p.x, p.y, p.z, q.x, q.y, q.z, q.w = BAD
    _, pose = pose_stamped_to_array(m)
    assert pose.tolist() == BAD  # passed through as received, not normalised
    assert check_pose(pose) == f"pose {REASON}"
    stamp, kind, reason = accept_pose_stamped(PoseStampedEncoder("world").encode_ns(BAD, 5), np.zeros(7), b"world")
    assert (stamp, kind, reason) == (None, "zero_quaternion", f"pose {REASON}")


def test_refused_by_the_ccdmp_api():
    t, leader, follower = demo()
    msg = refused(lambda: learn_ccdmp("discrete-discrete", (t, with_bad(follower)), leader=(t, leader)))
    assert msg == f"follower: pose {ROW} {REASON}"
    msg = refused(lambda: learn_ccdmp("discrete-discrete", (t, follower), leader=(t, with_bad(leader))))
    assert msg == f"leader: pose {ROW} {REASON}"
    model, _ = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, leader))
    assert refused(lambda: model.reset(0.0, leader_pose=BAD)) == f"leader pose {REASON}"
    assert refused(lambda: model.reset(0.0, leader_pose=leader[0], follower_start=BAD)) == f"follower start {REASON}"
    model.reset(0.0, leader_pose=leader[0])
    model.step(0.1, leader[5])
    assert refused(lambda: model.step(0.2, BAD)) == f"leader pose {REASON}"
    assert refused(lambda: model.step(0.2, np.array(BAD))) == f"leader pose {REASON}"
    model.step(0.2, leader[10])  # the refused pose changed nothing
    assert refused(lambda: model.rollout(t, leader_poses=with_bad(leader))) == \
        f"rollout: leader poses: pose {ROW} {REASON}"


def test_refused_by_ccdmp_learn_with_one_line_and_status_2(tmp_path, capsys):
    from ccdmp_ros import cli

    t, leader, follower = demo()
    paths = {}
    for name, p in (("leader", leader), ("follower", with_bad(follower))):
        paths[name] = tmp_path / f"{name}.csv"
        lines = ["t,x,y,z,qx,qy,qz,qw"] + [",".join(repr(float(v)) for v in [tt, *row]) for tt, row in zip(t, p)]
        paths[name].write_text("\n".join(lines) + "\n")
    code = cli.main(["learn", "--mode", "discrete-discrete", "--leader", str(paths["leader"]),
                     "--follower", str(paths["follower"]), "-o", str(tmp_path / "m.yaml")])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1, err
    assert err[0].endswith(f"{paths['follower']}: row {ROW + 2}: pose {REASON}"), err
    assert not (tmp_path / "m.yaml").exists()


def test_a_just_usable_quaternion_is_accepted_and_normalised_everywhere(tmp_path):
    good = [0.1, 0.2, 0.3, 2e-6, 0.0, 0.0, 0.0]
    assert poses.pose_problem(good) is None
    assert poses.normalized_scalar(good) == (0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0)
    t, _, follower = demo()
    p = follower.copy()
    p[ROW] = good
    write_pose_bag(tmp_path / "b", {"/a": (t, p, "world")})
    _, read, _ = read_pose_topic(tmp_path / "b", "/a")
    np.testing.assert_allclose(read[ROW], [0.1, 0.2, 0.3, 1.0, 0.0, 0.0, 0.0])
