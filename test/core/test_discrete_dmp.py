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
Physical properties of the discrete DMP (Eq. 1-2) of the numerical core.

Reproduction, generalisation to new goals and starts, online steps against offline rollouts.
"""

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest

from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.trajectory import derivatives
from helpers.clips import moving_reach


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


def test_discrete_reproduces_smooth_demo_below_1mm():
    t, y = smooth_demo()
    d = fit(t, y)
    d.reset(0.0)
    Y, dY = d.rollout(t)
    assert max_dist(Y, y) < 1e-3, f"reproduction error {max_dist(Y, y)} m"
    # ends at rest at the goal
    assert np.linalg.norm(Y[-1] - y[-1]) < 1e-3
    assert np.linalg.norm(dY[-1]) < 0.01


def test_discrete_online_step_equals_offline_rollout():
    t, y = smooth_demo()
    d = fit(t, y)
    d.reset(0.0)
    Y, dY = d.rollout(t)
    d.reset(0.0)
    ys, dys = [], []
    for tt in t:
        a, b = d.step(float(tt))
        ys.append(a.copy())
        dys.append(b.copy())
    assert np.max(np.abs(np.array(ys) - Y)) < 1e-9
    assert np.max(np.abs(np.array(dys) - dY)) < 1e-9


@pytest.mark.parametrize("scaling", ["approach", "rotation"])
def test_a_new_start_scales_the_forcing_table_as_the_progress_reaches_it(scaling):
    """
    A new start and goal rescale the forcing table a block at a time (a run's start costs a block, not the table).

    Stepped across every block boundary from a new start, goal and at uneven times, the states equal,
    bit for bit, those of the same primitive whose table was scaled whole before its first step; the
    offline rollout agrees with both.
    """
    from ccdmp_ros.core.primitive import SCALE_BLOCK_ROWS

    t, y = smooth_demo()
    lazy, whole = fit(t, y, n_basis=400, scaling=scaling), fit(t, y, n_basis=400, scaling=scaling)
    rows = lazy._table_span() * lazy._table_resolution()
    assert rows > 8 * SCALE_BLOCK_ROWS  # the motion crosses many blocks
    times = np.cumsum(np.r_[0.0, np.random.default_rng(3).uniform(0.001, 0.02, 300)])
    start, goal = np.array([0.0, 0.3, 0.1]), np.array([0.7, 0.2, 0.4])
    for d in (lazy, whole):
        d.set_goal(goal)
        d.reset(0.0, start)
    assert lazy._filled <= SCALE_BLOCK_ROWS  # only the first block at the start
    whole._fill_to(whole._table.shape[0])
    a = np.array([np.r_[lazy.step(float(tt))] for tt in times])
    b = np.array([np.r_[whole.step(float(tt))] for tt in times])
    assert lazy._filled == lazy._table.shape[0]  # the motion's end read the last rows
    assert np.array_equal(a, b)
    lazy.reset(0.0, start)
    Y, _ = lazy.rollout(t)
    lazy.reset(0.0, start)
    assert np.max(np.abs(np.array([lazy.step(float(tt))[0].copy() for tt in t]) - Y)) < 1e-9
    assert np.linalg.norm(Y[-1] - goal) < 1e-3  # and it is the new goal's motion


def test_a_rollout_on_an_uneven_grid_leaves_the_state_as_it_was():
    """An offline rollout on an uneven progress grid (online steps, then restored) leaves the state as it was."""
    t, y = smooth_demo()
    d = fit(t, y)
    d.start_from([0.2, -0.3, 0.1])
    before = d.y.copy(), d.dy.copy()
    first, _ = d.rollout_progress(np.array([0.0, 0.1, 0.3, 0.35]))
    assert np.array_equal(d.y, before[0]) and np.array_equal(d.dy, before[1])
    again, _ = d.rollout_progress(np.array([0.0, 0.1, 0.3, 0.35]))  # from the same state
    assert np.array_equal(first, again)


def test_step_returns_views_that_must_be_copied():
    # documented contract: step returns views; the values are the current state
    t, y = smooth_demo()
    d = fit(t, y)
    d.reset(0.0)
    a, _ = d.step(0.5)
    first = a.copy()
    d.step(0.6)
    b, _ = d.step(0.7)
    assert not np.allclose(first, b)


@HYP
@given(st.lists(st.floats(-1.0, 1.0), min_size=3, max_size=3).filter(lambda v: np.linalg.norm(v) > 0.05))
def test_discrete_reaches_random_new_goal(offset):
    t, y = smooth_demo()
    d = fit(t, y)
    goal = y[0] + np.asarray(offset)
    d.reset(0.0)
    d.set_goal(goal)
    t_long = np.linspace(0.0, 1.5 * T_DEMO, int(1.5 * (N_DEMO - 1)) + 1)
    Y, dY = d.rollout(t_long)
    assert np.linalg.norm(Y[-1] - goal) < 1e-3, f"final error {np.linalg.norm(Y[-1] - goal)} m"
    assert np.linalg.norm(dY[-1]) < 0.01
    # the online path agrees
    y_on = online(d, t_long)
    d.set_goal(goal)
    assert np.linalg.norm(y_on[-1] - goal) < 1e-3


def test_goal_equal_start_loop_is_reproduced_and_generalises():
    T = 2.0
    t = np.linspace(0.0, T, 401)
    s = t / T
    start = np.array([0.3, -0.2, 0.5])
    # a closed loop returning to its start, at rest at both ends
    env = 64.0 * s**3 * (1.0 - s) ** 3
    y = start + np.column_stack([0.2 * env * np.cos(np.pi * s), 0.15 * np.sin(2 * np.pi * s) * env,
                                 0.1 * env])
    assert np.linalg.norm(y[-1] - y[0]) < 1e-12
    d = fit(t, y)
    d.reset(0.0)
    Y, _ = d.rollout(t)
    assert max_dist(Y, y) < 1e-3, "a demonstration whose goal equals its start must be reproduced"
    assert np.ptp(Y, axis=0).max() > 0.1, "the loop must not collapse to a point"
    for goal in (start + [0.2, 0.0, 0.0], start + [-0.1, 0.3, 0.2]):
        d.reset(0.0)
        d.set_goal(goal)
        Yg, _ = d.rollout(np.linspace(0, 1.5 * T, 601))
        assert np.all(np.isfinite(Yg))
        assert np.linalg.norm(Yg[-1] - goal) < 1e-3
        assert np.ptp(Yg, axis=0).max() > 0.1


def test_opposite_goal_rotation_scaling_keeps_shape_per_axis_mirrors():
    t, y = smooth_demo()
    start = y[0]
    mirrored_goal = start - (y[-1] - start)
    size = np.ptp(y, axis=0).max()
    d_rot = fit(t, y, scaling="rotation")
    d_rot.reset(0.0)
    d_rot.set_goal(mirrored_goal)
    Yr, _ = d_rot.rollout(t)
    d_ax = fit(t, y, scaling="per-axis")
    d_ax.reset(0.0)
    d_ax.set_goal(mirrored_goal)
    Ya, _ = d_ax.rollout(t)
    # reproduction of the demo itself (reference shape) with the same model
    d_ref = fit(t, y)
    d_ref.reset(0.0)
    Yref, _ = d_ref.rollout(t)
    assert np.linalg.norm(Yr[-1] - mirrored_goal) < 1e-3
    assert np.linalg.norm(Ya[-1] - mirrored_goal) < 1e-3
    r_rot = kabsch_residual(Yref, Yr) / size
    assert r_rot < 1e-6, f"rotation scaling must keep the shape (proper rigid residual {r_rot})"
    r_ax_proper = kabsch_residual(Yref, Ya) / size
    r_ax_improper = kabsch_residual(Yref, Ya, allow_reflection=True) / size
    assert r_ax_improper < 1e-6, "per-axis scaling by -1 is a point reflection of the shape"
    assert r_ax_proper > 1e-3, f"per-axis result should be a mirror image, residual {r_ax_proper}"


def test_uneven_time_steps_match_even_ones():
    t, y = smooth_demo()
    d = fit(t, y)
    t_fine = np.linspace(0.0, 1.5 * T_DEMO, 6001)  # 0.5 ms
    d.reset(0.0)
    Y, _ = d.rollout(t_fine)
    rng = np.random.default_rng(3)
    idx = [0]
    while idx[-1] < len(t_fine) - 1:
        r = rng.random()
        if r < 0.03:
            jump = int(rng.integers(40, 80))        # a stall of 20-40 ms
        else:
            jump = int(rng.integers(4, 37))         # 100 Hz +- 8 ms jitter
        idx.append(min(idx[-1] + jump, len(t_fine) - 1))
        if rng.random() < 0.05:
            idx.append(idx[-1])                     # a repeated time stamp
    idx = np.array(idx)
    y_on = online(d, t_fine[idx])
    err = max_dist(y_on, Y[idx])
    assert err < 1e-4, f"uneven steps deviate by {err} m"


def test_reproduction_at_least_as_good_as_movement_primitives():
    from movement_primitives import dmp as mp_dmp

    t, y = smooth_demo()
    dt = t[1] - t[0]
    m = mp_dmp.DMP(n_dims=3, execution_time=T_DEMO, dt=dt, n_weights_per_dim=50)
    m.imitate(t, y)
    m.configure(start_y=y[0], goal_y=y[-1])
    T_mp, Y_mp = m.open_loop()
    k = min(len(T_mp), len(t))
    assert np.allclose(T_mp[:k], t[:k])
    rmse_mp = np.sqrt(np.mean(np.sum((Y_mp[:k] - y[:k]) ** 2, axis=1)))
    d = fit(t, y, n_basis=50)
    d.reset(0.0)
    Y, _ = d.rollout(t)
    rmse = np.sqrt(np.mean(np.sum((Y[:k] - y[:k]) ** 2, axis=1)))
    assert rmse <= rmse_mp, f"ours {rmse} m vs movement_primitives {rmse_mp} m"


def test_set_goal_before_first_reset():
    """
    Moving the goal of a freshly fitted (or loaded) DMP before it runs is ordinary use.

    As in CCDMP.set_leader_goal on a loaded model, `ccdmp rollout --leader-goal`.
    """
    t, y = smooth_demo()
    d = fit(t, y)
    goal = y[-1] + np.array([0.1, -0.2, 0.05])
    try:
        d.set_goal(goal)
    except AttributeError as e:
        raise AssertionError(f"DiscreteDMP.set_goal before reset crashes (lazy forcing table not built): {e!r}")
    d.reset(0.0)
    Y, _ = d.rollout(np.linspace(0.0, 1.5 * T_DEMO, 601))
    assert np.linalg.norm(Y[-1] - goal) < 1e-3


# --- clips cut out of a motion: they start and end moving ------------------------------------------

def _moving_fit(n_basis, seed):
    """Fit a 2 s, 30 Hz clip of a reach that moves at 1 m/s at both ends, 2 mm of noise, as the learner does."""
    t, clean = moving_reach()
    _, y = moving_reach(noise_m=0.002, rng=np.random.default_rng(seed))
    dt = float(t[1] - t[0])
    dy, ddy = derivatives(y, dt, 5, hold_ends=True)
    return t, clean, DiscreteDMP.fit(t, y, dy, ddy, n_basis=n_basis, detail_s=5 * dt)


@pytest.mark.parametrize("n_basis, bound_mm", [(10, 8.0), (30, 4.5), (60, 4.5)])
def test_a_clip_that_starts_moving_is_reproduced_from_rest_after_a_short_blend(n_basis, bound_mm):
    """
    Started at rest, the forcing term takes on the demonstrated 1 m/s within one kernel spacing (at least 4 samples).

    Measured RMSE against the noise-free clip: 6.4-6.9 mm (10 kernels), 2.9-3.4 (30), 3.2-3.9 (60); the fit
    with rest held at the ends lagged behind by Eq. 1's response from rest: 14-16 mm. Two samples after the
    blend the velocity is within 6 % of the demonstrated one.
    """
    for seed in range(3):
        t, clean, p = _moving_fit(n_basis, seed)
        p.start_from()
        y, v = p.rollout_progress(np.linspace(0.0, 1.0, t.size))
        rmse = np.sqrt(np.mean(np.sum((y - clean) ** 2, axis=1)))
        assert rmse < bound_mm * 1e-3, (n_basis, seed, rmse)
        dt = float(t[1] - t[0])
        j = int(np.ceil(max(p.duration / (n_basis - 1), 4 * dt) / dt)) + 2
        v_demo = np.gradient(clean, dt, axis=0)[j]
        assert np.linalg.norm(v[j] - v_demo) < 0.1 * np.linalg.norm(v_demo), (n_basis, seed, v[j], v_demo)


@pytest.mark.parametrize("n_basis", [10, 30, 60])
def test_a_clip_that_ends_moving_runs_past_its_goal_by_its_free_response_and_settles(n_basis):
    """
    After the end the primitive is Eq. 1's spring-damper: arriving at 1.1 m/s it runs past by ``|v1| tau / (e sqrt K)``.

    That bound is 63 mm for 2 s; measured 1.03-1.15 times it (the force fades over a kernel width after the
    end). The rest tail asks for F = 0 (the free response), not for a stop: the old fit, whose derivatives held
    rest past the end, stopped within half a derivative window (0.35-0.46 of the bound) at the cost of the
    last samples' reproduction (10-30 mm off).
    """
    for seed in range(3):
        t, clean, p = _moving_fit(n_basis, seed)
        p.start_from()
        y, _ = p.rollout_progress(np.linspace(0.0, 3.0, 3 * (t.size - 1) + 1))
        v1 = np.gradient(clean, float(t[1] - t[0]), axis=0)[-1]
        free = np.linalg.norm(v1) * p.duration / (np.e * np.sqrt(p.K))
        past = float(np.max((y[t.size:] - p.goal) @ (v1 / np.linalg.norm(v1))))
        assert 0.5 * free < past < 1.25 * free, (n_basis, seed, past, free)
        assert np.linalg.norm(y[-1] - p.goal) < 2e-3  # settled two durations after the end


def test_the_forcing_reach_is_the_largest_force_along_the_phase_over_K():
    """``forcing_reach`` is max_s |f(u(s))| / K over the table the steps read, and beyond it f only decays."""
    t, _, p = _moving_fit(30, 0)
    reach, at = p.forcing_reach()
    p.start_from()
    s = np.linspace(0.0, 3.0, 60001)
    F = p.forcing(s)  # unscaled: the demonstrated start and goal
    np.testing.assert_allclose(reach, np.abs(F).max(axis=0) / p.K, rtol=1e-3)
    assert np.all(np.abs(np.abs(p.forcing(at))[np.arange(p.dim), np.arange(p.dim)] / p.K - reach) < 1e-9)
    # the raw last weights are about 1 / u(1) = 100 times the force they exert
    assert np.abs(p.weights).max() / p.K > 10 * reach.max()
