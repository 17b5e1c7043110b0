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

"""`ccdmp rollout`: defaults reproduce the demonstration, the options move what they name, refusals."""

import json
import os

import numpy as np
import pytest

from ccdmp_ros.cli import main
from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.errors import CCDMPError
from helpers.cli import ccdmp_in_process, one_line_error, refused
from helpers.data import read_out, write_csv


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


def test_rollout_refuses_options_it_would_ignore(files, hand_model, wipe_model, tmp_path):
    """Refuse ``--amplitude`` on a discrete follower, ``--leader-goal`` with an observed leader: exit 2, no CSV."""
    out = tmp_path / "out.csv"
    refused(ccdmp_in_process("rollout", hand_model, "-o", out, "--amplitude", "2"), "rollout", "--amplitude",
            "discrete")
    refused(ccdmp_in_process("rollout", hand_model, "-o", out, "--amplitude", "1"), "rollout", "--amplitude")
    refused(ccdmp_in_process("rollout", hand_model, "-o", out, "--leader", files["leader_csv"], "--leader-goal", "1",
                             "2", "3"), "rollout", "--leader-goal", "--leader")
    assert not out.exists()
    # the same options where they mean something are taken
    r = ccdmp_in_process("rollout", wipe_model, "-o", out, "--amplitude", "2", "--duration", "2")
    assert r.returncode == 0, r.stderr
    r = ccdmp_in_process("rollout", hand_model, "-o", out, "--leader-goal", "0.75", "0.2", "0.4")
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
