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

"""Bad input gives one-line CCDMPErrors; the `ccdmp learn` / `ccdmp rollout` command line."""
import csv
import json
import os
import subprocess
import sys

import numpy as np
import pytest

from ccdmp_ros.cli import main
from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.trajectory import derivatives
from ros_env import next_domain_id, ros_env

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def min_jerk(s):
    s = np.clip(s, 0, 1)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def handover(T=3.0, fs=100):
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = t / T
    lead = np.hstack([np.array([0.6, 0.0, 0.3]) + np.outer(min_jerk(s), [0.1, 0.2, 0.05]),
                      quat.exp(np.outer(min_jerk(s), [0.0, 0.2, 0.5]))])
    loc = np.hstack([np.array([-0.4, 0.1, -0.1]) + np.outer(min_jerk(s), [0.35, -0.1, 0.1]),
                     quat.exp(np.outer(1 - min_jerk(s), [0.3, 0.0, 0.1]))])
    fol = np.hstack([lead[:, :3] + quat.rotate(lead[:, 3:], loc[:, :3]), quat.multiply(lead[:, 3:], loc[:, 3:])])
    return t, lead, fol, loc


def wiping(T=12.0, fs=500, f=1.2):
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = t / T
    w = 2 * np.pi * f * t
    p = (np.array([0.3, -0.2, 0.4]) + np.outer(min_jerk(s), [0.5, 0.3, 0.0])
         + np.column_stack([0.04 * np.sin(w), 0.02 * np.sin(2 * w), 0 * w]))
    return t, np.hstack([p, np.tile([0, 0, 0, 1.0], (t.size, 1))])


def write_csv(path, t, poses, header=("t", "x", "y", "z", "qx", "qy", "qz", "qw")):
    with open(path, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(header)
        for tt, p in zip(t, poses):
            w.writerow([repr(float(tt))] + [repr(float(v)) for v in p])
    return str(path)


def read_out(path):
    data = np.genfromtxt(path, delimiter=",", names=True)
    t = data["t"]
    fol = np.column_stack([data[c] for c in ("x", "y", "z", "qx", "qy", "qz", "qw")])
    lead = np.column_stack([data["leader_" + c] for c in ("x", "y", "z", "qx", "qy", "qz", "qw")])
    return t, fol, lead


def one_line_error(e, *words):
    msg = str(e)
    assert msg and "\n" not in msg, f"not one line: {msg!r}"
    for w in words:
        assert w.lower() in msg.lower(), f"{w!r} not in {msg!r}"


# --- core API: bad input ------------------------------------------------------------------------

@pytest.fixture(scope="module")
def demo():
    return handover()


@pytest.mark.parametrize("problem, words", [
    ("nan_position", ["NaN"]), ("inf_quaternion", ["Inf"]), ("zero_quaternion", ["zero"]),
    ("wrong_columns", ["7 columns"]), ("repeated_time", ["increasing", "sample 41"]),
    ("decreasing_time", ["increasing"]), ("nan_time", ["NaN"]), ("too_few", ["fewer", "basis"]),
    ("time_length", ["samples"]),
])
def test_learn_ccdmp_refuses_bad_demonstrations(demo, problem, words):
    t, lead, fol, _ = demo
    t = t.copy()
    fol = fol.copy()
    if problem == "nan_position":
        fol[17, 1] = np.nan
    elif problem == "inf_quaternion":
        fol[5, 4] = np.inf
    elif problem == "zero_quaternion":
        fol[9, 3:] = 0.0
    elif problem == "wrong_columns":
        fol = fol[:, :6]
    elif problem == "repeated_time":
        t[41] = t[40]
    elif problem == "decreasing_time":
        t = t[::-1].copy()
    elif problem == "nan_time":
        t[3] = np.nan
    elif problem == "too_few":
        t, fol, lead = t[:20], fol[:20], lead[:20]
    elif problem == "time_length":
        t = t[:-3]
    with pytest.raises(CCDMPError) as e:
        lead_t = t[: len(lead)] if problem != "time_length" else np.linspace(0, 3, len(lead))
        learn_ccdmp("discrete-discrete", (t, fol), leader=(lead_t, lead), n_basis=30)
    one_line_error(e.value, *words)


def test_learn_ccdmp_refuses_bad_mode_and_basis(demo):
    t, lead, fol, _ = demo
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-spiral", (t, fol), leader=(t, lead))
    one_line_error(e.value, "mode")
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=1)
    one_line_error(e.value, "basis")
    with pytest.raises(CCDMPError) as e:
        learn_ccdmp("discrete-discrete", (t, fol), leader=None)
    one_line_error(e.value, "leader")


