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

"""Pose CSV files: an exact round trip in ROS quaternion order, columns by name, refusals naming row and problem."""
import csv

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import normalize_poses
from ccdmp_ros.io.pose_csv import LEADER_COLUMNS, POSE_COLUMNS, read_pose_csv, write_pose_csv
from helpers.data import random_poses, yaw_quat

HEADER = ",".join(POSE_COLUMNS)
ROW = "1.5,-2.0,0.25,0,0,0,1"


def put(tmp_path, text, name="p.csv"):
    """Write ``text`` as a file of ``tmp_path``; return its path as a string."""
    path = tmp_path / name
    path.write_bytes(text.encode("utf-8") if isinstance(text, str) else text)
    return str(path)


def test_write_then_read_is_exact_up_to_the_readers_normalisation(tmp_path):
    p = random_poses(500, seed=4)
    # epoch stamps with irregular sub-millisecond steps: every digit counts
    t = 1.7e9 + np.cumsum(np.random.default_rng(4).uniform(1e-4, 0.5, 500))
    path = str(tmp_path / "out.csv")
    assert write_pose_csv(path, t, p) == path
    t2, p2 = read_pose_csv(path)
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(p2[:, :3], p[:, :3])
    # quaternions come back exactly as the package's one normalisation makes them (no text rounding on top)
    np.testing.assert_array_equal(p2, normalize_poses(p))
    exact = np.sqrt(np.sum(p[:, 3:] ** 2, axis=1)) == 1.0
    assert exact.sum() > 100
    np.testing.assert_array_equal(p2[exact], p[exact])


def test_the_file_has_ros_quaternion_order_and_the_leader_after_the_follower(tmp_path):
    t = np.array([0.0, 0.5, 1.0])
    fol = np.array([[0.1, 0.2, 0.3, *yaw_quat(a)] for a in (0.0, 0.4, 0.8)])
    lead = np.array([[1.0, 2.0, 3.0, *yaw_quat(-a)] for a in (0.0, 0.4, 0.8)])
    path = tmp_path / "out.csv"
    write_pose_csv(path, t, fol, leader=lead)
    raw = path.read_bytes()
    assert raw.startswith(b"t,x,y,z,qx,qy,qz,qw,leader_x,"), raw[:40]  # UTF-8, no byte order mark
    with open(path, newline="", encoding="utf-8") as f:
        rows = list(csv.DictReader(f))
    assert list(rows[0]) == list(POSE_COLUMNS + LEADER_COLUMNS)
    for row, a in zip(rows, (0.0, 0.4, 0.8)):
        assert float(row["qz"]) == np.sin(a / 2) and float(row["qw"]) == np.cos(a / 2)  # x, y, z, w
        assert float(row["leader_qz"]) == np.sin(-a / 2) and float(row["leader_qw"]) == np.cos(a / 2)
        assert float(row["qx"]) == float(row["qy"]) == 0.0
    t2, p2 = read_pose_csv(path)  # the leader columns are extra columns to the reader
    np.testing.assert_array_equal(t2, t)
    np.testing.assert_array_equal(p2, fol)


def test_columns_are_found_by_name_whatever_their_order_and_extras(tmp_path):
    plain = put(tmp_path, f"{HEADER}\n0,{ROW}\n0.1,{ROW}\n", "plain.csv")
    shuffled = put(tmp_path, "note, qw ,qz,qy,qx,z,y,x,t,leader_x\n"
                   "a,1,0,0,0,0.25,-2.0,1.5,0,9\nb,1,0,0,0,0.25,-2.0,1.5,0.1,9\n", "shuffled.csv")
    for a, b in zip(read_pose_csv(plain), read_pose_csv(shuffled)):
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(read_pose_csv(plain)[1][0], [1.5, -2.0, 0.25, 0, 0, 0, 1])


