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
The paths the paper promises (Sec.

III-A, IV-A, Fig. 5), measured: the side the follower docks from, no surprise motion near the goal, leaders that turn
more than half a turn, run-time changes without velocity steps, and the learning options a user needs.
"""
import json
import os

import numpy as np
import pytest
import yaml

from ccdmp_ros.cli import main
from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import RATIO_RAMP_S
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.trajectory import derivatives

HANDOVER_LOCAL = np.array([0.08, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])  # 8 cm in front of the palm, facing it


def min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def yaw_quat(yaw):
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


def compose(frame, local):
    return np.concatenate([frame[..., :3] + quat.rotate(frame[..., 3:], local[..., :3]),
                           quat.multiply(frame[..., 3:], local[..., 3:])], axis=-1)


def to_local(frame, pose):
    inv = quat.conjugate(frame[..., 3:])
    return np.concatenate([quat.rotate(inv, pose[..., :3] - frame[..., :3]),
                           quat.multiply(inv, pose[..., 3:])], axis=-1)


def angle_deg(a, b):
    """Rotation angles (degrees) between unit quaternions (..., 4)."""
    rel = quat.multiply(quat.conjugate(a), b)
    return np.degrees(2.0 * np.arctan2(np.linalg.norm(rel[..., :3], axis=-1), np.abs(rel[..., 3])))


def handover(T=3.0, fs=100):
    """
    Return a handover: the partner's hand moves and turns to the meeting point (x: the palm's normal).

    The robot's hand goes straight from its start to 8 cm in front of the palm, i.e. it enters the palm from its front.
    """
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = min_jerk(t / T)
    p0, p1 = np.array([1.05, 0.35, 0.95]), np.array([0.65, 0.05, 1.05])
    hand = np.hstack([p0 + s[:, None] * (p1 - p0), yaw_quat(np.radians(195.0) - s * np.radians(25.0))])
    start = np.array([0.25, -0.15, 0.85, 0.0, 0.0, 0.0, 1.0])
    end = compose(hand[-1], HANDOVER_LOCAL)
    robot = np.hstack([start[:3] + s[:, None] * (end[:3] - start[:3]),
                       quat.slerp(s, np.array([0.0, 1.0]), np.vstack([start[3:], end[3:]]))])
    return t, hand, robot


@pytest.fixture(scope="module")
def handover_model():
    t, hand, robot = handover()
    model, report = learn_ccdmp("discrete-discrete", (t, robot), leader=(t, hand))
    return model, report, (t, hand, robot)


def approach_direction(local, fraction=0.3):
    """
    Return the unit vector, in the hand's frame, of the follower's last approach.

    From where its local path first comes within ``fraction`` of its start-goal distance of the local goal, to the goal.
    """
    goal = local[-1, :3]
    d = np.linalg.norm(local[:, :3] - goal, axis=1)
    k = np.flatnonzero(d <= fraction * np.linalg.norm(local[0, :3] - goal))[0]
    v = goal - local[k, :3]
    return v / np.linalg.norm(v)


def turned(hand, degrees):
    """Return the same hand motion, turned about the vertical through the hand."""
    return np.hstack([hand[:, :3], quat.multiply(yaw_quat(np.radians(degrees))[None], hand[:, 3:])])


def run_docking(model, hand, robot_start, T=3.0):
    tt = np.linspace(0.0, 1.5 * T, 451)
    lead = np.vstack([hand, np.repeat(hand[-1:], tt.size - len(hand), axis=0)])
    follower, _, _ = model.rollout(tt, leader_poses=lead, follower_start=robot_start)
    return to_local(lead, follower), follower, lead


# --- item 1: docking from the demonstrated side ------------------------------------------------

@pytest.mark.parametrize("degrees", [45, 90])
def test_docks_from_the_demonstrated_side_with_the_robot_at_its_real_start(handover_model, degrees):
    """
    Fig.

    5: the partner's hand turned, the robot starting where it really is (its demonstrated global pose, as
    follower_state_topic gives it): the last part of the approach, seen from the hand, comes from the demonstrated side.
    The world-frame rotation scaling turned it away by 50-95 degrees (checked below, so this test can tell the two
    apart).
    """
    model, _, (t, hand, robot) = handover_model
    demo_dir = approach_direction(to_local(hand, robot))
    local, follower, lead = run_docking(model, turned(hand, degrees), robot[0])
    err = np.degrees(np.arccos(np.clip(approach_direction(local) @ demo_dir, -1.0, 1.0)))
    assert err < 20.0, f"hand turned {degrees} deg: approach {err:.1f} deg off the demonstrated side"
    final = compose(lead[-1], HANDOVER_LOCAL)
    assert np.linalg.norm(follower[-1, :3] - final[:3]) < 1e-3
    assert angle_deg(follower[-1, 3:], final[3:]) < 0.5
    # the leader keeps the frame-independent scaling; the follower's is the approach one
    assert model.levels[0].primitive.primitive.scaling_mode == "rotation"
    assert model.levels[1].primitive.primitive.scaling_mode == "approach"
    # the world-frame rotation scaling is what failed here
    rot, _ = learn_ccdmp("discrete-discrete", (t, robot), leader=(t, hand), follower_scaling="rotation")
    local_rot, _, _ = run_docking(rot, turned(hand, degrees), robot[0])
    err_rot = np.degrees(np.arccos(np.clip(approach_direction(local_rot) @ demo_dir, -1.0, 1.0)))
    assert err_rot > 40.0, err_rot


# --- item 2: no surprise motion near the goal ------------------------------------------------------

def near_goal_start(hand0, offset_m=0.0, offset_deg=0.0):
    local = HANDOVER_LOCAL.copy()
    local[0] += offset_m
    local[3:] = quat.multiply(local[3:], quat.exp(np.array([np.radians(offset_deg), 0.0, 0.0])))
    return compose(hand0, local)


@pytest.mark.parametrize("offset_m, offset_deg", [(0.0, 0.0), (1e-6, 0.0), (1e-3, 0.0), (1e-3, 1.0), (0.0, 1.0)])
def test_follower_started_at_or_near_its_goal_stays_put(handover_model, offset_m, offset_deg):
    """
    Sec.

    III-A: the scaling matrix "avoids unexpected movement". Started at its local goal (or within 1 mm and 1 degree) the
    follower moved 0.25-0.3 m and turned 65 degrees away and back.
    """
    model, _, (_, hand, _) = handover_model
    local, _, _ = run_docking(model, hand, near_goal_start(hand[0], offset_m, offset_deg))
    moved = np.linalg.norm(local[:, :3] - HANDOVER_LOCAL[:3], axis=1).max()
    turn = angle_deg(local[:, 3:], np.broadcast_to(HANDOVER_LOCAL[3:], (len(local), 4))).max()
    assert moved < 5e-3, f"moved {moved * 1000:.1f} mm from its goal"
    assert turn < 3.0, f"turned {turn:.1f} degrees from its goal"


def test_path_is_continuous_in_the_start(handover_model):
    model, _, (_, hand, _) = handover_model
    at, _, _ = run_docking(model, hand, near_goal_start(hand[0]))
    near, _, _ = run_docking(model, hand, near_goal_start(hand[0], 1e-6))
    assert np.linalg.norm(at[:, :3] - near[:, :3], axis=1).max() < 1e-4
    assert angle_deg(at[:, 3:], near[:, 3:]).max() < 0.01


@pytest.mark.parametrize("mode", ["approach", "rotation", "uniform", "per-axis"])
def test_world_frame_primitive_started_at_its_goal_stays_put(mode):
    """The same holds for a leader primitive (rotation scaling) started at its goal: S -> 0."""
    t = np.linspace(0.0, 2.0, 401)
    y = np.array([0.1, 0.2, 0.3]) + np.outer(min_jerk(t / 2.0), [0.4, -0.3, 0.2])
    dy, ddy = derivatives(y, t[1] - t[0])
    d = DiscreteDMP.fit(t, y, dy, ddy, n_basis=30, scaling=mode)
    paths = []
    for offset in (0.0, 1e-6):
        d.reset(0.0, y[-1] + offset)
        Y, _ = d.rollout(np.linspace(0.0, 3.0, 301))
        paths.append(Y)
        assert np.linalg.norm(Y - y[-1], axis=1).max() < 5e-3
    assert np.abs(paths[0] - paths[1]).max() < 1e-4


# --- item 3: leaders that turn by more than half a turn -------------------------------------------

def turning_demo(total_deg, T=4.0, fs=100):
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = min_jerk(t / T)
    lead = np.hstack([np.column_stack([0.5 + 0.1 * s, 0.2 * s, 0.3 + 0 * s]), yaw_quat(np.radians(total_deg) * s)])
    local = np.hstack([np.column_stack([0.3 - 0.2 * s, 0.1 * np.sin(np.pi * s), 0.05 + 0 * s]),
                       yaw_quat(np.radians(30.0) * (1 - s))])
    return t, lead, compose(lead, local)


@pytest.mark.parametrize("total_deg", [190, 270, 300])
def test_a_leader_turning_more_than_half_a_turn_is_reproduced(total_deg):
    """
    A turntable or a partner turning 190-300 degrees.

    The log map alone learned the turn the other way round (170 degrees off, the follower 0.5 m off) while the report
    said 0.0 mm.
    """
    t, lead, fol = turning_demo(total_deg)
    model, report = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead))
    pp = model.levels[0].primitive
    pp.start()
    rep_lead, _ = pp.rollout_progress(np.linspace(0.0, 1.0, t.size))
    assert angle_deg(rep_lead[:, 3:], lead[:, 3:]).max() < 5.0
    # with the leader primitive generating the leader (no observation), the follower is right too
    leader_off = model.levels[0]
    leader_off.observed = False
    try:
        f, _, _ = model.rollout(t)
    finally:
        leader_off.observed = True
    assert np.linalg.norm(f[:, :3] - fol[:, :3], axis=1).max() < 2e-3
    # the report measures the leader primitive, not the observed poses it was given
    assert 0.0 < report["leader_orientation_rmse_deg"] < 1.0
    assert report["leader_rmse_m"] > 0.0 and report["follower_orientation_rmse_deg"] < 1.0


def test_full_turns_are_refused_with_one_line():
    """
    At a full turn the rotation vector is singular: refused, never learned wrong.

    A noisy pass through 360 degrees has no continuous representation (measured: 29 degrees RMSE).
    """
    t, lead, fol = turning_demo(720)
    rng = np.random.default_rng(1)
    lead[:, 3:] = quat.multiply(quat.exp(rng.normal(0.0, np.radians(0.3), (t.size, 3))), lead[:, 3:])
    with pytest.raises(CCDMPError, match="turns by 72[0-9] degrees.*up to 330") as e:
        learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead))
    assert "\n" not in str(e.value)


def test_a_model_that_does_not_reproduce_its_demonstration_is_refused():
    """Never a silently wrong model: a 6 Hz zig-zag is beyond 8 kernels over 3 s."""
    t, hand, robot = handover()
    zig = robot.copy()
    zig[:, 2] += 0.3 * np.sin(2 * np.pi * 6.0 * t) * np.sin(np.pi * t / t[-1])
    with pytest.raises(CCDMPError, match="reproduces the demonstration only within"):
        learn_ccdmp("discrete-discrete", (t, zig), leader=(t, hand), n_basis=8)


# --- item 6: run-time changes ------------------------------------------------------------------------

def test_temporal_factor_ratio_change_keeps_the_velocity_continuous(handover_model):
    """
    TFR 1 -> 3 in the middle of the motion stepped the follower's velocity (0.27 -> 0.78 m/s within one 10 ms tick).

    Ramped over RATIO_RAMP_S it changes gradually and arrives at 3x.
    """
    model, _, _ = handover_model
    model.levels[0].observed = False
    try:
        model.set_temporal_factor_ratio(1.0)
        model.reset(0.0)
        v = []
        for k in range(1, 301):
            if k == 100:
                model.set_temporal_factor_ratio(3.0, 1.0)
            _, tw = model.step(k * 0.01)
            v.append(tw[:3].copy())
        speed_factor = model.clock.speed_factors[-1]
    finally:
        model.levels[0].observed = True
        model.set_temporal_factor_ratio(1.0)
    v = np.array(v)
    jumps = np.linalg.norm(np.diff(v, axis=0), axis=1)
    assert np.linalg.norm(v[98]) > 0.1, "the change must happen during the motion"
    assert jumps[95:160].max() < 0.05, f"velocity stepped by {jumps[95:160].max():.3f} m/s in one tick"
    assert speed_factor == pytest.approx(3.0)
    assert RATIO_RAMP_S > 0


def test_a_paused_run_reports_zero_velocity(handover_model):
    model, _, (_, hand, _) = handover_model
    model.reset(0.0, leader_pose=hand[0])
    for k in range(1, 60):
        _, tw = model.step(k * 0.01, hand[0])
    assert np.linalg.norm(tw[:3]) > 0.05
    model.pause(0.6)
    _, tw = model.step(0.7, hand[0])
    assert np.all(tw == 0.0), f"paused with a static leader, but the twist is {tw}"
    model.resume(0.8)
    _, tw = model.step(0.81, hand[0])
    assert np.linalg.norm(tw[:3]) > 0.05


def test_observed_leader_velocity_has_no_half_step_lag(handover_model):
    """
    The observed leader's velocity comes from its last three poses (exact for a constant acceleration, on uneven steps).

    A backward difference lagged by half a step (a h / 2).
    """
    model, _, (_, hand, _) = handover_model
    acc, alpha = np.array([0.8, -0.4, 0.2]), 1.5  # m/s^2, rad/s^2 about z
    rng = np.random.default_rng(2)
    times = 5.0 + np.cumsum(rng.uniform(0.005, 0.02, 100))

    def leader(tt):
        dt = tt - 5.0
        p = np.array([0.6, 0.0, 1.0]) + 0.5 * acc * dt * dt
        return np.concatenate([p, yaw_quat(0.5 * alpha * dt * dt)])

    model.reset(0.0, leader_pose=leader(5.0))
    model.step(4.99, leader(5.0))  # the follower's local motion is over: it sits at its goal
    errs = []
    for tt in times:
        _, tw = model.step(tt, leader(tt))
        lp = leader(tt)
        w = np.array([0.0, 0.0, alpha * (tt - 5.0)])
        r = quat.rotate(lp[3:], HANDOVER_LOCAL[:3])
        expected = np.concatenate([acc * (tt - 5.0) + np.cross(w, r), w])
        errs.append(np.abs(tw - expected).max())
    assert max(errs[2:]) < 1e-4, max(errs[2:])  # a backward difference: a h / 2 ~ 4e-3


# --- item 7: the options a user needs ----------------------------------------------------------------

def dip_demo(T=20.0, fs=100):
    """20 s with a 0.4 s dip of 5 cm in the middle (the follower's local motion)."""
    t = np.linspace(0.0, T, int(T * fs) + 1)
    s = min_jerk(t / T)
    lead = np.tile([0.5, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
    dip = 0.05 * np.exp(-0.5 * ((t - T / 2) / 0.1) ** 2)
    local = np.hstack([np.column_stack([0.3 - 0.2 * s, 0.1 * s, 0.05 - dip]), yaw_quat(0 * s)])
    return t, lead, compose(lead, local)


def dip_kept(model, t, lead):
    f, _, _ = model.rollout(t, leader_poses=lead)
    return (lead[0, 2] + 0.05 - f[:, 2].min()) / 0.05


def test_default_smoothing_keeps_a_short_dip_of_a_long_demonstration():
    """
    The derivative window was 2 % of the duration: 0.4 s on a 20 s demonstration, which lost a fifth of a 0.4 s dip.

    The default is now at most 0.1 s; the window is an option.
    """
    t, lead, fol = dip_demo()
    model, report = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=200)
    assert report["smoothing_s"] <= 0.11
    assert dip_kept(model, t, lead) > 0.93
    wide, report_wide = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=200, smoothing_s=0.4)
    assert report_wide["smoothing_s"] == pytest.approx(0.41)
    assert dip_kept(wide, t, lead) < 0.85
    with pytest.raises(CCDMPError, match="smoothing window"):
        learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), smoothing_s=float("nan"))


