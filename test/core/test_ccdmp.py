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

"""Physical properties of the Coordinate Change DMP (Sec. III-C, IV-A/B, Fig. 6)."""
import copy
import tracemalloc

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.trajectory import derivatives

HYP = settings(max_examples=25, deadline=None)

T = 3.0
DT = 0.005
N = int(round(T / DT)) + 1


def min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def bell(s):
    s = np.clip(s, 0.0, 1.0)
    return 64.0 * s**3 * (1.0 - s) ** 3


def grid(duration=T, dt=DT):
    return np.linspace(0.0, duration, int(round(duration / dt)) + 1)


def poses_from(p, rotvec):
    return np.hstack([p, quat.exp(rotvec)])


def leader_demo(t, duration=T):
    s = t / duration
    p = np.array([0.0, 0.0, 0.0]) + np.outer(min_jerk(s), [0.4, 0.2, 0.1])
    r = np.outer(min_jerk(s), [0.2, -0.1, 0.8])
    return poses_from(p, r)


def local_discrete_demo(t, duration=T):
    """Return the follower's motion in the leader frame: a handover-like approach ending at rest."""
    s = t / duration
    a, b = np.array([0.3, -0.2, 0.15]), np.array([0.05, 0.0, 0.0])
    p = a + np.outer(min_jerk(s), b - a) + np.outer(bell(s), [0.0, 0.05, 0.05])
    r = np.outer(1.0 - min_jerk(s), [0.4, 0.1, -0.2])
    return poses_from(p, r)


FREQ = 1.0


def local_periodic_demo(t):
    w = 2 * np.pi * FREQ * t
    p = np.column_stack([0.05 * np.sin(w), 0.03 * np.sin(2 * w), 0.01 * np.cos(w)]) + [0.0, 0.0, 0.02]
    r = np.column_stack([0.1 * np.sin(w), np.zeros_like(w), 0.05 * np.cos(w)])
    return poses_from(p, r)


def fit_discrete(t, poses, n_basis=40):
    return PosePrimitive.fit("discrete", t, poses, n_basis)


def fit_periodic(t, poses, n_basis=40):
    return PosePrimitive.fit("periodic", t, poses, n_basis, frequency=FREQ)


def to_frame_all(frame, poses):
    qi = quat.conjugate(frame[:, 3:])
    return np.hstack([quat.rotate(qi, poses[:, :3] - frame[:, :3]), quat.multiply(qi, poses[:, 3:])])


def quat_dist(a, b):
    """Rotation angle between unit quaternions (n, 4)."""
    rel = quat.multiply(quat.conjugate(a), b)
    return 2.0 * np.arctan2(np.linalg.norm(rel[:, :3], axis=1), np.abs(rel[:, 3]))


def observed_model(follower_pp, duration=T):
    return CCDMP([Level(None, observed=True, demo_duration=duration), Level(follower_pp)])


def moving_leader(t, axis, angle_rate, speed, p0=(0.2, -0.1, 0.3)):
    axis = np.asarray(axis, float)
    axis = axis / np.linalg.norm(axis)
    p = np.asarray(p0) + np.outer(t, speed) + 0.05 * np.column_stack([np.sin(t), np.cos(2 * t) - 1, 0 * t])
    r = np.outer(angle_rate * t + 0.3 * np.sin(1.5 * t), axis)
    return poses_from(p, r)


IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


# --- the plain DMP as a special case ---------------------------------------------------------------

def test_static_identity_leader_gives_the_plain_dmp():
    t = grid()
    local = local_discrete_demo(t)
    model = observed_model(fit_discrete(t, local))
    follower, leader, _ = model.rollout(t, leader_poses=np.tile(IDENTITY, (t.size, 1)))
    dy, ddy = derivatives(local[:, :3], DT)
    plain = DiscreteDMP.fit(t, local[:, :3], dy, ddy, n_basis=40)
    plain.reset(0.0)
    Y, _ = plain.rollout(t)
    assert np.max(np.abs(follower[:, :3] - Y)) < 1e-9, "identity leader must reduce CCDMP to the plain DMP"
    assert np.allclose(leader, IDENTITY)
    # and it reproduces the local demonstration
    assert np.max(np.linalg.norm(follower[:, :3] - local[:, :3], axis=1)) < 1e-3


