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

"""Orientation primitives on the unit sphere, and the paper's comparison with the Eq. 10 baseline."""
from hypothesis import given, settings, strategies as st
import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.baseline import MovingGoalDMP
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.pose_dmp import PosePrimitive


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def angle_between(qa, qb):
    d = np.abs(np.sum(qa * qb, axis=-1))
    return 2.0 * np.arccos(np.clip(d, -1.0, 1.0))


def turning_demo(T=2.0, n=401, total=np.deg2rad(150.0)):
    """Return a pose turning 150 degrees about a tilted axis with a wobble, moving 30 cm."""
    t = np.linspace(0.0, T, n)
    s = min_jerk(t / T)
    axis = np.array([0.3, -0.5, 0.8]) / np.linalg.norm([0.3, -0.5, 0.8])
    wobble = 0.2 * np.sin(np.pi * s)[:, None] * np.array([1.0, 0.0, 0.0])
    r = (total * s)[:, None] * axis + wobble
    q = quat.multiply(quat.exp(r), quat.exp([0.1, 0.2, -0.3]))
    p = np.stack([0.3 * s, 0.1 * np.sin(np.pi * s), 0.2 + 0 * s], 1)
    return t, np.hstack([p, q])


def test_orientation_is_reproduced_and_stays_unit():
    t, poses = turning_demo()
    pp = PosePrimitive.fit("discrete", t, poses, 30)
    pp.start()
    y, _ = pp.primitive.rollout_progress((t - t[0]) / (t[-1] - t[0]))
    from ccdmp_ros.core.pose_dmp import states_to_poses
    rep = states_to_poses(y, pp.reference)
    assert np.max(np.abs(np.linalg.norm(rep[:, 3:], axis=1) - 1.0)) < 1e-12
    assert np.rad2deg(angle_between(rep[:, 3:], poses[:, 3:]).max()) < 0.05
    assert np.linalg.norm(rep[:, :3] - poses[:, :3], axis=1).max() < 1e-3


@settings(max_examples=20, deadline=None)
@given(st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(-1, 1)).filter(lambda v: np.linalg.norm(v) > 0.1),
       st.floats(0.1, 3.0))
def test_orientation_converges_to_goal_from_any_start(axis, angle):
    """
    From a start up to 172 degrees away from the goal the orientation reaches the goal.

    And it stays on the unit sphere all the way.
    """
    t, poses = turning_demo()
    pp = PosePrimitive.fit("discrete", t, poses, 30)
    goal = poses[-1, 3:]
    a = np.asarray(axis) / np.linalg.norm(axis)
    start = poses[0].copy()
    start[3:] = quat.multiply(quat.exp(a * angle), goal)
    pp.start(start)
    grid = np.linspace(0.0, 2.0, 801)
    y, _ = pp.primitive.rollout_progress(grid)
    from ccdmp_ros.core.pose_dmp import states_to_poses
    rep = states_to_poses(y, pp.reference)
    assert np.max(np.abs(np.linalg.norm(rep[:, 3:], axis=1) - 1.0)) < 1e-12
    assert angle_between(rep[-1, 3:], goal) < 1e-3


def handover(T=2.0, n=401):
    t = np.linspace(0.0, T, n)
    s = min_jerk(t / T)
    leader = np.hstack([np.stack([0.6 + 0 * s, 0.1 * s, 0.3 + 0.1 * s], 1),
                        quat.exp(np.stack([0 * s, 0 * s, 0.5 * s], 1))])
    local_end = np.array([-0.08, 0.0, 0.0])
    local = np.stack([-0.5 * (1 - s), 0.05 * np.sin(np.pi * s), 0.02 * np.sin(np.pi * s)], 1) + local_end
    follower_p = leader[:, :3] + quat.rotate(leader[:, 3:], local)
    follower = np.hstack([follower_p, leader[:, 3:]])
    return t, leader, follower


def test_ccdmp_reaches_a_fast_moving_partner_where_the_eq10_baseline_lags():
    """
    Fig.

    4, last case: the partner's hand keeps moving fast. The CCDMP reaches it early and then follows it (its local motion
    ends); the moving-goal DMP of Eq. 10 trails behind.
    """
    t, leader, follower = handover()
    model, _ = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, leader), n_basis=30)
    base = MovingGoalDMP.fit(t, follower[:, :3], leader, n_basis=30)
    t2 = np.linspace(0.0, 4.0, 801)
    moving = np.tile(leader[-1], (t2.size, 1))
    moving[:, 0] += 0.4 * t2          # 0.4 m/s sideways, never stopping
    moving[:, 1] += 0.1 * np.sin(2 * t2)
    goal = base.goals(moving)
    f_cc, _, _ = model.rollout(t2, leader_poses=moving)
    f_base = base.rollout(t2, moving)
    late = t2 > 2.5
    err_cc = np.linalg.norm(f_cc[late, :3] - goal[late], axis=1).max()
    err_base = np.linalg.norm(f_base[late] - goal[late], axis=1).max()
    assert err_cc < 1e-3, err_cc
    assert err_base > 10 * err_cc and err_base > 5e-3, (err_base, err_cc)


def test_baseline_with_a_static_partner_reaches_the_goal():
    t, leader, follower = handover()
    base = MovingGoalDMP.fit(t, follower[:, :3], leader, n_basis=30)
    t2 = np.linspace(0.0, 3.0, 601)
    static = np.tile(leader[-1], (t2.size, 1))
    y = base.rollout(t2, static)
    assert np.linalg.norm(y[-1] - follower[-1, :3]) < 1e-3
