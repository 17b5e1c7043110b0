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

"""`ccdmp learn` and `ccdmp rollout` with BAG:TOPIC sources, sqlite3 and mcap, as with CSV files; `ccdmp bag info`."""
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ccdmp_ros import cli
from ccdmp_ros.io.bags import iter_raw_messages, RawBagWriter, write_pose_bag
from ccdmp_ros.io.pose_csv import read_pose_csv, write_pose_csv
from helpers.data import compose, handover_demo, HANDOVER_OFFSET

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
CCDMP = os.path.join(os.path.dirname(sys.executable), "ccdmp")


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_learn_and_rollout_from_bag_topics(tmp_path, storage, capsys):
    t, leader, follower = handover_demo()
    t = t + 1.797e9  # live stamps: seconds since 1970
    bag = tmp_path / f"demo_{storage}"
    write_pose_bag(str(bag), {"/partner/pose": (t, leader, "world"), "/robot/pose": (t, follower, "world")},
                   storage=storage)
    write_pose_csv(str(tmp_path / "leader.csv"), t, leader)
    write_pose_csv(str(tmp_path / "follower.csv"), t, follower)

    assert cli.main(["learn", "--mode", "discrete-discrete", "--leader", f"{bag}:/partner/pose",
                     "--follower", f"{bag}:/robot/pose", "-o", str(tmp_path / "bag.yaml")]) == 0
    from_bag = json.loads(capsys.readouterr().out)
    assert cli.main(["learn", "--mode", "discrete-discrete", "--leader", str(tmp_path / "leader.csv"),
                     "--follower", str(tmp_path / "follower.csv"), "-o", str(tmp_path / "csv.yaml")]) == 0
    from_csv = json.loads(capsys.readouterr().out)
    assert from_bag["samples"] == from_csv["samples"] == t.size
    assert from_bag["rmse_m"] < 1e-3
    assert abs(from_bag["rmse_m"] - from_csv["rmse_m"]) < 1e-6

    # a new partner motion from the bag's partner topic, turned and moved: the follower docks
    moved = leader.copy()
    moved[:, 0] += 0.2
    bag2 = tmp_path / f"new_{storage}"
    write_pose_bag(str(bag2), {"/partner/pose": (t, moved, "world")}, storage=storage)
    out = tmp_path / "out.csv"
    assert cli.main(["rollout", str(tmp_path / "bag.yaml"), "-o", str(out), "--leader", f"{bag2}:/partner/pose",
                     "--duration", "3.0"]) == 0
    capsys.readouterr()
    tr, poses = read_pose_csv(str(out))
    assert tr[0] == pytest.approx(t[0])
    expected = compose(moved[-1], HANDOVER_OFFSET)
    assert np.linalg.norm(poses[-1, :3] - expected[:3]) < 2e-3


def test_bag_source_problems_exit_2_with_one_line(tmp_path, capsys):
    t, leader, follower = handover_demo()
    bag = tmp_path / "demo"
    write_pose_bag(str(bag), {"/partner/pose": (t, leader, "world")})
    for source, words in ((f"{bag}:/robot/pose", "/robot/pose"), (f"{tmp_path}/nothing:/robot/pose", "nothing")):
        code = cli.main(["learn", "--mode", "discrete-discrete", "--leader", f"{bag}:/partner/pose",
                         "--follower", source, "-o", str(tmp_path / "m.yaml")])
        err = capsys.readouterr().err.strip()
        assert code == 2 and "\n" not in err and words in err, err
    assert not (tmp_path / "m.yaml").exists()


# --------------------------------------------------------------------------- ccdmp bag info

def _ccdmp_without_rclpy(*args):
    """Run ``ccdmp`` in a subprocess where rclpy cannot be imported (``bag info`` needs only rosbags)."""
    code = ("import sys; sys.modules['rclpy'] = None; from ccdmp_ros.cli import main; "
            "sys.exit(main(sys.argv[1:]))")
    return subprocess.run([sys.executable, "-c", code, *[str(a) for a in args]], capture_output=True, text=True,
                          timeout=60, cwd=REPO)


