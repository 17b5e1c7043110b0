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
Motion-capture recordings: the real KTH handover export, and synthetic ones with known faults.

The KTH files (``ccdmp_ros/data/kth_handover``) are what an OptiTrack user has: no time column, the
scalar part last under another name, re-sent frames. The synthetic recordings are a hand's reach
(minimum jerk, 0.5 m in 1 s, peak 0.94 m/s, turning 60 degrees) sampled at 120 Hz into which the
faults of a tracker are put at known rows, so that what the cleaning returns can be compared with
the motion that was recorded.
"""
import math

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import angle_between
from ccdmp_ros.data import KTH_HANDOVER_FILES, kth_handover_path
from ccdmp_ros.io.bags import write_pose_bag
from ccdmp_ros.io.pose_csv import read_pose_csv
from ccdmp_ros.io.recordings import clean_samples, ImportOptions, read_recording, REPORT_KEYS
from ccdmp_ros.io.sources import read_source, read_source_report
from helpers.cli import one_line_error

KTH = ImportOptions(columns="-,x,y,z,q0,q1,q2,q3", rate_hz=120, clean=True)
RATE = 120.0
#: How close a filled sample of the synthetic reach is to the motion: positions (m) of a gap of up to
#: 0.1 s in a reach of peak acceleration 11.5 m/s^2, filled by a local cubic; orientations (degrees)
#: by slerp, linear in the angle: at most a T^2 / 8 = 0.43 degrees for the reach's 346 deg/s^2 over
#: T = 0.1 s.
FILL_TOL_M = 1e-3
FILL_TOL_DEG = 0.45


def reach(n=121, rate=RATE):
    """Return a hand's reach: ``t`` (n,), poses (n, 7), minimum jerk over 0.5 m and 60 degrees in (n - 1) / rate s."""
    t = np.arange(n) / rate
    s = t / t[-1]
    mj = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    p = np.array([0.2, -0.1, 0.9]) + np.outer(mj, [0.4, 0.3, 0.0])
    q = quat.exp(np.outer(mj, [0.0, 0.0, math.radians(60.0)]))
    return t, np.hstack([p, q])


def write_table(path, header, rows, fmt=repr):
    """Write a CSV with ``header`` and ``rows`` (lists of cells; a float is written with ``fmt``); return the path."""
    lines = [",".join(header)]
    for row in rows:
        lines.append(",".join(c if isinstance(c, str) else fmt(float(c)) for c in row))
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return str(path)


def optitrack(path, poses, units=1.0):
    """Write ``poses`` as the KTH export writes them: ``x,y,z,q0,q1,q2,q3`` (q3 = w), no time column."""
    rows = [[*(p[:3] * units), *p[3:]] for p in poses]
    return write_table(path, ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)


def kth_raw(name):
    return np.loadtxt(kth_handover_path(name), delimiter=",", skiprows=1)


def errors(got, want):
    """Largest position error (m) and orientation error (degrees) between pose arrays."""
    return (float(np.max(np.linalg.norm(got[:, :3] - want[:, :3], axis=1))),
            float(np.max(np.degrees(angle_between(got[:, 3:], want[:, 3:])))))


# --------------------------------------------------------------------------- the KTH export


@pytest.mark.parametrize("name", KTH_HANDOVER_FILES)
def test_kth_recordings_read_as_801_samples_at_120_hz_in_the_room(name):
    rec = read_recording(kth_handover_path(name), KTH)
    raw = kth_raw(name)
    assert raw.shape == (801, 7)
    assert rec.t.size == 801 and np.array_equal(rec.t, np.arange(801) / RATE)
    # the repeated frames: a plain count of rows identical to the row before
    assert rec.report["repeated"] == int(np.all(raw[1:] == raw[:-1], axis=1).sum()) == 76
    assert rec.report["gaps_filled"] == 76  # each repeat alone: one missing sample
    assert rec.report["longest_gap_s"] == pytest.approx(2 / RATE)
    assert rec.report["dropouts"] == rec.report["jumps_dropped"] == rec.report["trimmed"] == 0
    assert rec.report["rows"] == rec.report["samples"] == 801 and rec.report["position_only"] is False
    p = rec.poses[:, :3]
    assert np.all(np.abs(p[:, :2]) < 5.0) and np.all((p[:, 2] > 0.0) & (p[:, 2] < 2.5))  # inside the room
    assert np.allclose(quat.norm(rec.poses[:, 3:]), 1.0, atol=1e-12)
    assert np.all(np.sum(rec.poses[1:, 3:] * rec.poses[:-1, 3:], axis=1) > 0)  # continuous
    # every frame that was not re-sent is returned as measured (q3 is w)
    fresh = np.r_[True, ~np.all(raw[1:] == raw[:-1], axis=1)]
    assert np.array_equal(p[fresh], raw[fresh, :3])
    assert np.allclose(np.abs(np.sum(rec.poses[fresh, 3:] * raw[fresh, 3:] / quat.norm(raw[fresh, 3:])[:, None],
                                     axis=1)), 1.0, atol=1e-12)


