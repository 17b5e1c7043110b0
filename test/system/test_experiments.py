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
The experiments of issue 6 (``ccdmp experiments``): each claim asserted with a margin.

The tests call each experiment's ``compute()`` (the numbers, no figure) once per module and
assert what the paper claims, with the criteria the results page states. The nodes experiment
runs the real ``leader_tracker`` and ``ccdmp_node`` over localhost DDS on its own domain.
"""
import json
import os
import subprocess
import sys
import tempfile

import numpy as np
import pytest

from ccdmp_ros import cli
from ccdmp_ros.core.baseline import OriginalDMP
from ccdmp_ros.experiments import (balls, decomposition, demos, docking, goal3d, handover, metrics, nodes, surface,
                                   wiping)


pytestmark = pytest.mark.slow


@pytest.fixture(scope="module")
def hand():
    return handover.compute()["cases"]


@pytest.fixture(scope="module")
def dock():
    return {x["angle_deg"]: x for x in docking.compute()["rows"]}


@pytest.fixture(scope="module")
def g3d():
    return {x["goal"]: x for x in goal3d.compute()["rows"]}


@pytest.fixture(scope="module")
def wipe():
    r = wiping.compute()
    return {x["setting"]: x for x in r["rows"]}, r["true_cycles"]


@pytest.fixture(scope="module")
def node_run(tmp_path_factory, module_domain):
    mp = pytest.MonkeyPatch()
    mp.setenv("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    mp.setenv("ROS_DOMAIN_ID", str(module_domain))
    mp.setenv("ROS_LOG_DIR", tempfile.mkdtemp(prefix="ccdmp-test-log-"))
    mp.delenv("ROS_LOCALHOST_ONLY", raising=False)
    try:
        yield nodes.compute(tmp_path_factory.mktemp("nodes"))["row"]
    finally:
        mp.undo()


# --- 1. handover, Fig. 4 ---------------------------------------------------------------------------

def test_handover_rotation_scaling_ties_on_the_static_goal(hand):
    """
    A straight minimum-jerk demonstration and a still goal: a start->goal mapping draws the desired path (~1 mm).

    The rotation-scaled CCDMP and both DMPs, a tie.
    """
    rmse = {m: hand["static"][m]["rmse_m"] for m in ("ccdmp_rotation", "eq10", "original")}
    assert max(rmse.values()) < 2e-3, rmse


@pytest.mark.parametrize("case", ["moving", "new_start", "exchanged"])
def test_handover_rotation_scaling_is_closer_to_the_desired_path_with_a_moving_goal(hand, case):
    c = hand[case]
    for base in ("eq10", "original"):
        assert c["ccdmp_rotation"]["rmse_m"] <= 0.85 * c[base]["rmse_m"], (case, base, c)


def test_handover_approach_scaling_is_closer_only_where_the_start_lies_in_the_demonstrated_direction(hand):
    """
    The default scaling turns onto the demonstrated direction in the hand's frame.

    From a start in about that direction (cases 2, 4) it is closer than the original DMP, from a start in another
    direction (cases 1, 3) the turn is a detour and it loses to both DMPs, and to Eq. 10 in case 4 as well; only case 2
    beats Eq. 10.
    """
    v = handover.verdicts(hand)["ccdmp"]
    assert v["original"] == {"static": "loses", "moving": "closer", "new_start": "loses", "exchanged": "closer"}, v
    assert v["eq10"] == {"static": "loses", "moving": "closer", "new_start": "loses", "exchanged": "loses"}, v
    for case in ("static", "new_start"):   # a detour by more than 2 cm RMSE, not noise
        c = hand[case]
        assert c["ccdmp"]["rmse_m"] > c["ccdmp_rotation"]["rmse_m"] + 0.02, (case, c)


def test_handover_approach_scaling_arrives_along_the_demonstrated_direction(hand):
    """
    The other side of the trade-off, in the hand's frame.

    The default scaling arrives within 10 deg of the demonstrated approach in every case, the rotation scaling from
    wherever the robot started (cases 1 and 3: more than 15 deg off).
    """
    for case, c in hand.items():
        assert c["ccdmp"]["approach_angle_deg"] is not None and c["ccdmp"]["approach_angle_deg"] <= 10.0, (case, c)
    for case in ("static", "new_start"):
        assert hand[case]["ccdmp_rotation"]["approach_angle_deg"] > 15.0, hand[case]


@pytest.mark.parametrize("method", sorted(handover.CCDMPS))
def test_handover_ccdmp_reaches_the_goal_in_every_case(hand, method):
    for case, c in hand.items():
        assert c[method]["final_distance_m"] < 1e-3, (case, c[method])
        assert c[method]["time_within_1cm_s"] is not None and c[method]["time_within_1cm_s"] <= 2.0, (case, c)


def test_handover_fast_partner_is_reached_by_both_ccdmps_not_by_the_original_dmp(hand):
    c = hand["fast"]
    assert c["original"]["time_within_1cm_s"] is None and c["original"]["final_distance_m"] > 0.05, c
    assert c["eq10"]["final_distance_m"] > 5e-3, c          # it trails a swaying partner
    for m in handover.CCDMPS:                               # early, and follows it to the end
        assert c[m]["time_within_1cm_s"] is not None and c[m]["time_within_1cm_s"] <= 2.0, (m, c)
        assert c[m]["final_distance_m"] < 1e-3, (m, c)


def test_handover_eq10_ties_with_a_constant_velocity_partner(hand):
    """Its goal-velocity term tracks a ramp without a steady error: stated as a tie."""
    assert hand["fast_steady"]["eq10"]["final_distance_m"] < 1e-3, hand["fast_steady"]


def test_handover_verdict_criterion():
    """closer: at most 85 % of the other's RMSE; loses: the other at most 85 % of ours; else, or within 2 mm, a tie."""
    assert handover.verdict(0.010, 0.020) == "closer" and handover.verdict(0.020, 0.010) == "loses"
    assert handover.verdict(0.0105, 0.0100) == "tie" and handover.verdict(0.0009, 0.0025) == "tie"
    assert handover.verdict(0.050, 0.070) == "closer" and handover.verdict(0.060, 0.050) == "loses"