def test_translating_leader_gives_superposition():
    t = grid()
    local = local_discrete_demo(t)
    pp = fit_discrete(t, local)
    model = observed_model(pp)
    still, _, _ = model.rollout(t, leader_poses=np.tile(IDENTITY, (t.size, 1)))
    lead = np.tile(IDENTITY, (t.size, 1))
    lead[:, :3] = np.column_stack([0.3 * t, 0.1 * np.sin(2 * t), -0.05 * t**2]) + [1.0, 2.0, 0.5]
    moved, _, _ = model.rollout(t, leader_poses=lead)
    assert np.max(np.abs(moved[:, :3] - (lead[:, :3] + still[:, :3]))) < 1e-9
    assert np.max(quat_dist(moved[:, 3:], still[:, 3:])) < 1e-9


@HYP
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.floats(-2.0, 2.0), st.lists(st.floats(-0.5, 0.5), min_size=3, max_size=3))
def test_rotating_moving_leader_keeps_local_trajectory(axis, angle_rate, speed):
    t = grid()
    local = local_discrete_demo(t)
    model = observed_model(fit_discrete(t, local))
    ref, _, _ = model.rollout(t, leader_poses=np.tile(IDENTITY, (t.size, 1)))
    lead = moving_leader(t, axis, angle_rate, speed)
    follower, _, _ = model.rollout(t, leader_poses=lead)
    seen = to_frame_all(lead, follower)
    assert np.max(np.abs(seen[:, :3] - ref[:, :3])) < 1e-9, \
        "seen from the leader, the follower must draw its local path"
    assert np.max(quat_dist(seen[:, 3:], ref[:, 3:])) < 1e-9, "and keep its local orientation"
    # online, stepping with the observed leader, gives the same
    model.reset(t[0], leader_pose=lead[0])
    on = np.array([model.step(float(tt), lead[k])[0].copy() for k, tt in enumerate(t)])
    assert np.max(np.abs(on[:, :3] - follower[:, :3])) < 1e-9
    # final pose: the local goal composed with the leader's final pose
    goal_local = local[-1]
    expected = lead[-1, :3] + quat.rotate(lead[-1, 3:], goal_local[:3])
    assert np.linalg.norm(follower[-1, :3] - expected) < 2e-3


@HYP
@given(st.lists(st.floats(-1, 1), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.floats(-np.pi, np.pi), st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3))
def test_discrete_follower_reaches_local_goal_composed_with_leader_final_pose(axis, angle, shift):
    t = grid()
    local = local_discrete_demo(t)
    model = observed_model(fit_discrete(t, local))
    t_long = grid(1.5 * T)
    a = np.asarray(axis) / np.linalg.norm(axis)
    # the leader moves and turns for the demonstration's duration, then stops
    s = np.clip(t_long / T, 0, 1)
    lead = poses_from(np.outer(min_jerk(s), shift), np.outer(min_jerk(s) * angle, a))
    follower, _, _ = model.rollout(t_long, leader_poses=lead)
    expected_p = lead[-1, :3] + quat.rotate(lead[-1, 3:], local[-1, :3])
    expected_q = quat.multiply(lead[-1, 3:], local[-1, 3:])
    assert np.linalg.norm(follower[-1, :3] - expected_p) < 1e-3
    assert quat_dist(follower[-1:, 3:], expected_q[None])[0] < 1e-3


# --- learning all four modes ------------------------------------------------------------------------

def compose_all(frame, local):
    return np.hstack([frame[:, :3] + quat.rotate(frame[:, 3:], local[:, :3]),
                      quat.multiply(frame[:, 3:], local[:, 3:])])


def periodic_leader_demo(t):
    w = 2 * np.pi * 0.5 * t
    p = np.column_stack([0.1 * np.sin(w), 0.05 * np.cos(w), 0.02 * np.sin(2 * w)]) + [0.5, 0.0, 0.3]
    r = np.column_stack([0.0 * w, 0.0 * w, 0.2 * np.sin(w)])
    return poses_from(p, r)


