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

"""`ccdmp convert`: the KTH OptiTrack export into the package's pose CSV and a bag, and its refusals."""

import json
import math

import numpy as np

from ccdmp_ros.data import kth_handover_path
from ccdmp_ros.io.bags import read_pose_topic, write_pose_bag
from ccdmp_ros.io.pose_csv import read_pose_csv
from ccdmp_ros.io.recordings import ImportOptions, read_recording
from helpers.cli import ccdmp, ccdmp_in_process, content, refused

KTH_ARGS = ("--columns", "-,x,y,z,q0,q1,q2,q3", "--rate", "120")
TAKER = str(kth_handover_path("taker_RHand_pose_saved.csv"))


def converted(r):
    assert r.returncode == 0 and r.stderr == "", (r.returncode, r.stderr)
    lines = r.stdout.strip().splitlines()
    assert len(lines) == 1
    return json.loads(lines[0])


def test_kth_to_pose_csv_is_the_cleaned_recording_at_120_hz(tmp_path):
    out = tmp_path / "taker.csv"
    res = converted(ccdmp_in_process("convert", TAKER, "-o", out, *KTH_ARGS))
    assert res["output"] == str(out) and res["rows"] == res["samples"] == 801
    assert res["repeated"] == 76 and res["gaps_filled"] == 76 and res["jumps_dropped"] == 0
    assert res["position_only"] is False and res["cleaned"] is True
    assert math.isclose(res["duration_s"], 800 / 120)
    t, poses = read_pose_csv(out)  # what `ccdmp learn --follower taker.csv` reads
    want = read_recording(TAKER, ImportOptions(columns=KTH_ARGS[1], rate_hz=120, clean=True))
    assert np.allclose(t, np.arange(801) / 120, atol=1e-15) and np.allclose(poses, want.poses, atol=1e-15)


def test_kth_to_bag_has_801_pose_stamped_messages_on_the_120_hz_grid(tmp_path):
    bag = tmp_path / "bag"
    res = converted(ccdmp_in_process("convert", TAKER, "-o", f"{bag}:/taker/hand", *KTH_ARGS, "--frame", "mocap"))
    assert res["topic"] == "/taker/hand" and res["frame_id"] == "mocap" and res["output"] == str(bag)
    t, poses, frame = read_pose_topic(bag, "/taker/hand")
    assert frame == "mocap" and t.size == 801
    assert np.max(np.abs(t - np.arange(801) / 120)) < 1e-9  # stamps to the nanosecond
    assert np.max(np.abs(np.diff(t) - 1 / 120)) < 2e-9
    # a bag in, a bag out: its frame kept, and nothing left to clean
    res = converted(ccdmp_in_process("convert", f"{bag}:/taker/hand", "-o", f"{tmp_path / 'again'}:/h", "--clean"))
    assert res["frame_id"] == "mocap" and res["repeated"] == res["gaps_filled"] == res["jumps_dropped"] == 0
    assert np.allclose(read_pose_topic(tmp_path / "again", "/h")[1], poses, atol=1e-15)


def test_a_bag_named_without_a_topic_gets_the_input_bags_or_pose(tmp_path):
    res = converted(ccdmp_in_process("convert", TAKER, "-o", tmp_path / "b1", *KTH_ARGS))
    assert res["topic"] == "/pose" and read_pose_topic(tmp_path / "b1", "/pose")[0].size == 801
    res = converted(ccdmp_in_process("convert", f"{tmp_path / 'b1'}:/pose", "-o", tmp_path / "b2", "--topic", "/hand"))
    assert res["topic"] == "/hand" and res["frame_id"] == "world"
    res = converted(ccdmp_in_process("convert", f"{tmp_path / 'b2'}:/hand", "-o", tmp_path / "b3"))
    assert res["topic"] == "/hand"  # the input bag's
    refused(ccdmp_in_process("convert", TAKER, "-o", tmp_path / "t.csv", "--topic", "/x", *KTH_ARGS), "convert",
            "--topic")
    assert not (tmp_path / "t.csv").exists()