def test_original_dmp_is_ijspeerts_formulation():
    """
    A straight demonstration generalises to a straight minimum-jerk path for any still goal.

    That is the (g - y0) scale; a goal moving at constant speed is trailed by D tau v / K (no
    goal-velocity term).
    """
    t = np.linspace(0.0, 2.0, 401)
    y = demos.min_jerk_path(t, [0.0, 0.0, 0.0], [0.4, 0.2, 0.1], 2.0)
    still = np.tile([0.5, 0.2, 0.1, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
    dmp = OriginalDMP.fit(t, y, still)
    t2 = np.linspace(0.0, 6.0, 1201)
    goal = np.array([-0.3, 0.5, 0.2])
    lead = np.tile(np.r_[goal - dmp.local_goal, 0.0, 0.0, 0.0, 1.0], (t2.size, 1))
    out = dmp.rollout(t2, lead, start=[0.1, 0.1, 0.0])
    want = demos.min_jerk_path(t2, [0.1, 0.1, 0.0], goal, 2.0)
    assert np.max(metrics.distances(out, want)) < 1e-3
    v = 0.05
    lead[:, 0] += v * t2
    out = dmp.rollout(t2, lead, start=[0.1, 0.1, 0.0])
    lag = dmp.goals(lead)[-1, 0] - out[-1, 0]
    d = dmp.dmp
    assert lag == pytest.approx(d.D * d.duration * v / d.K, rel=0.05)


# --- 2. docking, Fig. 5 ----------------------------------------------------------------------------

def test_docking_ccdmp_approaches_from_the_palm_side_for_turns_up_to_90_degrees(dock):
    """
    With the follower's default scaling ("approach") the robot docks from the palm's side up to 90 degrees.

    That scaling turns onto the demonstrated direction in the hand's frame over the first 30 % of the motion.
    """
    for angle, x in dock.items():
        if angle <= 90:
            assert x["ccdmp"]["approach_angle_deg"] is not None and x["ccdmp"]["approach_angle_deg"] <= 20.0, x


def test_docking_rotation_scaling_comes_from_where_the_robot_started(dock):
    """
    The contrast: the rotation scaling docks off the palm's side, as the DMPs do.

    The rotation scaling keeps the start's direction, so it docks off the palm's side by about the turn (more than 20
    deg from 60 deg on), as the DMPs do.
    """
    for angle, x in dock.items():
        if angle >= 60:
            assert x["ccdmp_rotation"]["approach_angle_deg"] > 20.0, x
            assert x["ccdmp_rotation"]["approach_angle_deg"] > x["ccdmp"]["approach_angle_deg"] + 30.0, x


def test_docking_dmps_do_not_see_the_turn(dock):
    for angle, x in dock.items():
        if angle >= 60:
            for m in ("eq10", "original"):
                assert x[m]["approach_angle_deg"] is None or x[m]["approach_angle_deg"] > 20.0, (m, x)


def test_docking_ccdmp_reaches_the_handover_position_at_every_turn(dock):
    for angle, x in dock.items():
        assert x["ccdmp"]["final_position_error_m"] < 3e-3, x


def test_docking_ccdmp_reaches_the_handover_orientation_at_every_turn(dock):
    for angle, x in dock.items():
        assert x["ccdmp"]["final_orientation_error_deg"] < 1.0, (angle, x["ccdmp"])


def test_approach_direction_metric():
    """The definition: from the first point within 30 % of the demonstrated distance, to the goal."""
    s = np.linspace(0.0, 1.0, 1001)
    path = np.stack([1.0 - s, 0.5 * (1.0 - s) ** 3, 0 * s], axis=1)
    d = metrics.approach_direction(path, [0.0, 0.0, 0.0], demo_distance=np.hypot(1.0, 0.5))
    first = path[np.flatnonzero(np.linalg.norm(path, axis=1) <= 0.3 * np.hypot(1.0, 0.5))[0]]
    assert np.allclose(d, -first / np.linalg.norm(first))
    assert metrics.approach_direction(path[:100], [0.0, 0.0, 0.0], 1.0) is None


# --- 3. goal changed in 3-D, Fig. 2 -----------------------------------------------------------------

def test_goal3d_start_as_leader_and_frame_independent_scaling_keep_the_shape_and_agree(g3d):
    for goal, x in g3d.items():
        for m in ("rotation", "start_leader"):
            assert x[m]["shape_error"] < 0.01, (goal, m, x)
            assert x[m]["final_distance_m"] < 1e-3, (goal, m, x)
        assert x["leader_vs_rotation_max_m"] < 3e-3, x


def test_goal3d_per_axis_scaling_distorts_the_shape(g3d):
    assert sum(x["per_axis"]["shape_error"] > 0.05 for x in g3d.values()) >= 2, g3d


# --- 4. wiping, Fig. 6 -------------------------------------------------------------------------------

def test_wiping_temporal_factor_ratio_scales_the_cycles(wipe):
    rows, _ = wipe
    assert rows["TFR 0.5"]["cycle_ratio"] == pytest.approx(0.5, rel=0.02)
    assert rows["TFR 3"]["cycle_ratio"] == pytest.approx(3.0, rel=0.02)


def test_wiping_amplitude_triples_and_a_new_goal_keeps_the_pattern(wipe):
    rows, _ = wipe
    assert rows["amplitude x3"]["amplitude_ratio"] == pytest.approx(3.0, rel=0.02)
    assert rows["new goal"]["leader_final_distance_m"] < 1e-3
    assert rows["new goal"]["amplitude_ratio"] == pytest.approx(1.0, rel=0.02)
    assert rows["new goal"]["cycle_ratio"] == pytest.approx(1.0, rel=0.02)


def test_wiping_reproduction_draws_the_demonstrated_cycles(wipe):
    rows, true_cycles = wipe
    assert rows["reproduction"]["rmse_to_demo_m"] < 2e-3
    assert rows["reproduction"]["cycles"] == pytest.approx(true_cycles, rel=0.02)


def test_cycle_count_is_fractional():
    t = np.linspace(0.0, 10.0, 5001)
    assert metrics.cycle_count(t, np.sin(2 * np.pi * 0.66 * t + 0.3)) == pytest.approx(6.6, rel=2e-3)


# --- 5. moving surface, Fig. 7, and the chain -------------------------------------------------------

def test_surface_pattern_seen_from_the_moving_surface_is_the_learned_one():
    r = surface.compute()
    f, c = r["fig7"], r["chain"]
    assert f["rmse_to_demo_m"] < 1e-3, f
    assert f["radius_m"] == pytest.approx(surface.RADIUS_M, rel=0.02)
    assert f["max_height_m"] < 1e-3 and f["on_rectangle"], f
    assert c["vs_learned_max_m"] < 1e-9, c
    assert c["vs_demo_rmse_m"] < 2e-3 and c["max_height_m"] < 1e-3, c
    assert c["in_path_frame"]["rmse_to_demo_m"] < 1e-3, c


# --- 6. decomposition, Figs. 3 and 8 ------------------------------------------------------------------

@pytest.fixture(scope="module")
def dec():
    return decomposition.compute()["rows"]


def test_decomposition_constant_frequency(dec):
    const = dec[0]
    assert "error" not in const, const
    assert const["frequency_error_pct"] < 0.2, const
    assert abs(const["window"] - const["samples"] / (const["true_frequency_hz"] * decomposition.DEMO_S)) <= 1.5
    assert max(const["discrete_rmse_m"], const["periodic_rmse_m"]) < 2e-3, const
    assert const["reproduction_rmse_m"] < 2e-3, const


def test_decomposition_drifting_frequency(dec):
    drift = dec[1]
    assert "error" not in drift, drift
    assert drift["frequency_error_pct"] < 1.0, drift
    assert max(drift["discrete_rmse_m"], drift["periodic_rmse_m"]) < 5e-3, drift
    assert drift["reproduction_rmse_m"] < 5e-3, drift     # the tempo must be followed, not only the mean


# --- 7. balls, Figs. 1 and 9 -------------------------------------------------------------------------------

def test_balls_one_model_wipes_every_size_at_its_surface():
    for x in balls.compute()["rows"]:
        assert x["pattern_max_distance_m"] <= x["flat_pattern_bound_m"] + 2e-3, x
        assert x["centre_max_distance_m"] < 1.5e-3, x
        assert x["normal_max_error_deg"] < 2.0, x


# --- 8. through the real nodes --------------------------------------------------------------------------

def test_partner_clock_keeps_phase_and_arrival_where_the_time_clock_does_not():
    """Stirring at 0.7x and 1.3x: within 0.05 cycles; handover at 0.7x and 1.3x: arrival within 10 %."""
    from ccdmp_ros.experiments import partner_clock

    r = partner_clock.compute()
    failed = [c for c in partner_clock.claims(r) if not c["holds"]]
    assert not failed, failed


@pytest.mark.dds
def test_nodes_over_dds_match_the_offline_rollout(node_run):
    x = node_run
    why = json.dumps(x)  # all of it: the node's input age tells a stalled stream from a wrong step
    assert x["local_max_error_m"] < 1e-4, why
    assert x["global_p99_error_m"] <= x["tolerance_m"], why
    assert x["global_max_error_m"] <= x["tolerance_for_input_age_m"], why  # right for the input it had
    assert x["tolerance_m"] < 1e-2, why                    # the stated tolerance stays tight
    assert x["final_error_m"] < 1e-3, why
    assert x["rate_hz"] == pytest.approx(nodes.RATE_HZ, rel=0.1)
    assert x["duration_s"] > nodes.MOTION_S, why           # the whole motion was seen


# --- the command line and the package's boundaries ---------------------------------------------------

def test_cli_runs_a_subset_and_writes_the_page(tmp_path, capsys):
    out = tmp_path / "exp"
    assert cli.main(["experiments", "--out", str(out), "--only", "wiping", "goal3d"]) == 0
    printed = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert printed["experiments"] == ["goal3d", "wiping"]
    doc = json.loads((out / "results.json").read_text())
    assert [r["name"] for r in doc["experiments"]] == ["goal3d", "wiping"]
    page = (tmp_path / "exp.md").read_text()
    for name in ("goal3d.png", "wiping.png"):
        assert f"](exp/{name})" in page
        assert 10_000 < (out / name).stat().st_size < 200_000
    table = (out / "results.md").read_text()
    assert "| 1 | A goal changed in 3-D |" in table and "| 2 | Wiping" in table


def test_cli_refuses_an_unknown_experiment_with_status_2(tmp_path, capsys):
    assert cli.main(["experiments", "--out", str(tmp_path / "x"), "--only", "wiping", "nope"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "nope" in err[0] and "handover" in err[0]
    assert not (tmp_path / "x").exists()


def test_core_never_imports_the_experiments_and_they_import_matplotlib_lazily():
    code = ("import sys, ccdmp_ros.core.ccdmp, ccdmp_ros.core.learning, ccdmp_ros.core.baseline, ccdmp_ros.cli, "
            "ccdmp_ros.io.jobs\n"
            "assert not [m for m in sys.modules if m.startswith('ccdmp_ros.experiments')]\n"
            "import ccdmp_ros.experiments.handover, ccdmp_ros.experiments.nodes, ccdmp_ros.experiments.balls\n"
            "assert 'matplotlib' not in sys.modules and 'rclpy' not in sys.modules\n")
    subprocess.run([sys.executable, "-c", code], check=True, env={**os.environ, "PYTHONDONTWRITEBYTECODE": "1"})