def test_all_four_modes_learn_and_run():
    t = grid(8.0, 0.01)
    cases = {
        "discrete-discrete": (leader_demo(t, 8.0), local_discrete_demo(t, 8.0)),
        "discrete-periodic": (leader_demo(t, 8.0), local_periodic_demo(t)),
        "periodic-discrete": (periodic_leader_demo(t), local_discrete_demo(t, 8.0)),
        "periodic-periodic": (periodic_leader_demo(t), local_periodic_demo(t)),
    }
    for mode, (lead, local) in cases.items():
        follower = compose_all(lead, local)
        model, report = learn_ccdmp(mode, (t, follower), leader=(t, lead), n_basis=40)
        assert report["mode"] == mode and model.mode == mode
        assert report["rmse_m"] < 2e-3, f"{mode}: rmse {report['rmse_m']}"
        if mode.endswith("periodic"):
            assert abs(report["frequency_hz"] - FREQ) < 0.01 * FREQ
        # observed leader at run time: the follower is back on the demonstration
        out, _, _ = model.rollout(t, leader_poses=lead)
        err = np.sqrt(np.mean(np.sum((out[:, :3] - follower[:, :3]) ** 2, axis=1)))
        assert err < 2e-3, f"{mode}: rollout rmse {err}"


def test_discrete_periodic_wiping_from_one_trajectory():
    # a single global wiping trajectory, decomposed into a discrete leader and a periodic follower
    t = grid(12.0, 0.01)
    s = t / 12.0
    path = np.outer(min_jerk(s), [0.5, 0.3, 0.0]) + [0.2, -0.1, 0.4]
    w = 2 * np.pi * 1.2 * t
    pattern = np.column_stack([0.04 * np.sin(w), 0.02 * np.sin(2 * w), 0 * w])
    poses = poses_from(path + pattern, np.zeros((t.size, 3)))
    model, report = learn_ccdmp("discrete-periodic", (t, poses), leader=None, n_basis=40)
    assert abs(report["frequency_hz"] - 1.2) < 0.005
    assert report["rmse_m"] < 2e-3, report


# --- hierarchy -----------------------------------------------------------------------------------

def test_three_levels_keep_pattern_in_path_frame():
    t = grid(6.0)
    surface = fit_discrete(t, leader_demo(t, 6.0))
    s = t / 6.0
    path_local = poses_from(np.outer(min_jerk(s), [0.3, 0.0, 0.0]) + np.outer(bell(s), [0, 0.1, 0]),
                            np.outer(min_jerk(s), [0.0, 0.0, 1.0]))
    path = fit_discrete(t, path_local)
    pattern = fit_periodic(t, local_periodic_demo(t))
    model = CCDMP([Level(surface), Level(path), Level(pattern)])
    assert model.mode == "discrete-discrete-periodic"
    follower, leader, levels = model.rollout(t)
    assert len(levels) == 3 and np.array_equal(levels[-1], follower) and np.array_equal(levels[0], leader)
    # the pattern seen from the path's (moving, turning) frame is the pattern alone
    alone = observed_model(fit_periodic(t, local_periodic_demo(t)), 6.0)
    ref, _, _ = alone.rollout(t, leader_poses=np.tile(IDENTITY, (t.size, 1)))
    seen = to_frame_all(levels[1], follower)
    assert np.max(np.abs(seen[:, :3] - ref[:, :3])) < 1e-9
    # the path seen from the surface is the path alone
    seen_path = to_frame_all(levels[0], levels[1])
    assert np.max(np.linalg.norm(seen_path[:, :3] - path_local[:, :3], axis=1)) < 1e-3
    # online equals offline for the chain
    model.reset(0.0)
    on = np.array([model.step(float(tt))[0].copy() for tt in t])
    assert np.max(np.abs(on[:, :3] - follower[:, :3])) < 1e-9


# --- Fig. 6: temporal factor ratio and amplitude ----------------------------------------------------

def wiping_model(duration=6.0):
    t = grid(duration)
    leader = fit_discrete(t, leader_demo(t, duration))
    pattern = fit_periodic(t, local_periodic_demo(t))
    return CCDMP([Level(leader), Level(pattern)]), t


def local_pattern(model, t):
    follower, leader, _ = model.rollout(t)
    return to_frame_all(leader, follower), leader


def cycles(x):
    x = x - x.mean()
    return np.count_nonzero(np.diff(np.signbit(x))) / 2.0