def test_blank_lines_crlf_and_quotes_read_the_same_samples_and_rows_count_file_lines(tmp_path):
    plain = read_pose_csv(put(tmp_path, f"{HEADER}\n0,{ROW}\n0.1,{ROW}\n0.2,{ROW}\n", "plain.csv"))
    variants = [f"{HEADER}\r\n0,{ROW}\r\n0.1,{ROW}\r\n0.2,{ROW}\r\n",
                f"{HEADER}\n0,{ROW}\n\n0.1,{ROW}\n   \n0.2,{ROW}\n\n",
                f'{HEADER}\n"0",{ROW}\n0.1,"1.5",-2.0,0.25,0,0,0,1\n0.2,{ROW}\n']
    for k, text in enumerate(variants):
        for a, b in zip(plain, read_pose_csv(put(tmp_path, text, f"v{k}.csv"))):
            np.testing.assert_array_equal(a, b)
    # a blank line is still a line of the file: the repeated stamp below is on row 5
    with pytest.raises(CCDMPError, match=r"row 5: t = 0\.1 is not after the previous row's 0\.1$"):
        read_pose_csv(put(tmp_path, f"{HEADER}\n0,{ROW}\n\n0.1,{ROW}\n0.1,{ROW}\n", "blank.csv"))


def test_quaternions_are_normalised_not_renamed_or_sign_flipped(tmp_path):
    t, p = read_pose_csv(put(tmp_path, f"{HEADER}\n0,0,0,0,0,0,2,0\n1,0,0,0,0,0,0,-3\n2,0,0,0,1,1,1,1\n"))
    np.testing.assert_array_equal(p[:, 3:], [[0, 0, 1, 0], [0, 0, 0, -1], [0.5, 0.5, 0.5, 0.5]])


@pytest.mark.parametrize("body, words", [
    ("", "empty file, expected a header t,x,y,z,qx,qy,qz,qw"),
    ("t,x,y,z,qx,qy,qw\n0,0,0,0,0,0,1\n", "row 1: missing column(s) qz"),
    (f"{HEADER}\n0,{ROW}\n", "needs at least 2 samples, got 1"),
    (f"{HEADER}\n", "needs at least 2 samples, got 0"),
    (f"{HEADER}\n0,{ROW}\n0.1,1,2,3\n", "row 3: expected at least 8 columns, got 4"),
    (f"{HEADER}\n0,{ROW}\n0.1,1,abc,3,0,0,0,1\n", "row 3: not a number"),
    (f"{HEADER}\n0,{ROW}\ninf,{ROW}\n", "row 3: t is inf, not a finite number"),
    (f"{HEADER}\n0,{ROW}\n-0.1,{ROW}\n", "row 3: t = -0.1 is not after the previous row's 0.0"),
    (f"{HEADER}\n0,{ROW}\n0.1,2e7,0,0,0,0,0,1\n", "row 3: pose has a position beyond 1e+07 m of the origin (x = 2e+07"),
    # the first bad row is named, whichever its problem
    (f"{HEADER}\n0,{ROW}\n0.1,nan,0,0,0,0,0,1\n0.05,{ROW}\n", "row 3: pose contains NaN (in x)"),
    (f"{HEADER}\n0,{ROW}\n0.1,{ROW}\n0.05,nan,0,0,0,0,0,1\n", "row 4: t = 0.05 is not after the previous row's 0.1"),
])
def test_refusals_are_one_line_naming_the_file_the_row_and_the_problem(tmp_path, body, words):
    path = put(tmp_path, body)
    with pytest.raises(CCDMPError) as exc:
        read_pose_csv(path)
    msg = str(exc.value)
    assert msg.startswith(f"{path}: ") and words in msg and "\n" not in msg, msg


@pytest.mark.parametrize("data, words", [
    (f"{HEADER}\n0,{ROW}\n".encode("utf-32"), "the file is UTF-32 (it starts with a UTF-32 byte order mark)"),
    (b"\x00\x00\xfe\xff" + f"{HEADER}\n".encode("utf-32-be"), "the file is UTF-32"),
    # after a UTF-8 byte order mark the offset still counts from the file's first byte
    (b"\xef\xbb\xbf" + f"{HEADER}\n0,{ROW}\n".encode() + b"\xe9",
     f"line 3: byte {3 + len(HEADER) + 1 + 2 + len(ROW) + 1} (0xe9) is not UTF-8"),
])
def test_utf32_and_bad_bytes_after_a_byte_order_mark_are_named(tmp_path, data, words):
    path = put(tmp_path, data)
    with pytest.raises(CCDMPError) as exc:
        read_pose_csv(path)
    assert words in str(exc.value) and "save" in str(exc.value) and "UTF-8" in str(exc.value), str(exc.value)