def test_kth_repeated_frames_are_late_frames_and_filled_ones_fit_the_motion():
    """
    A re-sent frame is a missing sample, not a body at rest: the step after it is twice a step.

    Raw, the step after a repeat is 1.9 times the step before it (the body moved over two frame
    intervals); filled, the two steps around the filled sample are each one step (ratio 1).
    """
    for name in ("taker_RHand_pose_saved.csv", "baton_pose_saved.csv"):
        raw = kth_raw(name)[:, :3]
        rep = np.flatnonzero(np.all(raw[1:] == raw[:-1], axis=1)) + 1
        rep = rep[(rep > 2) & (rep < 797)]
        step = np.linalg.norm(np.diff(raw, axis=0), axis=1)
        moving = step[rep - 2] > 1e-4
        assert 1.7 < np.median(step[rep][moving] / step[rep - 2][moving]) < 2.2, name
        filled = read_recording(kth_handover_path(name), KTH).poses[:, :3]
        fstep = np.linalg.norm(np.diff(filled, axis=0), axis=1)
        for ratio in (fstep[rep - 1] / fstep[rep - 2], fstep[rep] / fstep[rep - 2]):
            assert 0.85 < np.median(ratio[moving]) < 1.15, name


def test_kth_speed_peaks_are_a_humans():
    """The taker's hand peaks at 1.34 m/s, the baton at 0.73 m/s: between 0.5 and 5 m/s, as a hand in a handover."""
    peaks = {}
    for name in ("taker_RHand_pose_saved.csv", "baton_pose_saved.csv", "giver_RHand_pose_saved.csv"):
        rec = read_recording(kth_handover_path(name), KTH)
        peaks[name] = float(np.max(np.linalg.norm(np.gradient(rec.poses[:, :3], rec.t, axis=0), axis=1)))
    assert all(0.5 < v < 5.0 for v in peaks.values()), peaks
    assert peaks["taker_RHand_pose_saved.csv"] == pytest.approx(1.34, abs=0.02)
    assert peaks["baton_pose_saved.csv"] == pytest.approx(0.73, abs=0.02)


def test_kth_without_cleaning_every_row_is_a_sample_and_position_only_has_identity():
    path = kth_handover_path("taker_RHand_pose_saved.csv")
    raw = kth_raw("taker_RHand_pose_saved.csv")
    strict = read_recording(path, ImportOptions(columns="-,x,y,z,q0,q1,q2,q3", rate_hz=RATE))
    assert np.array_equal(strict.poses[:, :3], raw[:, :3]) and strict.t.size == 801
    assert strict.report["cleaned"] is False and strict.report["repeated"] is None
    only = read_recording(path, ImportOptions(columns="-,x,y,z,-,-,-,-", rate_hz=RATE, clean=True))
    cleaned = read_recording(path, KTH)
    assert only.report["position_only"] is True and only.report["repeated"] == 76
    assert np.array_equal(only.poses[:, 3:], np.tile([0.0, 0.0, 0.0, 1.0], (801, 1)))
    assert np.array_equal(only.poses[:, :3], cleaned.poses[:, :3])