def _info_fields(text):
    """Parse ``ccdmp bag info``'s output: the labelled values and ``{topic: (type, count)}``."""
    fields, topics = {}, {}
    for line in text.splitlines():
        if "Topic:" in line:
            parts = dict(p.strip().split(": ", 1) for p in line.split("Topic information:")[-1].split("|"))
            topics[parts["Topic"]] = (parts["Type"], int(parts["Count"]))
        elif ":" in line:
            label, value = line.split(":", 1)
            fields[label.strip()] = value.strip()
    return fields, topics


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_bag_info_reports_storage_duration_and_counts(tmp_path, storage):
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String

    t, leader, follower = handover_demo(duration=1.5)
    t = t + 1.797e9
    bag = tmp_path / f"info_{storage}"
    write_pose_bag(str(bag), {"/partner/pose": (t, leader, "world"), "/robot/pose": (t[:50], follower[:50], "world")},
                   storage=storage)
    mixed = tmp_path / f"mixed_{storage}"
    with RawBagWriter(mixed, storage=storage) as w:
        w.add_topic("/partner/pose", "geometry_msgs/msg/PoseStamped")
        w.add_topic("/note", "std_msgs/msg/String")
        for _, _, ts, raw in iter_raw_messages(bag, ["/partner/pose"]):
            w.write("/partner/pose", ts, raw)
        for k in range(7):
            w.write("/note", int(t[0] * 1e9) + k * 100_000_000 + 5, serialize_message(String(data=f"n{k}")))

    r = _ccdmp_without_rclpy("bag", "info", bag)
    assert r.returncode == 0, r.stderr
    fields, topics = _info_fields(r.stdout)
    assert fields["Storage id"] == storage
    assert topics == {"/partner/pose": ("geometry_msgs/msg/PoseStamped", t.size),
                      "/robot/pose": ("geometry_msgs/msg/PoseStamped", 50)}
    assert int(fields["Messages"]) == t.size + 50
    assert float(fields["Duration"].rstrip("s")) == pytest.approx(t[-1] - t[0], abs=1e-6)
    assert float(fields["Start"].split("(")[-1].rstrip(")")) == pytest.approx(t[0], abs=1e-6)
    assert float(fields["End"].split("(")[-1].rstrip(")")) == pytest.approx(t[-1], abs=1e-6)
    size = sum(p.stat().st_size for p in bag.iterdir() if p.name != "metadata.yaml")
    assert fields["Bag size"].split()[1] in ("B", "KiB", "MiB") and size > 0

    # the real command, on the mixed bag and on its storage file given directly
    storage_file = next(p for p in mixed.iterdir() if p.suffix in (".db3", ".mcap"))
    for path in (mixed, storage_file):
        r = subprocess.run([CCDMP, "bag", "info", str(path)], capture_output=True, text=True, timeout=60, cwd=REPO)
        assert r.returncode == 0, r.stderr
        fields, topics = _info_fields(r.stdout)
        assert topics == {"/partner/pose": ("geometry_msgs/msg/PoseStamped", t.size),
                          "/note": ("std_msgs/msg/String", 7)}
        assert int(fields["Messages"]) == t.size + 7 and fields["Storage id"] == storage


def test_bag_info_of_a_missing_or_broken_bag_is_one_line(tmp_path):
    (tmp_path / "notabag").mkdir()
    (tmp_path / "junk.db3").write_bytes(b"this is not sqlite")
    for path in (tmp_path / "missing", tmp_path / "notabag", tmp_path / "junk.db3"):
        r = _ccdmp_without_rclpy("bag", "info", path)
        lines = r.stderr.strip().splitlines()
        assert r.returncode == 2 and len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
        assert lines[0].startswith("ccdmp bag: error: ") and path.name in lines[0], lines
    r = _ccdmp_without_rclpy("bag")
    assert r.returncode == 2 and "info" in r.stderr
