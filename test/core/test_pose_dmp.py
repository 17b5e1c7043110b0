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
The pose DMP's orientation (core/pose_dmp) on the unit sphere.

Rotation scaling is frame independent; a turn that comes back is not replayed at the goal.
"""

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.quaternion import exp as qexp, to_matrix
from ccdmp_ros.core.trajectory import derivatives


HYP = settings(max_examples=25, deadline=None)


T_DEMO = 2.0


N_DEMO = 401


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def smooth_demo(y0=(0.1, 0.2, 0.3), g=(0.5, -0.1, 0.6), T=T_DEMO, n=N_DEMO):
    """Return a non-planar 3-D minimum-jerk based reach that starts and ends at rest."""
    t = np.linspace(0.0, T, n)
    s = t / T
    y0 = np.asarray(y0, float)
    g = np.asarray(g, float)
    bump = 64.0 * s**3 * (1.0 - s) ** 3                # zero value, slope and curvature at both ends
    y = (y0 + np.outer(min_jerk(s), g - y0)
         + np.outer(bump, [0.0, 0.1, -0.05])
         + np.outer(bump * np.sin(2 * np.pi * s), [0.05, 0.0, 0.02]))
    return t, y


def fit(t, y, n_basis=50, **kw):
    dy, ddy = derivatives(y, t[1] - t[0])
    return DiscreteDMP.fit(t, y, dy, ddy, n_basis=n_basis, **kw)


def max_dist(a, b):
    return float(np.max(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1)))


def kabsch_residual(P, Q, allow_reflection=False):
    """RMS residual of the best rigid (proper or, if allowed, improper) fit of P onto Q."""
    Pc = P - P.mean(axis=0)
    Qc = Q - Q.mean(axis=0)
    U, _, Vt = np.linalg.svd(Pc.T @ Qc)
    R = Vt.T @ U.T                       # best orthogonal map (may be improper)
    if not allow_reflection and np.linalg.det(R) < 0:
        R = Vt.T @ np.diag([1.0, 1.0, -1.0]) @ U.T
    return float(np.sqrt(np.mean(np.sum((Pc @ R.T - Qc) ** 2, axis=1))))


def online(dmp, times, t0=None, y0=None):
    dmp.reset(times[0] if t0 is None else t0, y0)
    out = []
    for tt in times:
        y, _ = dmp.step(float(tt))
        out.append(y.copy())
    return np.array(out)


@HYP
@given(st.lists(st.floats(-3.0, 3.0), min_size=3, max_size=3),
       st.lists(st.floats(-0.6, 0.6), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.05))
def test_rotation_scaling_is_frame_independent(rotvec, offset):
    t, y = smooth_demo()
    R = to_matrix(qexp(np.asarray(rotvec)))
    goal = y[0] + np.asarray(offset)
    d = fit(t, y)
    d.reset(0.0)
    d.set_goal(goal)
    Y, _ = d.rollout(t)
    dR = fit(t, y @ R.T)
    dR.reset(0.0)
    dR.set_goal(R @ goal)
    YR, _ = dR.rollout(t)
    err = np.max(np.abs(YR - Y @ R.T))
    assert err < 1e-8, f"rotated demo + goal must rotate the output, error {err}"


@pytest.mark.parametrize("away_m", (0.0, 0.001))
def test_an_orientation_that_turns_and_comes_back_is_not_replayed_at_the_goal(away_m):
    """
    A demonstration whose orientation turns by 65 degrees and back (its own start->goal is no size).

    The orientation block borrows the position's share of the motion still to do: started at the
    goal (or 1 mm from it) the hand does not turn on the spot; from the demonstrated start it turns
    as demonstrated, half-way it turns half as far. (Kept at ``S = I``, it turned 65 degrees from
    every start.)
    """
    from ccdmp_ros.core.pose_dmp import PosePrimitive

    t = np.linspace(0.0, 2.0, 201)
    s = np.clip(t / 2.0, 0.0, 1.0)
    mj = 10 * s**3 - 15 * s**4 + 6 * s**5
    ang = np.radians(65.0) * np.sin(np.pi * mj)
    demo = np.column_stack([0.5 * mj, 0.1 * mj, 0.0 * mj, 0 * ang, 0 * ang, np.sin(ang / 2), np.cos(ang / 2)])
    prim = PosePrimitive.fit("discrete", t, demo, 30)
    goal = demo[-1]

    def largest_turn_and_distance(start):
        prim.start(start)
        p, _ = prim.rollout_progress(np.linspace(0.0, 1.5, 301))
        turn = np.degrees(2 * np.arccos(np.clip(np.abs(p[:, 3:] @ goal[3:]), 0.0, 1.0))).max()
        return turn, np.linalg.norm(p[:, :3] - goal[:3], axis=1).max()

    start = goal.copy()
    start[0] += away_m
    turn, dist = largest_turn_and_distance(start)
    assert turn < 0.5 and dist < away_m + 1e-4, (turn, dist)
    turn, _ = largest_turn_and_distance(demo[0])
    assert abs(turn - 65.0) < 1.0
    half = demo[0].copy()
    half[:3] = 0.5 * (demo[0, :3] + goal[:3])
    turn, _ = largest_turn_and_distance(half)
    assert abs(turn - 32.5) < 2.0