def test_kth_in_millimetres_reads_the_same_metres(tmp_path):
    raw = kth_raw("baton_pose_saved.csv")
    path = optitrack(tmp_path / "mm.csv", raw, units=1000.0)
    mm = read_recording(path, ImportOptions(columns="-,x,y,z,q0,q1,q2,q3", rate_hz=RATE, units="mm", clean=True))
    m = read_recording(kth_handover_path("baton_pose_saved.csv"), KTH)
    assert np.allclose(mm.poses, m.poses, atol=1e-12, rtol=0) and mm.report == m.report


# --------------------------------------------------------------------------- synthetic faults


def test_dropouts_nan_zero_and_empty_rows_are_filled_within_a_millimetre(tmp_path):
    t, poses = reach()
    rows = [[*p[:3], *p[3:]] for p in poses]
    for r in (30, 31, 32):  # NaN: an occluded rigid body
        rows[r] = [math.nan] * 7
    for r in range(60, 65):  # all zero: what Vicon writes
        rows[r] = [0.0] * 7
    rows[90] = ["", "", "", "", "", "", ""]  # empty cells: what Motive writes
    rows[100][:3] = [0.0, 0.0, 0.0]  # the position alone lost
    path = write_table(tmp_path / "drop.csv", ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)
    rec = read_recording(path, KTH)
    assert rec.report["dropouts"] == 10 and rec.report["gaps_filled"] == 4
    assert rec.report["longest_gap_s"] == pytest.approx(6 / RATE)  # five rows missing: six intervals
    assert rec.report["repeated"] == rec.report["jumps_dropped"] == rec.report["trimmed"] == 0
    dp, dq = errors(rec.poses, poses)
    assert dp < FILL_TOL_M and dq < FILL_TOL_DEG, (dp, dq)


def test_a_gap_longer_than_max_gap_is_refused_naming_its_rows_and_the_option(tmp_path):
    t, poses = reach()
    rows = [[*p] for p in poses]
    for r in range(40, 53):  # 13 rows: 14 intervals, 0.117 s without a sample
        rows[r] = [math.nan] * 7
    path = write_table(tmp_path / "long.csv", ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)
    with pytest.raises(CCDMPError) as e:
        read_recording(path, KTH)
    one_line_error(e.value, path, "rows 42-54", "0.117 s", "--max-gap 0.1", "--max-gap 0.12")
    rec = read_recording(path, ImportOptions(columns=KTH.columns, rate_hz=RATE, clean=True, max_gap_s=0.12))
    assert rec.report["longest_gap_s"] == pytest.approx(14 / RATE)
    assert errors(rec.poses, poses)[0] < 2e-3  # 0.117 s of the fastest part of the reach


def test_a_single_outlier_out_and_back_is_dropped_and_filled(tmp_path):
    t, poses = reach()
    bad = poses.copy()
    bad[50, :3] += [0.0, 0.5, 0.0]  # a ghost marker: 0.5 m off for one frame (60 m/s)
    bad[80, 3:] = quat.multiply(bad[80, 3:], [1.0, 0.0, 0.0, 0.0])  # a rigid body fitted upside down
    rec = clean_samples(t, bad, KTH)
    assert rec.report["jumps_dropped"] == 2 and rec.report["gaps_filled"] == 2
    dp, dq = errors(rec.poses, poses)
    assert dp < FILL_TOL_M and dq < FILL_TOL_DEG, (dp, dq)


def test_an_outlier_burst_of_four_frames_is_dropped(tmp_path):
    t, poses = reach()
    bad = poses.copy()
    bad[70:74, :3] += [0.3, 0.0, -0.2]  # a marker swap for 33 ms
    rec = clean_samples(t, bad, KTH)
    assert rec.report["jumps_dropped"] == 4 and rec.report["longest_gap_s"] == pytest.approx(5 / RATE)
    assert errors(rec.poses, poses)[0] < FILL_TOL_M


