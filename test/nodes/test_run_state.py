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

"""The ccdmp node's run bookkeeping without rclpy: state text, counters, diagnostics, model loading, planned runs."""

import copy
from types import SimpleNamespace

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.follower_run import RunState, RunStats, state_text
from ccdmp_ros.core.limits import LimitHits
from ccdmp_ros.nodes.run_state import diagnostic_status, leader_from_topic, load_run_model, MAX_PLAN_POINTS, plan_run
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, yaw_quat


@pytest.fixture(scope="module")
def model_file(tmp_path_factory):
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("run_state") / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), n_basis=30,
                       output=str(path))
    return str(path)


@pytest.fixture(scope="module")
def loaded(model_file):
    return load_run_model(model_file, "auto")


def test_state_text_names_what_a_waiting_run_waits_for():
    assert state_text(RunState.WAITING, "a leader pose on /ccdmp/leader_pose") == \
        "waiting for a leader pose on /ccdmp/leader_pose"
    assert state_text(RunState.WAITING) == "waiting"
    # the other states' reasons go to the diagnostics and the log, not the state topic
    assert state_text(RunState.PAUSED, "leader stale") == "paused"
    assert [state_text(s) for s in RunState][:5] == ["idle", "waiting", "running", "paused", "stopped"]
    # the robot in the loop: holding says how far behind, aborted why; reached is the result
    assert state_text(RunState.HOLDING, "robot 120 mm behind") == "holding (robot 120 mm behind)"
    why = "the robot is 312 mm from its goal"
    assert state_text(RunState.ABORTED, why) == f"aborted: {why}"
    assert state_text(RunState.REACHED, "within 4 mm") == "reached"


def test_overrun_report_counts_since_the_last_report_and_the_window_resets_only_the_maxima():
    stats = RunStats(ticks=500, overruns=3, late_ticks=1)
    before = stats.copy()
    stats.ticks += 100
    assert stats.overrun_report(before, 100.0) is None  # ticks alone are nothing to warn about
    stats.overruns += 2
    stats.late_ticks += 4
    stats.max_callback_s = 0.01234
    stats.max_gap_s = 0.0456
    assert before.overruns == 3 and before.ticks == 500  # the copy kept the counters at the report
    assert stats.overrun_report(before, 100.0) == (
        "control loop at 100 Hz: 2 overruns (longest callback 12.34 ms), "
        "4 late ticks (longest gap 45.6 ms) since the last report")
    stats.start_report_window()
    assert (stats.max_callback_s, stats.max_gap_s) == (0.0, 0.0)
    assert (stats.ticks, stats.overruns, stats.late_ticks) == (600, 5, 5)


def test_diagnostics_are_ok_with_the_rates_over_the_report_interval():
    before = RunStats(ticks=1000, goals=990)
    stats = RunStats(ticks=1200, goals=1190, dropped_leader=0)
    hits = LimitHits(linear_speed=7)
    level, message, values = diagnostic_status(RunState.RUNNING, None, stats, before, 2.0, 100.0, 0.012345,
                                               hits, hits.copy(), "/m/handover.yaml")
    assert (level, message) == ("ok", "running")
    assert values["tick_rate_hz"] == 100.0 and values["goal_rate_hz"] == 100.0
    assert values["leader_age_s"] == 0.0123 and values["model"] == "/m/handover.yaml"
    assert values["limited_linear_speed"] == 0 and values["limited_total"] == 7  # total: since the start


def test_diagnostics_warn_with_every_problem_named_in_order():
    before = RunStats(late_ticks=1, overruns=1, dropped_leader=2)
    stats = RunStats(late_ticks=3, overruns=2, dropped_leader=5, max_gap_s=0.0312)
    hits_before = LimitHits(linear_speed=1, angular_speed=1)
    hits = LimitHits(linear_speed=3, linear_acceleration=1, angular_speed=1)
    level, message, values = diagnostic_status(RunState.PAUSED, "leader stale for 0.6 s", stats, before, 1.0,
                                               100.0, None, hits, hits_before, None)
    assert level == "warn"
    assert message == "no model loaded; leader stale for 0.6 s; 2 late ticks, 1 overruns; goal limited on 3 ticks"
    assert values["state"] == "paused" and values["reason"] == "leader stale for 0.6 s"
    assert values["model"] == "none" and values["leader_age_s"] == "none"
    assert (values["late_ticks"], values["overruns"], values["dropped_leader_poses"]) == (2, 1, 3)
    assert values["longest_gap_ms"] == 31.2
    assert (values["limited_linear_speed"], values["limited_linear_acceleration"],
            values["limited_angular_speed"]) == (2, 1, 0)


def test_the_leader_comes_from_where_the_source_and_model_say_or_the_load_is_refused(model_file, loaded):
    for source, observed, expect in (("topic", False, True), ("topic", True, True), ("model", False, False),
                                     ("auto", True, True), ("auto", False, False)):
        assert leader_from_topic(SimpleNamespace(leader_is_observed=observed), source) is expect, source
    model, from_topic = loaded
    assert model.leader_is_observed and from_topic is True  # learned with a partner's hand: "auto" is the topic
    with pytest.raises(CCDMPError, match=r"^leader_source is 'model' but this model's leader is an observed agent"):
        load_run_model(model_file, "model")
    with pytest.raises(CCDMPError) as err:
        load_run_model(model_file + ".missing", "auto")
    assert str(err.value) == f"{model_file}.missing: cannot read the model (No such file or directory)"


def test_the_planned_run_starts_at_the_robot_and_meets_the_held_leader(loaded):
    model = copy.deepcopy(loaded[0])
    _, _, follower = handover_demo()
    start = follower[0] + np.array([0.05, -0.02, 0.0, 0.0, 0.0, 0.0, 0.0])
    leader = np.concatenate([[0.5, 0.2, 1.0], yaw_quat(np.radians(45))])
    t, plan = plan_run(model, follower_start=start, leader_pose=leader)
    np.testing.assert_allclose(t, 0.02 * np.arange(101), atol=1e-12)  # the natural 2 s at the 20 ms default
    np.testing.assert_allclose(plan[0], start, atol=1e-12)
    end = compose(leader, HANDOVER_OFFSET)
    assert np.linalg.norm(plan[-1, :3] - end[:3]) < 1e-3
    assert np.degrees(2 * np.arccos(min(1.0, abs(float(np.dot(plan[-1, 3:], end[3:])))))) < 0.1


@pytest.mark.parametrize("ratio,n,last_t", [(0.5, 201, 4.0), (2.0, 101, 2.0), (0.05, MAX_PLAN_POINTS, 40.0)])
def test_a_slower_follower_plans_longer_and_a_long_motion_is_spread_over_the_most_points(loaded, ratio, n, last_t):
    _, natural = plan_run(copy.deepcopy(loaded[0]))
    t, plan = plan_run(copy.deepcopy(loaded[0]), ratio=ratio)
    assert t.shape == (n,) and plan.shape == (n, 7)
    assert t[-1] == pytest.approx(last_t, abs=1e-9)
    np.testing.assert_allclose(np.diff(t), t[1] - t[0], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(plan[:, 3:], axis=1), 1.0, atol=1e-12)
    assert np.linalg.norm(plan[-1, :3] - natural[-1, :3]) < 1e-3  # slower or faster, it arrives by the end


def test_a_long_plan_never_has_more_than_max_plan_points(loaded):
    model = copy.deepcopy(loaded[0])
    duration = model.natural_duration() / 0.0795
    t, plan = plan_run(model, ratio=0.0795)
    assert len(plan) <= MAX_PLAN_POINTS
    assert t[-1] <= duration + 1e-9
