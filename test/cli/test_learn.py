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

from ccdmp_ros.cli import main
from helpers.data import read_out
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