def test_a_position_only_recording_in_millimetres(tmp_path):
    """Body-tracking keypoints: positions only, in mm, with a time column named by the exporter."""
    raw = np.loadtxt(TAKER, delimiter=",", skiprows=1)
    src = tmp_path / "keypoint.csv"
    rows = ["Frame,Time (s),X,Y,Z"] + [f"{k},{k / 120!r}," + ",".join(repr(float(v) * 1e3) for v in p)
                                       for k, p in enumerate(raw[:, :3])]
    src.write_text("\n".join(rows) + "\n")
    out = tmp_path / "hand.csv"
    res = converted(ccdmp_in_process("convert", src, "-o", out, "--columns", "Time (s),X,Y,Z,-,-,-,-",
                                     "--units", "mm"))
    assert res["position_only"] is True and res["repeated"] == 76
    t, poses = read_pose_csv(out)
    assert np.array_equal(poses[:, 3:], np.tile([0.0, 0.0, 0.0, 1.0], (801, 1)))
    fresh = np.r_[True, ~np.all(raw[1:] == raw[:-1], axis=1)]
    assert np.allclose(poses[fresh, :3], raw[fresh, :3], atol=1e-12, rtol=0)


def test_refusals_are_one_line_and_write_nothing(tmp_path):
    out = tmp_path / "o.csv"
    # without import options it is read as a pose CSV, which it is not
    refused(ccdmp_in_process("convert", TAKER, "-o", out), "convert", TAKER, "row 1", "missing column(s) t")
    refused(ccdmp_in_process("convert", TAKER, "-o", out, "--columns", "-,x,y,z,q0,q1,q2,q3"), "convert",
            "--rate")
    refused(ccdmp_in_process("convert", TAKER, "-o", out, "--columns", "-,x,y,z,q0,q1,-,-", "--rate", "120"),
            "convert", "--columns", "all four")
    refused(ccdmp_in_process("convert", TAKER, "-o", tmp_path / "o.txt", *KTH_ARGS), "convert", "-o", "*.csv")
    refused(ccdmp_in_process("convert", TAKER, "-o", f"{tmp_path / 'b'}:/9bad", *KTH_ARGS), "convert", "topic")
    refused(ccdmp_in_process("convert", TAKER, "-o", tmp_path / "no" / "o.csv", *KTH_ARGS), "convert",
            "does not exist")
    refused(ccdmp_in_process("convert", TAKER, "-o", out, *KTH_ARGS, "--rate", "nan"), "convert", "--rate")
    assert not out.exists()
    # the input is never the output
    src = tmp_path / "src.csv"
    src.write_bytes(kth_handover_path("baton_pose_saved.csv").read_bytes())
    before = content(src)
    refused(ccdmp_in_process("convert", src, "-o", src, *KTH_ARGS), "convert", "recording input", "destroy")
    assert content(src) == before
    # an existing bag is not written over
    write_pose_bag(tmp_path / "old", {"/p": (np.arange(3.0), np.tile([0, 0, 1, 0, 0, 0, 1.0], (3, 1)), "w")})
    before = content(tmp_path / "old")
    refused(ccdmp_in_process("convert", TAKER, "-o", f"{tmp_path / 'old'}:/p", *KTH_ARGS), "convert", "exists")
    assert content(tmp_path / "old") == before


def test_a_dropout_longer_than_max_gap_names_the_rows_and_the_option(tmp_path):
    lines = kth_handover_path("baton_pose_saved.csv").read_text().splitlines()
    for r in range(310, 325):  # 15 frames lost: rows 311-325 of the file (no re-sent frame next to them)
        lines[r] = "nan,nan,nan,nan,nan,nan,nan"
    src = tmp_path / "occluded.csv"
    src.write_text("\n".join(lines) + "\n")
    line = refused(ccdmp_in_process("convert", src, "-o", tmp_path / "o.csv", *KTH_ARGS), "convert",
                   str(src), "rows 311-325", "--max-gap 0.1")
    assert "0.133 s" in line
    res = converted(ccdmp_in_process("convert", src, "-o", tmp_path / "o.csv", *KTH_ARGS, "--max-gap", "0.15"))
    assert res["dropouts"] == 15 and math.isclose(res["longest_gap_s"], 16 / 120, rel_tol=1e-6)


def test_help_and_the_real_console_script(tmp_path):
    r = ccdmp_in_process("convert", "--help")
    assert r.returncode == 0
    for flag in ("--columns", "--rate", "--units", "--max-gap", "--max-speed", "--max-turn-rate", "--clean",
                 "--frame", "BAG:TOPIC"):
        assert flag in r.stdout, flag
    assert "convert" in ccdmp_in_process("--help").stdout
    r = ccdmp("convert", TAKER, "-o", tmp_path / "t.csv", *KTH_ARGS)  # what a user's shell runs
    assert converted(r)["samples"] == 801