def test_non_periodic_periodic_demo_is_refused(demo):
    t, lead, fol, _ = demo
    for mode in ("discrete-periodic", "periodic-discrete"):
        with pytest.raises(CCDMPError) as e:
            learn_ccdmp(mode, (t, fol), leader=(t, lead), n_basis=30)
        one_line_error(e.value, "no dominant frequency")


def test_dmp_fit_refuses_bad_arrays():
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    with pytest.raises(CCDMPError) as e:
        DiscreteDMP.fit(t[:20], y[:20], dy[:20], ddy[:20], n_basis=30)
    one_line_error(e.value, "fewer", "basis")
    yn = y.copy()
    yn[50, 0] = np.nan
    with pytest.raises(CCDMPError) as e:
        DiscreteDMP.fit(t, yn, dy, ddy, n_basis=30)
    one_line_error(e.value, "NaN")
    with pytest.raises(CCDMPError) as e:
        PeriodicDMP.fit(t, y, dy, ddy, frequency=0.0, n_basis=30)
    one_line_error(e.value, "frequency")
    with pytest.raises(CCDMPError) as e:
        PosePrimitive.fit("spline", t, np.hstack([y, np.tile([0, 0, 0, 1.0], (t.size, 1))]), 30)
    one_line_error(e.value, "kind")


def test_dmp_fit_refuses_non_increasing_time():
    """A repeated time stamp would silently learn the model on a wrong phase: refused."""
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    tb = t.copy()
    tb[100] = tb[99]
    try:
        DiscreteDMP.fit(tb, y, dy, ddy, n_basis=30)
    except CCDMPError as e:
        one_line_error(e, "increasing")
    else:
        raise AssertionError("DiscreteDMP.fit accepted non-increasing times without a CCDMPError")


def test_dmp_fit_refuses_mismatched_shapes():
    """Fitting y and dy of different lengths raises a CCDMPError naming the shapes, not numpy's ValueError."""
    t = np.linspace(0, 2, 201)
    y = np.outer(min_jerk(t / 2), [0.3, 0.1, -0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    try:
        DiscreteDMP.fit(t, y[:-1], dy, ddy, n_basis=30)
    except CCDMPError as e:
        one_line_error(e, "shape")
    except Exception as e:  # noqa: B902 - any other type is the failure under test
        raise AssertionError(f"DiscreteDMP.fit with mismatched shapes raised {type(e).__name__}: {e}")
    else:
        raise AssertionError("DiscreteDMP.fit accepted mismatched shapes")


def test_runtime_bad_input_is_refused(demo):
    t, lead, fol, _ = demo
    model, _ = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=30)
    model.reset(0.0, leader_pose=lead[0])
    model.step(0.5, lead[50])
    cases = [
        (lambda: model.step(0.4, lead[40]), ["before"]),
        (lambda: model.step(float("nan"), lead[40]), ["number"]),
        (lambda: model.step(0.6, [0, 0, 0, 0, 0, 0, 0]), ["zero quaternion"]),
        (lambda: model.step(0.6, [np.nan, 0, 0, 0, 0, 0, 1]), ["NaN"]),
        (lambda: model.step(0.6, [0, 0, 0]), ["7 numbers"]),
        (lambda: model.set_temporal_factor_ratio(0.0), ["ratio"]),
        (lambda: model.set_temporal_factor_ratio(float("inf")), ["ratio"]),
        (lambda: model.set_amplitude_scale(-1.0), ["amplitude"]),
        (lambda: model.set_leader_goal([1.0, np.nan, 0.0]), ["leader goal"]),
        (lambda: model.set_leader_goal([1.0, 2.0]), ["leader goal"]),
        (lambda: model.reset(float("inf")), ["finite"]),
        (lambda: model.rollout(np.array([0.0, 0.1, 0.3])), ["evenly"]),
        (lambda: model.rollout(np.linspace(0, 1, 11), leader_poses=np.zeros((11, 7))), ["zero"]),
        (lambda: CCDMP([Level(None, observed=True, demo_duration=3.0)]), ["leader"]),
        (lambda: Level(None), ["observed"]),
    ]
    for f, words in cases:
        with pytest.raises(CCDMPError) as e:
            f()
        one_line_error(e.value, *words)
    obs = CCDMP([Level(None, observed=True, demo_duration=3.0), model.levels[1]])
    with pytest.raises(CCDMPError) as e:
        obs.reset(0.0)
    one_line_error(e.value, "leader_pose")


# --- CLI -----------------------------------------------------------------------------------------

@pytest.fixture(scope="module")
def files(tmp_path_factory):
    d = tmp_path_factory.mktemp("cli")
    t, lead, fol, loc = handover()
    tw, wipe = wiping()
    return {
        "dir": d, "t": t, "lead": lead, "fol": fol, "loc": loc,
        "leader_csv": write_csv(d / "leader.csv", t, lead),
        "follower_csv": write_csv(d / "follower.csv", t, fol),
        "wipe_csv": write_csv(d / "wipe.csv", tw, wipe),
    }


@pytest.fixture(scope="module")
def hand_model(files):
    out = str(files["dir"] / "hand.yaml")
    assert main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                 "--follower", files["follower_csv"], "--basis", "30", "-o", out]) == 0
    return out