def test_tfr_scales_number_of_cycles_over_same_leader_motion():
    model, t = wiping_model()
    base, lead1 = local_pattern(model, t)
    n1 = cycles(base[:, 0])
    assert abs(n1 - 6.0 * FREQ) <= 1.0
    for r in (3.0, 0.5):
        model.set_temporal_factor_ratio(r, 0.0)
        loc, lead_r = local_pattern(model, t)
        assert np.max(np.abs(lead_r - lead1)) < 1e-12, "the TFR must not change the leader's motion"
        nr = cycles(loc[:, 0])
        assert abs(nr - r * n1) <= 1.0, f"TFR {r}: {nr} cycles vs {n1} at TFR 1"
    # online too: stepping at TFR 3 gives the offline result
    model.set_temporal_factor_ratio(3.0, 0.0)
    off, _, _ = model.rollout(t)
    model.reset(0.0)
    on = np.array([model.step(float(tt))[0].copy() for tt in t])
    assert np.max(np.abs(on[:, :3] - off[:, :3])) < 1e-9


def test_amplitude_triples_local_pattern():
    model, t = wiping_model()
    anchor = model.levels[-1].primitive.primitive.anchor[:3].copy()
    base, _ = local_pattern(model, t)
    model.set_amplitude_scale(3.0)
    loc, _ = local_pattern(model, t)
    assert np.max(np.abs((loc[:, :3] - anchor) - 3.0 * (base[:, :3] - anchor))) < 1e-9
    assert np.max(quat_dist(loc[:, 3:], base[:, 3:])) < 1e-9, "amplitude scales the position only"


def _goal_steps(model, t, change_at=None, scale=None):
    """Goal steps (m) and velocity changes (m per tick) over 10 ms ticks, the amplitude changed at ``change_at``."""
    model.reset(0.0)
    goals = []
    for tt in t:
        if change_at is not None and abs(tt - change_at) < 1e-9:
            model.set_amplitude_scale(scale, float(tt))
        goals.append(model.step(float(tt))[0][:3].copy())
    goals = np.array(goals)
    return np.linalg.norm(np.diff(goals, axis=0), axis=1), np.linalg.norm(np.diff(goals, 2, axis=0), axis=1)


def test_an_amplitude_change_during_a_run_is_ramped_without_a_step():
    """
    1 -> 3 during a run: no tick moves or accelerates the goal more than the steady pattern at 3 does.

    Applied at once, the forcing term jumps: at 2.75 s a 14.4 mm step and a velocity change of
    6.7 mm per tick, against 7.8 mm and 0.38 mm of the pattern drawn at scale 3 all along.
    """
    model, t = wiping_model()
    model.set_amplitude_scale(3.0)
    steps3, dv3 = (x[100:].max() for x in _goal_steps(model, t))
    model.set_amplitude_scale(1.0)
    steps, dv = _goal_steps(model, t, change_at=2.75, scale=3.0)
    k = int(round(2.75 / DT))
    print(f"10 ms ticks: steady at scale 3 step {steps3 * 1e3:.2f} mm, velocity change {dv3 * 1e3:.3f} mm; "
          f"around the change {steps[k - 3:k + 60].max() * 1e3:.2f} mm, {dv[k - 3:k + 60].max() * 1e3:.3f} mm")
    assert steps[k - 3:k + 60].max() <= 1.05 * steps3
    assert dv[k - 3:k + 60].max() <= dv3
    # and the pattern is drawn at scale 3 once the ramp is over: the last two cycles, in the leader's frame
    model.reset(0.0)
    online = []
    for tt in t:
        if abs(tt - 2.75) < 1e-9:
            model.set_amplitude_scale(3.0, float(tt))
        online.append(model.step(float(tt))[0].copy())
    leader = model.rollout(t)[1]
    loc3, _ = local_pattern(model, t)  # offline at scale 3 from the start
    model.set_amplitude_scale(1.0)
    late = t > 4.0
    tail = to_frame_all(leader[late], np.array(online)[late])
    assert np.max(np.abs(tail[:, :3] - loc3[late, :3])) < 1e-3, "scale 3 after the ramp"