def test_a_step_that_stays_is_refused_naming_the_row_and_the_bound(tmp_path):
    """A body does not move 0.3 m in one frame and stay there: a relabelled body, which this cannot decide."""
    t, poses = reach()
    bad = poses.copy()
    bad[60:, :3] += [0.3, 0.0, 0.0]
    path = optitrack(tmp_path / "step.csv", bad)
    with pytest.raises(CCDMPError) as e:
        read_recording(path, KTH)
    one_line_error(e.value, path, "row 62", "jumps 0.3", "--max-speed 10", "does not come back")
    turned = poses.copy()
    turned[60:, 3:] = quat.multiply(turned[60:, 3:], quat.exp([math.radians(90.0), 0.0, 0.0]))
    with pytest.raises(CCDMPError) as e:
        clean_samples(t, turned, KTH)
    one_line_error(e.value, "sample 60", "90 degrees", "--max-turn-rate 7200")
    # a bound that takes the step for the body's accepts it as it is
    loose = ImportOptions(columns=KTH.columns, rate_hz=RATE, clean=True, max_speed_m_s=100.0)
    assert read_recording(path, loose).report["jumps_dropped"] == 0


def test_a_jump_next_to_an_end_is_cut_off():
    t, poses = reach()
    bad = poses.copy()
    bad[:2, :3] += [0.0, 0.0, 0.4]  # the first two frames off, the recording starts there
    bad[-3:, :3] -= [0.4, 0.0, 0.0]  # the last three
    rec = clean_samples(t, bad, KTH)
    assert rec.report["jumps_dropped"] == 5 and rec.report["trimmed"] == 5 and rec.report["samples"] == 116
    assert np.array_equal(rec.t, t[2:-3]) and np.allclose(rec.poses, poses[2:-3], atol=1e-15, rtol=0)


def test_quaternion_sign_flips_are_not_jumps():
    t, poses = reach()
    flipped = poses.copy()
    flipped[1::2, 3:] *= -1.0  # q and -q: the same rotation, as mocap writes it
    rec = clean_samples(t, flipped, KTH)
    assert rec.report["jumps_dropped"] == 0 and rec.report["repeated"] == 0
    assert np.allclose(rec.poses, poses, atol=1e-15, rtol=0)  # continuous, in the first sample's hemisphere


def test_a_fast_real_motion_is_not_a_jump():
    """A reach at 3 m/s peak (a fast human one) turning 180 degrees in 0.5 s stays as recorded."""
    t, poses = reach(n=61)
    fast = poses.copy()
    fast[:, :3] = poses[0, :3] + (poses[:, :3] - poses[0, :3]) * 1.6  # 0.8 m in 0.5 s: 1.875 * 0.8 / 0.5 m/s
    s = t / t[-1]
    fast[:, 3:] = quat.exp(np.outer(s ** 2 * (3 - 2 * s), [0.0, 0.0, math.pi]))
    peak = np.max(np.linalg.norm(np.diff(fast[:, :3], axis=0), axis=1)) * RATE
    assert 2.5 < peak < 3.5
    rec = clean_samples(t, fast, KTH)
    assert rec.report["jumps_dropped"] == 0 and np.allclose(rec.poses, fast, atol=1e-12)


def test_a_noiseless_pause_cannot_be_told_from_a_stalled_tracker():
    """
    A reach that pauses 0.33 s half way, sent noiselessly (a simulator's stream): its rows repeat exactly.

    Cleaning takes them for a stalled tracker (no real measurement repeats to the last bit), so the
    default refuses the 0.33 s gap, and a gap bound that accepts it spreads the one step after the
    pause over it, never beyond the samples either side (PCHIP): off by at most that step (6.2 mm).
    Cleaning is therefore for recordings, not the default.
    """
    _, poses = reach()
    still = np.vstack([poses[:41], np.repeat(poses[40:41], 39, axis=0), poses[41:]])
    t = np.arange(len(still)) / RATE
    with pytest.raises(CCDMPError) as e:
        clean_samples(t, still, KTH)
    one_line_error(e.value, "samples 41-79", "0.333 s", "--max-gap 0.34")
    rec = clean_samples(t, still, ImportOptions(clean=True, max_gap_s=0.34))
    assert rec.report["repeated"] == 39 and rec.report["longest_gap_s"] == pytest.approx(40 / RATE)
    lo, hi = np.minimum(poses[40, :3], poses[41, :3]), np.maximum(poses[40, :3], poses[41, :3])
    assert np.all((rec.poses[40:81, :3] >= lo - 1e-15) & (rec.poses[40:81, :3] <= hi + 1e-15))
    step = np.linalg.norm(poses[41, :3] - poses[40, :3])
    assert errors(rec.poses, still)[0] <= step and step < 7e-3


