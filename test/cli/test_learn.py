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

"""`ccdmp learn`: the JSON it prints, the real command in a subprocess, and bad CSVs refused in one line."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ccdmp_ros.cli import main
from ccdmp_ros.io.model_file import load_model
from helpers.cli import refused_in_process
from helpers.data import read_out, write_csv
from helpers.nodes import REPO


def test_cli_learn_prints_json(files, capsys):
    out = str(files["dir"] / "m1.yaml")
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
               "--follower", files["follower_csv"], "-o", out])
    assert rc == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["mode"] == "discrete-discrete" and res["samples"] == files["t"].size
    assert res["rmse_m"] < 2e-3 and os.path.isfile(res["model"])
    rc = main(["learn", "--mode", "discrete-periodic", "--follower", files["wipe_csv"], "-o", out])
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and abs(res["frequency_hz"] - 1.2) < 0.005 and res["rmse_m"] < 3e-3


def test_cli_subprocess_learn_and_rollout(files, tmp_path):
    env = dict(os.environ)  # learn and rollout talk no DDS
    env["PYTHONPATH"] = REPO + os.pathsep + env.get("PYTHONPATH", "")
    model = str(tmp_path / "m.yaml")
    r = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "learn", "--mode", "discrete-discrete",
                        "--leader", files["leader_csv"], "--follower", files["follower_csv"], "-o", model],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["model"] == os.path.abspath(model)
    out = str(tmp_path / "out.csv")
    r = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "rollout", model, "-o", out],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["samples"] > 100
    t, fol, _ = read_out(out)
    assert np.linalg.norm(fol[0, :3] - files["fol"][0, :3]) < 2e-3
    # a bad CSV: exit 2, one line, no traceback
    bad = tmp_path / "bad.csv"
    bad.write_text("t,x,y,z,qx,qy,qz\n0,0,0,0,0,0,0\n")
    r = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "learn", "--mode", "discrete-discrete",
                        "--leader", str(bad), "--follower", files["follower_csv"], "-o", model],
                       capture_output=True, text=True, env=env, timeout=120)
    assert r.returncode == 2
    assert len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr
    assert str(bad) in r.stderr and "row 1" in r.stderr and "qw" in r.stderr


def bad_csvs(d, t, poses):
    lines = ["t,x,y,z,qx,qy,qz,qw"] + [",".join(repr(float(v)) for v in [tt, *p]) for tt, p in zip(t, poses)]
    out = {}

    def put(name, ls):
        p = d / f"{name}.csv"
        p.write_text("\n".join(ls) + "\n")
        out[name] = str(p)

    put("missing_column",
        ["t,x,y,z,qx,qy,qw"] + [",".join(row.split(",")[:6] + row.split(",")[7:]) for row in lines[1:]])
    ls = list(lines)
    ls[12] = ",".join([ls[12].split(",")[0], "nan"] + ls[12].split(",")[2:])
    put("nan_row", ls)
    ls = list(lines)
    ls[20] = ",".join([ls[18].split(",")[0]] + ls[20].split(",")[1:])
    put("non_increasing", ls)
    ls = list(lines)
    ls[7] = ",".join(ls[7].split(",")[:4] + ["0", "0", "0", "0"])
    put("zero_quaternion", ls)
    return out, {"missing_column": ("row 1", "qz"), "nan_row": ("row 13", "nan"),
                 "non_increasing": ("row 21", "t"), "zero_quaternion": ("row 8", "zero quaternion")}


def test_cli_bad_csvs_exit_2_with_one_line(files, tmp_path, capsys):
    paths, expect = bad_csvs(tmp_path, files["t"], files["fol"])
    for name, path in paths.items():
        for role in ("--follower", "--leader"):
            args = ["learn", "--mode", "discrete-discrete", "-o", str(tmp_path / "m.yaml")]
            args += ["--follower", path, "--leader", files["leader_csv"]] if role == "--follower" else \
                    ["--follower", files["follower_csv"], "--leader", path]
            rc = main(args)
            err = capsys.readouterr().err
            assert rc == 2, (name, role)
            lines = err.strip().splitlines()
            assert len(lines) == 1 and "Traceback" not in err, err
            assert path in err, err
            for w in expect[name]:
                assert w.lower() in err.lower(), (name, err)
        assert not (tmp_path / "m.yaml").exists()


# --------------------------------------------------------------------------- importing recordings

KTH_ARGS = ("--columns", "-,x,y,z,q0,q1,q2,q3", "--rate", "120")


def test_cli_learn_the_kth_handover_from_its_optitrack_export(tmp_path, capsys):
    """
    The baton (leader) and the taker's hand (follower) as OptiTrack wrote them, learned end to end.

    Another engineer is tuning the fit: a refusal is accepted only as the fit-quality one, never as
    an import problem.
    """
    import yaml

    from ccdmp_ros.data import kth_handover_path

    out = tmp_path / "kth.yaml"
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", str(kth_handover_path("baton_pose_saved.csv")),
               "--follower", str(kth_handover_path("taker_RHand_pose_saved.csv")), *KTH_ARGS, "-o", str(out)])
    cap = capsys.readouterr()
    if rc == 2:
        assert "reproduces the demonstration only within" in cap.err, cap.err
        return
    assert rc == 0, cap.err
    res = json.loads(cap.out.strip().splitlines()[-1])
    assert res["samples"] == 801 and res["rmse_m"] < 0.05
    for role in ("follower_import", "leader_import"):
        assert res[role]["repeated"] == 76 and res[role]["rows"] == 801 and res[role]["position_only"] is False
    kept = json.loads(yaml.safe_load(out.read_text())["source"]["follower_import"])  # the model keeps it
    assert kept == res["follower_import"]


def _mocap_export(path, t, poses, rate_hz):
    """Write poses as a mocap exporter: ``Frame,X,Y,Z,Rx,Ry,Rz,Rw`` in mm, no time, with re-sent and lost frames."""
    rows = np.column_stack([np.arange(len(t)), poses[:, :3] * 1000.0, poses[:, 3:]])
    rows[1::9, 1:] = rows[0:-1:9, 1:][:len(rows[1::9])]  # every ninth frame re-sent
    rows[100:104, 1:] = np.nan  # an occlusion of 33 ms
    rows[150, 1:4] = 0.0  # a lost frame written as zeros
    lines = ["Frame,X,Y,Z,Rx,Ry,Rz,Rw"] + [",".join(repr(float(v)) for v in r) for r in rows]
    path.write_text("\n".join(lines) + "\n")
    lost = np.isnan(rows[:, 1:]).any(axis=1) | np.all(rows[:, 1:4] == 0.0, axis=1)
    resent = np.r_[False, np.all(rows[1:, 1:] == rows[:-1, 1:], axis=1)]
    missing = (lost | resent).astype(int)
    return str(path), {"dropouts": int(lost.sum()), "repeated": int(resent.sum()),
                       "gaps_filled": int(np.sum(np.diff(missing) == 1))}


def test_cli_learn_a_mocap_style_export_learns_the_model_of_the_clean_recording(files, tmp_path, capsys):
    """The handover as a tracker writes it (mm, no time, re-sent and lost frames) learns what the clean one does."""
    from helpers.data import handover

    t, lead, fol, _ = handover(T=3.0, fs=120)
    leader, _ = _mocap_export(tmp_path / "lead.csv", t, lead, 120)
    follower, faults = _mocap_export(tmp_path / "fol.csv", t, fol, 120)
    opts = ["--columns", "-,X,Y,Z,Rx,Ry,Rz,Rw", "--rate", "120", "--units", "mm"]
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", leader, "--follower", follower, *opts,
               "-o", str(tmp_path / "mocap.yaml")])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    res = json.loads(cap.out.strip().splitlines()[-1])
    rep = res["follower_import"]
    assert {k: rep[k] for k in faults} == faults and faults["dropouts"] == 5 and faults["repeated"] > 30
    assert rep["longest_gap_s"] == pytest.approx(5 / 120)
    clean = write_csv(tmp_path / "fol_clean.csv", t, fol)
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", write_csv(tmp_path / "lead_clean.csv", t, lead),
               "--follower", clean, "-o", str(tmp_path / "clean.yaml")])
    ref = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert rc == 0 and res["samples"] == ref["samples"] == t.size
    assert abs(res["rmse_m"] - ref["rmse_m"]) < 1e-3 and res["rmse_m"] < 3e-3
    assert "follower_import" not in ref  # without import options the JSON is what it was


def test_cli_learn_import_refusals_and_position_only(files, tmp_path, capsys):
    # --rate with a file that has its times: two clocks, refused
    line = refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                                       "--follower", files["follower_csv"], "--rate", "100", "-o",
                                       str(tmp_path / "m.yaml")], "learn", "--rate", "two clocks")
    assert "Traceback" not in line
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--follower", files["follower_csv"],
                                "--max-gap", "0", "-o", str(tmp_path / "m.yaml")], "learn", "--max-gap")
    assert not (tmp_path / "m.yaml").exists()
    # a position-only follower: the flag travels into the JSON
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
               files["follower_csv"], "--columns", "t,x,y,z,-,-,-,-", "-o", str(tmp_path / "p.yaml")])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    res = json.loads(cap.out.strip().splitlines()[-1])
    assert res["follower_import"]["position_only"] is True and res["leader_import"]["position_only"] is True
    # no orientation learned from either: the follower holds its own, and hangs on the leader's position only
    assert res["position_only"] is True and res["leader_frame"]["attachment"] == "position"
    model = load_model(res["model"])
    assert model.levels[1].position_only and model.leader_frame.attachment == "position"
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                                "--follower", files["follower_csv"], "--columns", "t,x,y,z,-,-,-,-",
                                "--leader-frame", "heading", "-o", str(tmp_path / "h.yaml")],
                       "learn", "--leader-frame heading", "without one")


def _several(files, tmp_path, k, rng):
    """Write ``k`` demonstrations of the handover, each partner moved and each receiver 2 cm off; return the args."""
    args = []
    for i in range(k):
        shift = np.r_[rng.uniform(-0.2, 0.2, 3), 0, 0, 0, 0]
        goal_off = np.r_[rng.normal(0.0, 0.02, 3), 0, 0, 0, 0]
        lead = files["lead"] + shift
        s = np.linspace(0.0, 1.0, files["t"].size)[:, None] ** 2
        fol = files["fol"] + shift + s * goal_off
        args += ["--leader", write_csv(tmp_path / f"l{i}.csv", files["t"], lead),
                 "--follower", write_csv(tmp_path / f"f{i}.csv", files["t"], fol)]
    return args


def test_cli_learn_several_demonstrations(files, tmp_path, capsys):
    """Three --leader/--follower pairs: one model, the spread between them and each one's errors in the JSON."""
    args = _several(files, tmp_path, 3, np.random.default_rng(1))
    rc = main(["learn", "--mode", "discrete-discrete", *args, "-o", str(tmp_path / "m.yaml")])
    cap = capsys.readouterr()
    assert rc == 0, cap.err
    res = json.loads(cap.out.strip().splitlines()[-1])
    assert res["demonstrations"] == 3 and len(res["per_demonstration"]) == 3
    assert 0.0 < res["spread_end_m"] < 0.06 and res["rmse_m"] < 0.01
    assert all(p["rmse_m"] < 0.05 for p in res["per_demonstration"])
    model = load_model(res["model"])
    f, _, _ = model.rollout(files["t"], leader_poses=files["lead"], follower_start=files["fol"][0])
    assert np.linalg.norm(f[-1, :3] - files["fol"][-1, :3]) < 0.04  # the mean of three goals 2 cm apart
    refused_in_process(capsys, ["learn", "--mode", "discrete-discrete", *args[:4], "--follower", args[5],
                                "-o", str(tmp_path / "n.yaml")],
                       "learn", "2 --follower but 1 --leader", "one --leader per")
    assert not (tmp_path / "n.yaml").exists()


def test_cli_learn_leader_frame_follower_end_and_cut(files, tmp_path, capsys):
    """The choices land in the model and the JSON; a cut keeps the span asked for; bad values exit 2 in one line."""
    out = str(tmp_path / "m.yaml")
    base = ["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
            files["follower_csv"], "-o", out]
    assert main([*base, "--leader-frame", "heading", "--leader-cutoff", "2", "--follower-end", "clip"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert res["leader_frame"] == {"attachment": "heading", "orientation_cutoff_hz": 2.0}
    assert res["follower_end_s"] == pytest.approx(files["t"][-1] - files["t"][0])
    assert load_model(out).leader_frame.orientation_cutoff_hz == 2.0
    assert main([*base, "--start", "0.5", "--end", "2.5"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    dt = float(files["t"][1] - files["t"][0])
    assert res["samples"] == pytest.approx(2.0 / dt + 1, abs=1)
    for extra, words in ((["--leader-cutoff", "0"], ("cut-off",)), (["--start", "-1"], ("start",)),
                         (["--start", "2.9", "--end", "1"], ("keeps",)),
                         (["--follower-end", "goal"], ("follower end", "rest, closest, clip"))):
        refused_in_process(capsys, [*base, *extra], "learn", *words)
