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
The learn and rollout jobs: a learned file reproduces its demonstration, a rollout's CSV is what the model does.

Also the rollout's time grid, the follower's start pose, the option bounds at their limits, and what is
refused before anything is read.
"""
import csv
import math
import os

import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import angle_between, to_frame
from ccdmp_ros.io import jobs
from ccdmp_ros.io.model_file import load_model
from ccdmp_ros.io.sources import read_source
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, partner_motion, write_csv, yaw_quat


@pytest.fixture(scope="module")
def hand(tmp_path_factory):
    d = tmp_path_factory.mktemp("jobs")
    t, lead, fol = handover_demo()
    leader, follower = write_csv(d / "leader.csv", t, lead), write_csv(d / "follower.csv", t, fol)
    result = jobs.learn_to_file("discrete-discrete", follower, leader, n_basis=30, output=str(d / "hand.yaml"))
    return {"dir": d, "t": t, "lead": lead, "fol": fol, "leader": leader, "follower": follower, "result": result,
            "model": result["model"]}


def rows_of(path):
    """Return the numbers of a pose CSV as an array (n, columns), exactly as written."""
    with open(path, newline="") as f:
        return np.array([[float(v) for v in row] for row in list(csv.reader(f))[1:]])


def test_a_learned_file_loads_and_reproduces_its_demonstration(hand):
    result, t, lead, fol = hand["result"], hand["t"], hand["lead"], hand["fol"]
    assert result["model"] == os.path.abspath(result["model"]) and os.path.isfile(result["model"])
    assert set(result) - {"model"} <= set(jobs.LEARN_RESULT_KEYS)
    assert result["mode"] == "discrete-discrete" and result["samples"] == t.size
    model = load_model(result["model"])
    # with the demonstrated leader, the file's follower misses by exactly the RMSE the job reported
    f, _, _ = model.rollout(t, leader_poses=lead)
    rmse = math.sqrt(np.mean(np.sum((f[:, :3] - fol[:, :3]) ** 2, axis=1)))
    assert rmse == pytest.approx(result["rmse_m"], rel=1e-9) and rmse < 1e-3
    assert model.info.fit["rmse_m"] == result["rmse_m"]
    # on its own, the leader primitive replays the partner and the follower meets it (1 mm, 0.1 degree)
    f, l, _ = model.rollout(t)
    assert np.linalg.norm(l[:, :3] - lead[:, :3], axis=1).max() < 1e-3
    assert np.linalg.norm(f[:, :3] - fol[:, :3], axis=1).max() < 1e-3
    assert np.degrees(angle_between(f[:, 3:], fol[:, 3:])).max() < 0.1
    assert model.info.source == {"follower": hand["follower"], "leader": hand["leader"], "n_basis": "30",
                                 "leader_scaling": "rotation", "follower_scaling": "approach"}


def test_a_new_name_never_replaces_the_file_that_has_it(hand, tmp_path):
    out = tmp_path / "model.yaml"
    out.write_text("another process's model\n")
    result = jobs.learn_to_file("discrete-discrete", (hand["t"], hand["fol"]), (hand["t"], hand["lead"]),
                                n_basis=20, output=str(out), new_name=True)
    assert result["model"] == str(tmp_path / "model-2.yaml")
    assert out.read_text() == "another process's model\n"
    model = load_model(result["model"])
    assert model.info.source["follower"] == "array" and model.info.source["n_basis"] == "20"


def test_learn_refuses_before_reading_and_names_poses_in_memory(hand, tmp_path):
    missing = tmp_path / "no" / "such"
    with pytest.raises(CCDMPError, match=r"^.*: folder .*no/such does not exist \(create it first\)$"):
        # the folder is refused first: the missing follower is not even opened
        jobs.learn_to_file("discrete-discrete", str(tmp_path / "absent.csv"), hand["leader"],
                           output=str(missing / "m.yaml"))
    t, fol = hand["t"][:12], hand["fol"][:12]
    with pytest.raises(CCDMPError) as exc:
        jobs.learn_to_file("discrete-discrete", (t, fol), hand["leader"], n_basis=30, output=str(tmp_path / "m.yaml"))
    assert str(exc.value) == ("(poses in memory): demonstration has 12 samples, fewer than the 30 basis functions "
                              "(record a longer one or use fewer basis functions)")
    assert os.listdir(tmp_path) == []  # no folder made, no model written


def test_a_moved_partner_is_met_at_the_handover_pose_and_the_summary_is_the_csv(hand, tmp_path):
    t, lead = hand["t"], hand["lead"].copy()
    lead[:, :3] += [0.2, -0.1, 0.05]
    lead[:, 3:] = quat.multiply(yaw_quat(0.5), lead[:, 3:])  # turned by 0.5 rad about z as well
    partner = write_csv(tmp_path / "moved.csv", t + 1000.0, lead)
    out = tmp_path / "out.csv"
    summary = jobs.rollout_to_file(hand["model"], str(out), leader=partner, dt=0.01)
    rows = rows_of(out)
    assert rows.shape == (t.size, 15)
    np.testing.assert_allclose(rows[:, 0], t + 1000.0, rtol=0, atol=1e-9)  # the partner's stamps, every dt
    np.testing.assert_allclose(rows[:, 8:], lead, rtol=0, atol=1e-12)  # the leader columns: the observed partner
    end = compose(lead[-1], HANDOVER_OFFSET)
    assert np.linalg.norm(rows[-1, 1:4] - end[:3]) < 1e-3
    assert np.degrees(angle_between(rows[-1, 4:8], end[3:])) < 0.1
    assert summary == {"output": str(out), "samples": t.size, "duration_s": rows[-1, 0] - rows[0, 0],
                       "final_follower": rows[-1, 1:4].tolist(), "final_leader": rows[-1, 8:11].tolist()}


def test_the_partner_clock_rollout_is_the_model_stepped_on_the_partners_poses(hand, tmp_path):
    ts = np.arange(401) / 100.0
    slow = partner_motion(ts, 4.0, (0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30))  # the demo at half speed
    partner = write_csv(tmp_path / "slow.csv", ts + 7.0, slow)
    rows = {}
    for clock in ("time", "partner"):
        jobs.rollout_to_file(hand["model"], str(tmp_path / f"{clock}.csv"), leader=partner, dt=0.01, clock=clock)
        rows[clock] = rows_of(tmp_path / f"{clock}.csv")
    # what the node publishes for the same poses at the same times, to the last bit
    model = load_model(hand["model"])
    model.set_clock_source("partner")
    t, leader = jobs.rollout_grid(model, read_source(partner), 0.01, None)
    model.reset(t[0], leader_pose=leader[0])
    stepped = np.array([model.step(float(tk), leader[k])[0].copy() for k, tk in enumerate(t)])
    np.testing.assert_array_equal(rows["partner"][:, 0], t)
    np.testing.assert_array_equal(rows["partner"][:, 1:8], stepped)
    # half way through the slow partner's move the partner-clocked follower is half way, the timed one arrived
    demo_local = to_frame(hand["lead"], hand["fol"])
    local = {c: to_frame(slow[200], r[200, 1:8]) for c, r in rows.items()}
    assert np.linalg.norm(local["partner"][:3] - demo_local[100, :3]) < 0.01
    assert np.linalg.norm(local["time"][:3] - demo_local[-1, :3]) < 1e-3
    for r in rows.values():  # both meet the partner at the end
        assert np.linalg.norm(to_frame(slow[-1], r[-1, 1:8])[:3] - demo_local[-1, :3]) < 1e-3


def test_the_rollout_grid_and_the_follower_start_pose(hand):
    model = load_model(hand["model"])
    t, leader = jobs.rollout_grid(model, None, 0.01, None)
    assert leader is None and t[0] == 0.0 and t.size == 241  # from 0 over the natural 2 s plus a fifth
    np.testing.assert_allclose(np.diff(t), 0.01, rtol=0, atol=1e-15)
    obs_t, obs = hand["t"] + 50.0, hand["lead"]
    t, leader = jobs.rollout_grid(model, (obs_t, obs), 0.03, None)
    assert t[0] == 50.0 and abs((t[-1] - t[0]) - 2.0) <= 0.03 / 2  # over the partner's 2 s, to a step
    np.testing.assert_allclose(np.diff(t), 0.03, rtol=0, atol=1e-12)
    np.testing.assert_allclose(leader[:67], obs[::3], rtol=0, atol=1e-12)  # the stamps coincide every 3rd
    np.testing.assert_allclose(leader[t >= obs_t[-1]], obs[-1:], rtol=0, atol=1e-12)  # held after its last
    # a start position keeps the demonstrated start orientation relative to the leader, here turned 90 degrees
    turned = np.array([[0.5, 0.5, 1.0, *yaw_quat(np.pi / 2)]])
    start = jobs.follower_start_pose(model, 0.0, [0.1, 0.2, 0.3], turned)
    np.testing.assert_array_equal(start[:3], [0.1, 0.2, 0.3])
    local0 = to_frame(hand["lead"][0], hand["fol"][0])
    assert np.degrees(angle_between(start[3:], quat.multiply(turned[0, 3:], local0[3:]))) < 0.01


def test_option_bounds_hold_at_their_limits(hand, tmp_path):
    jobs.check_rollout_options(0.01, jobs.MAX_RATIO, jobs.MAX_RATIO, None)
    jobs.check_rollout_options(1.0, 1.0, None, jobs.MAX_ROLLOUT_SAMPLES - 1.0)  # exactly the most samples
    for args, words in [((0.01, math.nextafter(jobs.MAX_RATIO, math.inf), None, None), "--tfr must be at most 1000"),
                        ((0.01, 1.0, 1001.0, None), "--amplitude must be at most 1000"),
                        ((1.0, 1.0, None, float(jobs.MAX_ROLLOUT_SAMPLES)), "--duration 1e+07 s every --dt 1 s"),
                        ((0.0, 1.0, None, None), "--dt must be a finite positive number, got 0.0"),
                        ((0.01, math.nan, None, None), "--tfr must be a finite positive number, got nan"),
                        ((0.01, 1.0, -2.0, None), "--amplitude must be a finite positive number, got -2.0"),
                        ((0.01, 1.0, None, math.inf), "--duration must be a finite positive number, got inf")]:
        with pytest.raises(CCDMPError) as exc:
            jobs.check_rollout_options(*args)
        assert str(exc.value).startswith(words), (args, str(exc.value))
    # clashing options are refused before the model is read (there is none here)
    absent, out = str(tmp_path / "absent.yaml"), str(tmp_path / "o.csv")
    for kwargs, words in [({"clock": "partner"}, "--clock partner drives the clock by the observed partner"),
                          ({"leader": hand["leader"], "leader_goal": [1.0, 2.0, 3.0]}, "--leader-goal moves"),
                          ({"follower_start": [0.0, 0.0, 1001.0]}, "--follower-start: 1001 m from the world origin")]:
        with pytest.raises(CCDMPError, match="^" + words):
            jobs.rollout_to_file(absent, out, **kwargs)
    assert not os.path.exists(out)