@pytest.fixture(scope="module")
def wipe_model(files):
    out = str(files["dir"] / "wipe.yaml")
    assert main(["learn", "--mode", "discrete-periodic", "--follower", files["wipe_csv"], "-o", out]) == 0
    return out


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
    env = ros_env(next_domain_id())  # the ROS verbs (record, play, ...) stay on this machine
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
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


def test_cli_rollout_defaults_reproduce_demo(files, hand_model, tmp_path, capsys):
    out = str(tmp_path / "r.csv")
    assert main(["rollout", hand_model, "-o", out, "--dt", "0.01", "--duration", "3.0"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    t, fol, lead = read_out(out)
    assert res["samples"] == t.size == 301
    assert np.linalg.norm(fol[:, :3] - files["fol"][:, :3], axis=1).max() < 3e-3
    assert np.linalg.norm(lead[:, :3] - files["lead"][:, :3], axis=1).max() < 3e-3


def test_cli_rollout_leader_goal_moves_leader_and_follower_docks(files, hand_model, tmp_path, capsys):
    out = str(tmp_path / "g.csv")
    goal = [0.9, 0.4, 0.5]
    assert main(["rollout", hand_model, "-o", out, "--leader-goal", *map(str, goal), "--duration", "4.5"]) == 0
    res = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    t, fol, lead = read_out(out)
    assert np.linalg.norm(lead[-1, :3] - goal) < 1e-3, "the leader must end at --leader-goal"
    assert np.allclose(res["final_leader"], lead[-1, :3])
    loc_goal = files["loc"][-1]
    expected = lead[-1, :3] + quat.rotate(lead[-1, 3:], loc_goal[:3])
    assert np.linalg.norm(fol[-1, :3] - expected) < 2e-3, "the follower ends at leader pose * local goal"
    q_exp = quat.multiply(lead[-1, 3:], loc_goal[3:])
    assert abs(abs(np.dot(q_exp, fol[-1, 3:])) - 1.0) < 1e-5


def test_cli_rollout_follower_start(files, hand_model, tmp_path):
    out = str(tmp_path / "s.csv")
    start = [0.1, -0.3, 0.2]
    assert main(["rollout", hand_model, "-o", out, "--follower-start", *map(str, start), "--duration", "4.5"]) == 0
    t, fol, lead = read_out(out)
    assert np.linalg.norm(fol[0, :3] - start) < 1e-9
    expected = lead[-1, :3] + quat.rotate(lead[-1, 3:], files["loc"][-1, :3])
    assert np.linalg.norm(fol[-1, :3] - expected) < 2e-3


def test_cli_rollout_with_observed_leader(files, hand_model, tmp_path):
    t = files["t"]
    new_lead = files["lead"].copy()
    new_lead[:, :3] += np.column_stack([0.2 * t, -0.1 * np.sin(t), 0 * t])
    new_lead[:, 3:] = quat.multiply(quat.exp(np.outer(0.4 * t, [0, 0, 1.0])), new_lead[:, 3:])
    lpath = write_csv(tmp_path / "new_leader.csv", t, new_lead)
    out = str(tmp_path / "o.csv")
    assert main(["rollout", hand_model, "-o", out, "--leader", lpath, "--duration", "4.0"]) == 0
    to, fol, lead = read_out(out)
    assert np.allclose(lead[: t.size], new_lead, atol=1e-9)
    assert np.allclose(lead[-1], new_lead[-1], atol=1e-9), "held at its last sample after its end"
    qi = quat.conjugate(lead[:, 3:])
    seen = quat.rotate(qi, fol[:, :3] - lead[:, :3])
    assert np.linalg.norm(seen[: t.size] - files["loc"][:, :3], axis=1).max() < 3e-3
    assert np.linalg.norm(seen[-1] - files["loc"][-1, :3]) < 1e-3


def local_pattern_of(out):
    t, fol, lead = read_out(out)
    qi = quat.conjugate(lead[:, 3:])
    return t, quat.rotate(qi, fol[:, :3] - lead[:, :3])


def test_cli_rollout_tfr_and_amplitude(wipe_model, tmp_path):
    def run(*extra):
        out = str(tmp_path / f"w{len(os.listdir(tmp_path))}.csv")
        assert main(["rollout", wipe_model, "-o", out, "--duration", "12.0", *extra]) == 0
        return local_pattern_of(out)

    def cycles(x):
        x = x - x.mean()
        return np.count_nonzero(np.diff(np.signbit(x))) / 2.0

    _, base = run()
    n1 = cycles(base[:, 0])
    assert abs(n1 - 12 * 1.2) <= 1.0
    for r in ("3", "0.5"):
        _, loc = run("--tfr", r)
        assert abs(cycles(loc[:, 0]) - float(r) * n1) <= 1.0, r
    _, big = run("--amplitude", "3")
    ratio = np.ptp(big[:, 0]) / np.ptp(base[:, 0])
    assert abs(ratio - 3.0) < 0.05, ratio


def test_cli_rollout_bad_options_exit_2(hand_model, tmp_path, capsys):
    out = str(tmp_path / "x.csv")
    for extra, word in ((["--tfr", "0"], "tfr"), (["--amplitude", "-2"], "amplitude"), (["--dt", "nan"], "dt"),
                        (["--duration", "-1"], "duration")):
        rc = main(["rollout", hand_model, "-o", out, *extra])
        err = capsys.readouterr().err
        assert rc == 2 and len(err.strip().splitlines()) == 1 and word in err, (extra, err)
    rc = main(["rollout", str(tmp_path / "missing.yaml"), "-o", out])
    err = capsys.readouterr().err
    assert rc == 2 and "missing.yaml" in err and len(err.strip().splitlines()) == 1
    assert not os.path.exists(out)


# --- the verb modules: one per verb, callable with keyword arguments -----------------------------

def test_each_verb_has_its_module_with_a_keyword_job(files, tmp_path, capsys):
    """
    Every verb has its module ``ccdmp_ros.cli.<verb>`` with a keyword job.

    Each has ``add_arguments``, ``main`` and a job taking keyword arguments that returns what the command prints.
    """
    from ccdmp_ros.cli import build_parser, demo, experiments, learn, rollout, VERBS

    assert list(VERBS) == ["learn", "rollout", "demo", "experiments", "play", "record", "call", "param", "topic", "bag"]
    for module, job in ((learn, learn.learn), (rollout, rollout.rollout), (demo, demo.run),
                        (experiments, experiments.run)):
        assert callable(module.add_arguments) and callable(job)
    parser = build_parser()
    assert parser.parse_args(["demo"]).func is demo.main
    assert parser.parse_args(["experiments", "--only", "wiping"]).func is experiments.main
    assert parser.parse_args(["rollout", "m.yaml", "-o", "x.csv"]).func is rollout.main

    model = tmp_path / "kw.yaml"
    res = learn.learn("discrete-discrete", files["follower_csv"], model, leader=files["leader_csv"], basis=30,
                      follower_scaling="approach")
    assert main(["learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"],
                 "--follower", files["follower_csv"], "-o", str(model)]) == 0
    assert json.loads(capsys.readouterr().out.strip().splitlines()[-1]) == res
    out = tmp_path / "kw.csv"
    r = rollout.rollout(model, out, duration=3.0, dt=0.01)
    assert r["samples"] > 100 and out.is_file()


def test_a_chained_error_prints_only_its_first_line(tmp_path, capsys, monkeypatch):
    """
    Errors are chained (``raise ...

    from exc``) and may carry detail lines: the command prints one line ``ccdmp <verb>: error: <first line>``, exits 2.
    """
    from ccdmp_ros.io import jobs

    def refuse(*args, **kwargs):
        try:
            raise ValueError("the cause")
        except ValueError as exc:
            raise CCDMPError("follower.csv: row 3: t is not increasing\ndetail on a second line") from exc

    monkeypatch.setattr(jobs, "learn_to_file", refuse)
    rc = main(["learn", "--mode", "discrete-discrete", "--follower", "follower.csv", "-o", str(tmp_path / "m.yaml")])
    err = capsys.readouterr().err
    assert rc == 2 and err == "ccdmp learn: error: follower.csv: row 3: t is not increasing\n", err


# --- the rough edges of the command line: refusals instead of silent choices ---------------------

def _ccdmp(*args, umask=None, cwd=None):
    """Run the real ``ccdmp`` command (the console script, else ``python -m ccdmp_ros.cli``) in a subprocess."""
    exe = os.path.join(os.path.dirname(sys.executable), "ccdmp")
    cmd = [exe] if os.path.exists(exe) else [sys.executable, "-m", "ccdmp_ros.cli"]
    env = dict(os.environ)
    env["PYTHONPATH"] = ROOT + os.pathsep + env.get("PYTHONPATH", "")
    return subprocess.run(cmd + [str(a) for a in args], capture_output=True, text=True, env=env, timeout=120,
                          cwd=cwd or ROOT, preexec_fn=(lambda: os.umask(umask)) if umask is not None else None)


def _refused(r, verb, *words):
    """Check the command exited 2 with one line ``ccdmp <verb>: error: ...`` containing ``words``, printing nothing."""
    lines = r.stderr.strip().splitlines()
    assert r.returncode == 2, (r.returncode, r.stderr)
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    assert lines[0].startswith(f"ccdmp {verb}: error: "), lines
    for w in words:
        assert w in lines[0], (w, lines[0])
    assert r.stdout == ""


def test_rollout_refuses_options_it_would_ignore(files, hand_model, wipe_model, tmp_path):
    """Refuse ``--amplitude`` on a discrete follower, ``--leader-goal`` with an observed leader: exit 2, no CSV."""
    out = tmp_path / "out.csv"
    _refused(_ccdmp("rollout", hand_model, "-o", out, "--amplitude", "2"), "rollout", "--amplitude", "discrete")
    _refused(_ccdmp("rollout", hand_model, "-o", out, "--amplitude", "1"), "rollout", "--amplitude")
    _refused(_ccdmp("rollout", hand_model, "-o", out, "--leader", files["leader_csv"], "--leader-goal", "1", "2", "3"),
             "rollout", "--leader-goal", "--leader")
    assert not out.exists()
    # the same options where they mean something are taken
    r = _ccdmp("rollout", wipe_model, "-o", out, "--amplitude", "2", "--duration", "2")
    assert r.returncode == 0, r.stderr
    r = _ccdmp("rollout", hand_model, "-o", out, "--leader-goal", "0.75", "0.2", "0.4")
    assert r.returncode == 0, r.stderr
    _, _, lead = read_out(out)
    np.testing.assert_allclose(lead[-1, :3], [0.75, 0.2, 0.4], atol=5e-3)


def test_rollout_refuses_leader_goal_for_a_leader_without_primitive(files, hand_model, tmp_path):
    """A model whose leader is an observed agent without a primitive has no goal to move: refused, not ignored."""
    from ccdmp_ros.io.jobs import rollout_to_file
    from ccdmp_ros.io.model_file import load_model, save_model

    model = load_model(hand_model)
    bare = CCDMP([Level(None, observed=True, demo_duration=model.levels[0].duration)] + model.levels[1:])
    path = tmp_path / "bare.yaml"
    try:
        save_model(bare, path)
    except CCDMPError:
        pytest.skip("the model file has no form for a leader without a primitive")
    with pytest.raises(CCDMPError) as exc:
        rollout_to_file(str(path), str(tmp_path / "o.csv"), leader_goal=[1.0, 2.0, 3.0])
    one_line_error(exc.value, "--leader-goal", "without a primitive")


def test_writers_refuse_a_missing_folder_instead_of_creating_it(files, hand_model, tmp_path):
    """Refuse ``learn -o``, ``rollout -o``, ``demo --out``, ``record -o`` into a missing folder: exit 2, none made."""
    missing = tmp_path / "no" / "such"
    _refused(_ccdmp("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
                    files["follower_csv"], "-o", missing / "x.yaml"), "learn", str(missing), "does not exist")
    _refused(_ccdmp("rollout", hand_model, "-o", missing / "x.csv"), "rollout", str(missing), "does not exist")
    _refused(_ccdmp("demo", "--out", missing / "demo"), "demo", str(missing), "does not exist")
    _refused(_ccdmp("record", "-o", missing / "bag", "/a"), "record", str(missing), "does not exist")
    assert not (tmp_path / "no").exists()
    r = _ccdmp("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
               files["follower_csv"], "-o", "/nonexistent/x.yaml")
    _refused(r, "learn", "/nonexistent", "does not exist")
    assert not os.path.exists("/nonexistent")


@pytest.mark.parametrize("umask", [0o022, 0o027, 0o002])
def test_models_and_csvs_get_the_users_file_mode(files, tmp_path, umask):
    """Files are written as any new file of the user (``0o666 & ~umask``, not 0600), atomically, no temporary left."""
    model = tmp_path / "m.yaml"
    r = _ccdmp("learn", "--mode", "discrete-discrete", "--leader", files["leader_csv"], "--follower",
               files["follower_csv"], "-o", model, umask=umask)
    assert r.returncode == 0, r.stderr
    out = tmp_path / "out.csv"
    r = _ccdmp("rollout", model, "-o", out, umask=umask)
    assert r.returncode == 0, r.stderr
    for path in (model, out):
        assert (os.stat(path).st_mode & 0o777) == 0o666 & ~umask, (path, oct(os.stat(path).st_mode))
    # rewriting replaces the file (rename), with the mode of the current umask
    first = os.stat(out).st_ino
    r = _ccdmp("rollout", model, "-o", out, "--duration", "1", umask=0o077)
    assert r.returncode == 0, r.stderr
    assert os.stat(out).st_ino != first and (os.stat(out).st_mode & 0o777) == 0o600
    assert read_out(out)[0][-1] == pytest.approx(1.0)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["m.yaml", "out.csv"]


def test_atomic_write_keeps_the_old_file_when_writing_fails(tmp_path):
    """A write that fails half way leaves the old content and no temporary file."""
    from ccdmp_ros.io.files import atomic_write

    path = tmp_path / "f.txt"
    path.write_text("old")

    def half(f):
        f.write("new, half")
        raise OSError(28, "No space left on device")

    with pytest.raises(CCDMPError) as exc:
        atomic_write(path, half, what="test file")
    one_line_error(exc.value, str(path), "No space left")
    assert path.read_text() == "old" and [p.name for p in tmp_path.iterdir()] == ["f.txt"]