def test_a_hole_in_a_time_column_counts_as_a_gap(tmp_path):
    t, poses = reach()
    keep = np.r_[0:50, 65:121]  # 15 rows never written: 0.133 s between rows 51 and 52 of the file
    path = write_table(tmp_path / "hole.csv", ["t", "x", "y", "z", "qx", "qy", "qz", "qw"],
                       [[tt, *p] for tt, p in zip(t[keep], poses[keep])])
    with pytest.raises(CCDMPError) as e:
        read_recording(path, ImportOptions(clean=True))
    one_line_error(e.value, "between row 51 and row 52", "0.133 s", "--max-gap")
    rec = read_recording(path, ImportOptions(clean=True, max_gap_s=0.15))
    assert rec.report["gaps_filled"] == 0 and rec.report["longest_gap_s"] == pytest.approx(16 / RATE)


def test_a_bag_topic_is_cleaned_but_keeps_its_times(tmp_path):
    t, poses = reach()
    bad = poses.copy()
    bad[20] = bad[19]  # a re-sent frame
    bad[50, :3] += [0.5, 0.0, 0.0]  # an outlier
    bag = tmp_path / "bag"
    write_pose_bag(bag, {"/hand": (t + 1.0, bad, "mocap")})
    t0, p0 = read_source(f"{bag}:/hand")  # without options: as it always was
    assert np.array_equal(p0[:, :3], bad[:, :3])
    rec = read_source_report(f"{bag}:/hand", ImportOptions(columns="-,a,b,c,-,-,-,-", rate_hz=5.0, clean=True))
    assert rec.report["repeated"] == 1 and rec.report["jumps_dropped"] == 1 and rec.report["frame_id"] == "mocap"
    assert rec.report["position_only"] is False  # a bag's columns are PoseStamped's, whatever --columns says
    assert np.allclose(rec.t, t + 1.0, atol=1e-9) and errors(rec.poses, poses)[0] < FILL_TOL_M


# --------------------------------------------------------------------------- properties


@settings(max_examples=40, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 110), st.integers(1, 6), st.sampled_from(["nan", "zero", "repeat"])),
                max_size=5))
def test_cleaning_recovers_the_reach_and_is_idempotent(faults):
    """Any short dropouts (at most 6 rows, 58 ms) inside the reach: filled within tolerance, measured rows untouched."""
    t, poses = reach()
    bad = poses.copy()
    missing = np.zeros(t.size, dtype=bool)
    # dropouts first, then re-sent frames in row order: a tracker re-sends what it last sent
    for start, length, kind in sorted(faults, key=lambda f: (f[2] == "repeat", f[0])):
        rows = slice(start, min(start + length, t.size - 1))
        bad[rows] = math.nan if kind == "nan" else (0.0 if kind == "zero" else bad[start - 1])
        missing[rows] = True
    try:
        rec = clean_samples(t, bad, KTH)
    except CCDMPError as exc:  # overlapping faults can make a gap over 0.1 s: refused, never guessed
        assert "--max-gap" in str(exc)
        return
    assert np.array_equal(rec.poses[~missing, :3], poses[~missing, :3])
    dp, dq = errors(rec.poses, poses)
    assert dp < 2 * FILL_TOL_M and dq < 2 * FILL_TOL_DEG
    again = clean_samples(rec.t, rec.poses, KTH)
    assert again.report["dropouts"] == again.report["repeated"] == again.report["jumps_dropped"] == 0
    assert np.array_equal(again.poses[:, :3], rec.poses[:, :3])
    assert np.allclose(again.poses[:, 3:], rec.poses[:, 3:], atol=1e-15, rtol=0)


# --------------------------------------------------------------------------- defaults and refusals


