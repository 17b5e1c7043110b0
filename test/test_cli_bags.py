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

"""`ccdmp learn` and `ccdmp rollout` with BAG:TOPIC sources, sqlite3 and mcap, as with CSV files."""
import json

import numpy as np
import pytest

from ccdmp_ros import cli
from ccdmp_ros.io.bags import write_pose_bag
from ccdmp_ros.io.pose_csv import read_pose_csv, write_pose_csv
from node_helpers import compose, handover_demo, HANDOVER_OFFSET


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