def write_csv(path, t, poses):
    rows = ["t,x,y,z,qx,qy,qz,qw"] + [",".join(repr(float(v)) for v in (tt, *p)) for tt, p in zip(t, poses)]
    path.write_text("\n".join(rows) + "\n")
    return str(path)


def test_learn_command_exposes_smoothing_and_scaling(tmp_path, capsys):
    t, hand, robot = handover()
    out = tmp_path / "m.yaml"
    rc = main(["learn", "--mode", "discrete-discrete", "--leader", write_csv(tmp_path / "l.csv", t, hand),
               "--follower", write_csv(tmp_path / "f.csv", t, robot), "--smoothing", "0.2",
               "--follower-scaling", "rotation", "--leader-scaling", "per-axis", "-o", str(out)])
    assert rc == 0
    result = json.loads(capsys.readouterr().out)
    assert result["smoothing_s"] == pytest.approx(0.21)
    assert {"follower_orientation_rmse_deg", "leader_rmse_m", "leader_orientation_rmse_deg"} <= set(result)
    doc = yaml.safe_load(out.read_text())
    assert doc["levels"][0]["primitive"]["scaling"] == "per-axis"
    assert doc["levels"][1]["primitive"]["scaling"] == "rotation"
    assert doc["levels"][1]["primitive"]["orientation_scaling"] == "uniform"
    with pytest.raises(SystemExit) as e:
        main(["learn", "--mode", "discrete-discrete", "--follower", str(tmp_path / "f.csv"),
              "--follower-scaling", "sideways", "-o", str(tmp_path / "x.yaml")])
    assert e.value.code == 2
    assert not os.path.exists(tmp_path / "x.yaml")


def test_a_partner_that_keeps_turning_cannot_be_a_periodic_leader():
    """
    A turntable turning on and on has no periodic orientation pattern.

    Refused with one line, while a periodic leader swinging +-120 degrees (past the log map's pi) is learned.
    """
    t = np.linspace(0.0, 8.0, 801)
    w = 2 * np.pi * 0.5 * t
    pos = np.column_stack([0.5 + 0.1 * np.sin(w), 0.1 * np.cos(w), 0.3 + 0 * w])
    local = np.tile([0.2, 0.0, 0.05, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
    local[:, 0] += 0.05 * min_jerk(t / 8.0)
    spinning = np.hstack([pos, yaw_quat(w)])
    with pytest.raises(CCDMPError, match="does not come back") as e:
        learn_ccdmp("periodic-discrete", (t, compose(spinning, local)), leader=(t, spinning))
    assert "\n" not in str(e.value)
    swinging = np.hstack([pos, yaw_quat(np.radians(120.0) * np.sin(w))])
    model, report = learn_ccdmp("periodic-discrete", (t, compose(swinging, local)), leader=(t, swinging))
    assert report["leader_orientation_rmse_deg"] < 2.0, report