def test_a_second_amplitude_change_during_a_ramp_starts_where_the_ramp_is():
    """
    1 -> 3, and 50 ms later -> 1: the second ramp starts from the scale the first had reached, no step.

    It started from the first ramp's target (3) instead: the goal moved 13.7 mm in one 5 ms tick.
    """
    model, t = wiping_model()
    model.set_amplitude_scale(3.0)
    steps3, dv3 = (x[100:].max() for x in _goal_steps(model, t))
    model.set_amplitude_scale(1.0)
    model.reset(0.0)
    goals = []
    for tt in t:
        if abs(tt - 2.75) < 1e-9:
            model.set_amplitude_scale(3.0, float(tt))
        if abs(tt - 2.80) < 1e-9:
            model.set_amplitude_scale(1.0, float(tt))
        goals.append(model.step(float(tt))[0][:3].copy())
    goals = np.array(goals)
    steps = np.linalg.norm(np.diff(goals, axis=0), axis=1)
    dv = np.linalg.norm(np.diff(goals, 2, axis=0), axis=1)
    k = int(round(2.75 / DT))
    assert steps[k - 3:k + 60].max() <= 1.05 * steps3, steps[k - 3:k + 60].max()
    assert dv[k - 3:k + 60].max() <= dv3, dv[k - 3:k + 60].max()
    # a pattern's reach is its own, whatever gain a ramp gives it at the moment
    model.set_amplitude_scale(3.0, float(t[-1]))
    reach_mid_ramp = copy.deepcopy(model)
    reach_mid_ramp._pattern_reach = None
    assert abs(reach_mid_ramp.pattern_reach() - model.pattern_reach()) < 1e-9


def test_an_amplitude_that_leaves_the_workspace_is_refused():
    from ccdmp_ros.core.ccdmp import MAX_PATTERN_REACH_M

    model, t = wiping_model()
    reach = model.pattern_reach()
    assert 0.04 < reach < 0.08  # the demonstrated pattern's 5 cm half-width and its offset
    model.reset(0.0)
    before = model.step(0.5)[0].copy()
    with pytest.raises(CCDMPError, match="at most 1.5 m"):
        model.set_amplitude_scale(1000.0, 0.5)
    assert model.amplitude_scale == 1.0  # nothing changed
    assert np.allclose(model.step(0.51)[0][:3], before[:3], atol=0.01)
    model.set_amplitude_scale(0.99 * MAX_PATTERN_REACH_M / reach, 0.51)  # just inside: accepted


def test_online_step_equals_offline_rollout_with_leader_primitive():
    t = grid()
    model = CCDMP([Level(fit_discrete(t, leader_demo(t))), Level(fit_discrete(t, local_discrete_demo(t)))])
    off, lead, _ = model.rollout(t)
    model.reset(0.0)
    on, on_lead = [], []
    for tt in t:
        p, _ = model.step(float(tt))
        on.append(p.copy())
        on_lead.append(model.leader_pose.copy())
    assert np.max(np.abs(np.array(on) - off)) < 1e-9
    assert np.max(np.abs(np.array(on_lead) - lead)) < 1e-9


def test_pause_freezes_the_motion_and_resume_continues_it():
    t = grid()
    model = CCDMP([Level(fit_discrete(t, leader_demo(t))), Level(fit_discrete(t, local_discrete_demo(t)))])
    ref, _, _ = model.rollout(t)
    model.reset(0.0)
    out = []
    pause_at, pause_len = 1.0, 0.7
    k_pause = int(round(pause_at / DT))
    for tt in t[:k_pause + 1]:
        out.append(model.step(float(tt))[0].copy())
    model.pause(pause_at)
    held = [model.step(pause_at + dt)[0].copy() for dt in (0.1, 0.3, 0.69)]
    assert np.max(np.abs(np.array(held) - out[-1])) < 1e-12, "a paused clock must hold the follower"
    model.resume(pause_at + pause_len)
    for tt in t[k_pause + 1:]:
        out.append(model.step(float(tt) + pause_len)[0].copy())
    assert np.max(np.abs(np.array(out) - ref)) < 1e-9


# --- twist and allocation --------------------------------------------------------------------------