def test_default_options_read_a_pose_csv_as_read_pose_csv_does(tmp_path):
    t, poses = reach()
    rows = [[tt, *p] for tt, p in zip(t, poses)]
    path = write_table(tmp_path / "p.csv", ["t", "x", "y", "z", "qx", "qy", "qz", "qw"], rows)
    rec = read_recording(path)
    want = read_pose_csv(path)
    assert np.array_equal(rec.t, want[0]) and np.array_equal(rec.poses, want[1])
    assert set(rec.report) == set(REPORT_KEYS) and rec.report["cleaned"] is False
    rows[12][2] = math.nan
    bad = write_table(tmp_path / "nan.csv", ["t", "x", "y", "z", "qx", "qy", "qz", "qw"], rows)
    with pytest.raises(CCDMPError) as a:
        read_recording(bad)
    with pytest.raises(CCDMPError) as b:
        read_pose_csv(bad)
    assert str(a.value) == str(b.value) and "row 14" in str(a.value)
    # the same file as a recording: the NaN row is a dropout
    assert read_recording(bad, ImportOptions(clean=True)).report["dropouts"] == 1


@pytest.mark.parametrize("kwargs, words", [
    ({"columns": "-,x,y,z,q0,q1,q2"}, ["--columns", "expected 8 names"]),
    ({"columns": "t,x,-,z,qx,qy,qz,qw"}, ["--columns", "position columns"]),
    ({"columns": "t,x,y,z,qx,-,qz,-"}, ["--columns", "qy, qw", "all four"]),
    ({"columns": "t,x,y,x,qx,qy,qz,qw"}, ["--columns", "x named for two columns"]),
    ({"columns": "-,x,y,z,q0,q1,q2,q3"}, ["--columns has no time column", "--rate"]),
    ({"rate_hz": 120.0}, ["--rate", "'t'", "two clocks"]),
    ({"columns": "-,x,y,z,q0,q1,q2,q3", "rate_hz": 0.0}, ["--rate", "finite positive"]),
    ({"columns": "-,x,y,z,q0,q1,q2,q3", "rate_hz": math.nan}, ["--rate", "finite positive"]),
    ({"units": "cm"}, ["--units", "m, mm", "'cm'"]),
    ({"max_gap_s": -1.0}, ["--max-gap", "finite positive"]),
    ({"max_speed_m_s": math.inf}, ["--max-speed", "finite positive"]),
    ({"max_turn_rate_deg_s": 0}, ["--max-turn-rate", "finite positive"]),
])
def test_options_are_refused_in_one_line_naming_the_option(kwargs, words):
    with pytest.raises(CCDMPError) as e:
        ImportOptions(**kwargs)
    one_line_error(e.value, *words)


def test_files_are_refused_naming_the_row_and_the_column(tmp_path):
    t, poses = reach(n=20)
    path = optitrack(tmp_path / "a.csv", poses)
    with pytest.raises(CCDMPError) as e:
        read_recording(path, ImportOptions(columns="-,x,y,z,qx,qy,qz,qw", rate_hz=RATE))
    one_line_error(e.value, path, "row 1", "no column 'qx'", "x,y,z,q0,q1,q2,q3", "--columns")
    rows = [[*p] for p in poses]
    rows[5][2] = "abc"
    bad = write_table(tmp_path / "b.csv", ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)
    with pytest.raises(CCDMPError) as e:
        read_recording(bad, KTH)
    one_line_error(e.value, bad, "row 7", "column 'z'", "not a number")
    rows[5][2] = ""
    empty = write_table(tmp_path / "c.csv", ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)
    with pytest.raises(CCDMPError) as e:  # an empty cell without cleaning: not a sample
        read_recording(empty, ImportOptions(columns=KTH.columns, rate_hz=RATE))
    one_line_error(e.value, empty, "row 7", "column 'z'")
    rows[5][2] = "inf"
    inf = write_table(tmp_path / "d.csv", ["x", "y", "z", "q0", "q1", "q2", "q3"], rows)
    with pytest.raises(CCDMPError) as e:  # Inf is not a dropout: refused as everywhere
        read_recording(inf, KTH)
    one_line_error(e.value, inf, "row 7", "Inf")
    with pytest.raises(CCDMPError) as e:
        clean_samples(t[:3], np.full((3, 7), math.nan), KTH)
    one_line_error(e.value, "0 usable sample(s) of 3")


def test_kth_handover_path_names_its_files():
    assert kth_handover_path("LICENSE").read_text().startswith("MIT License")
    assert "Khanna" in kth_handover_path("README.md").read_text(encoding="utf-8")
    with pytest.raises(CCDMPError) as e:
        kth_handover_path("nothing.csv")
    one_line_error(e.value, "nothing.csv", "baton_pose_saved.csv")