def test_twist_matches_finite_difference_of_pose():
    dt = 0.001
    t = grid(T, dt)
    model = CCDMP([Level(fit_discrete(grid(), leader_demo(grid()))),
                   Level(fit_discrete(grid(), local_discrete_demo(grid())))])
    model.reset(0.0)
    P, W = [], []
    for tt in t:
        p, w = model.step(float(tt))
        P.append(p.copy())
        W.append(w.copy())
    P, W = np.array(P), np.array(W)
    v_fd = np.gradient(P[:, :3], dt, axis=0)
    w_fd = quat.angular_velocity(t, P[:, 3:])
    inner = slice(5, -5)
    ev = np.max(np.linalg.norm(W[inner, :3] - v_fd[inner], axis=1)) / np.max(np.linalg.norm(v_fd, axis=1))
    ew = np.max(np.linalg.norm(W[inner, 3:] - w_fd[inner], axis=1)) / np.max(np.linalg.norm(w_fd, axis=1))
    assert np.max(np.linalg.norm(v_fd, axis=1)) > 0.1 and np.max(np.linalg.norm(w_fd, axis=1)) > 0.3
    assert ev < 0.03, f"linear velocity off by {100 * ev:.2f} %"
    assert ew < 0.03, f"angular velocity off by {100 * ew:.2f} %"


def test_periodic_follower_twist_matches_finite_difference():
    dt = 0.001
    model, _ = wiping_model()
    model.set_temporal_factor_ratio(2.0, 0.0)
    t = grid(4.0, dt)
    model.reset(0.0)
    P, W = [], []
    for tt in t:
        p, w = model.step(float(tt))
        P.append(p.copy())
        W.append(w.copy())
    P, W = np.array(P), np.array(W)
    v_fd = np.gradient(P[:, :3], dt, axis=0)
    w_fd = quat.angular_velocity(t, P[:, 3:])
    inner = slice(5, -5)
    ev = np.max(np.linalg.norm(W[inner, :3] - v_fd[inner], axis=1)) / np.max(np.linalg.norm(v_fd, axis=1))
    ew = np.max(np.linalg.norm(W[inner, 3:] - w_fd[inner], axis=1)) / np.max(np.linalg.norm(w_fd, axis=1))
    assert ev < 0.03, f"linear velocity off by {100 * ev:.2f} % (TFR 2)"
    assert ew < 0.03, f"angular velocity off by {100 * ew:.2f} % (TFR 2)"


def test_step_allocates_nothing():
    model, _ = wiping_model()
    model.reset(0.0)
    p0, w0 = model.step(0.01)
    for k in range(2, 200):
        p, w = model.step(0.01 * k)
        assert p is p0 and w is w0, "step must return the same preallocated arrays"
    tracemalloc.start()
    try:
        snap0 = tracemalloc.take_snapshot()
        before, _ = tracemalloc.get_traced_memory()
        for k in range(200, 1200):
            p, w = model.step(0.01 * k)
        after, _ = tracemalloc.get_traced_memory()
        snap1 = tracemalloc.take_snapshot()
    finally:
        tracemalloc.stop()
    growth = after - before
    top = snap1.compare_to(snap0, "lineno")[:3]
    assert growth < 4096, f"1000 steps grew memory by {growth} bytes: {top}"
    assert p is p0 and w is w0


def test_observed_leader_step_allocates_nothing():
    t = grid()
    model = observed_model(fit_discrete(t, local_discrete_demo(t)))
    lead = moving_leader(grid(12.0), [0, 0, 1], 0.5, [0.1, 0, 0])
    model.reset(0.0, leader_pose=lead[0])
    p0, _ = model.step(0.005, lead[1])
    for k in range(2, 200):
        assert model.step(0.005 * k, lead[k])[0] is p0
    rows = [lead[k] for k in range(200, 1200)]
    tracemalloc.start()
    try:
        before, _ = tracemalloc.get_traced_memory()
        for k, row in enumerate(rows):
            model.step(0.005 * (200 + k), row)
        after, _ = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert after - before < 4096, f"1000 observed-leader steps grew memory by {after - before} bytes"


def test_a_deep_copy_steps_on_its_own():
    """A copy (the node's planner works on one) steps as the original does, and leaves it alone."""
    import copy

    t = grid()
    model = CCDMP([Level(fit_discrete(t, leader_demo(t))), Level(fit_discrete(t, local_discrete_demo(t)))])
    model.reset(0.0)
    twin = copy.deepcopy(model)
    a = [model.step(float(tt))[0].copy() for tt in t[:50]]
    b = [twin.step(float(tt))[0].copy() for tt in t[:50]]
    assert np.linalg.norm(a[-1][:3] - a[0][:3]) > 1e-3, "the motion moves"
    assert np.array_equal(np.array(a), np.array(b))
    assert twin.pose is not model.pose and np.shares_memory(twin.pose, twin._poses)
