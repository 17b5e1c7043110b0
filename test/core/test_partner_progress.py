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
The partner-progress estimator of an observed discrete leader (issue 9, item 2 and the discrete half of item 4).

The model is learned from the node tests' handover (:func:`node_helpers.handover_demo`: the partner's hand moves 0.51 m
and turns 30 degrees in 2 s on a minimum-jerk profile); the partners do that kind of motion from new starts, to new
goals (0.5 to 1.6 times as far), turned, at 0.5x to 2x the demonstrated pace, starting 0.3 s after the reset. The
arrival error is the time the progress first reaches 1 minus the partner's arrival, in % of the partner's motion time.
"""
import time

import numpy as np
import pytest

from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.partner_progress import DEFAULTS, DiscreteProgressEstimator
from helpers.data import handover_demo

DT = 0.01
T_ON = 0.3
PACES = (0.5, 0.75, 1.0, 1.5, 2.0)
#: (name, start, goal, start yaw, end yaw): the demonstrated motion, and three new ones.
PARTNERS = {
    "demonstrated": ((0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30)),
    "new_turned": ((0.5, -0.2, 1.0), (0.3, -0.5, 1.2), 1.0, 1.0 + np.radians(30)),
    "short_turned": ((0.5, 0.1, 1.0), (0.35, -0.1, 1.05), 2.0, 2.0 + np.radians(20)),
    "long_turned": ((1.0, 0.4, 0.9), (0.5, -0.2, 1.1), -1.0, -1.0 + np.radians(40)),
}


def _yaw_quat(a):
    return np.array([0.0, 0.0, np.sin(a / 2), np.cos(a / 2)])


def _min_jerk(s):
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def partner(t, duration, start, goal, yaw0, yaw1, pause=None):
    """Partner poses (n, 7) on a minimum-jerk motion from ``T_ON``; ``pause=(fraction, seconds)`` freezes it."""
    u = (t - T_ON) / duration
    if pause is not None:
        at, length = pause
        tp = T_ON + at * duration
        u = np.where(t < tp, u, np.where(t < tp + length, at, (t - length - T_ON) / duration))
    s = _min_jerk(u)[:, None]
    pos = np.asarray(start) + s * (np.asarray(goal) - np.asarray(start))
    yaw = yaw0 + s[:, 0] * (yaw1 - yaw0)
    return np.hstack([pos, np.array([_yaw_quat(a) for a in yaw])])


@pytest.fixture(scope="module")
def leader():
    t, lead, fol = handover_demo()
    model, _ = learn_ccdmp("discrete-discrete", (t, fol), leader=(t, lead), n_basis=30)
    assert model.levels[0].observed
    return model.levels[0].primitive


def run(est, t, poses, skip=None):
    """Progress (n,) and modes of one run; no update at the times in ``skip=(t0, t1)`` (a dropout)."""
    est.reset(t[0], poses[0])
    out, modes = [], []
    for tk, p in zip(t, poses):
        if skip is None or not skip[0] <= tk < skip[1]:
            est.update(tk, p)
        out.append(est.progress)
        modes.append(est.mode)
    return np.array(out), modes


def arrival_error(t, s, arrival, duration):
    """First time the progress reaches 1 minus ``arrival``, in % of ``duration``."""
    assert s.max() >= 1.0, "the progress never reached 1"
    return (t[int(np.argmax(s >= 1.0))] - arrival) / duration * 100.0


def check_bounded(s):
    steps = np.diff(s)
    assert steps.min() >= 0.0, "progress decreased"
    assert steps.max() <= DEFAULTS["max_step"] + 1e-12
    assert s[0] == 0.0


@pytest.mark.parametrize("name", sorted(PARTNERS))
def test_arrival_within_10_percent_of_the_motion_time(leader, name):
    est = DiscreteProgressEstimator(leader)
    errors = {}
    for pace in PACES:
        duration = leader.duration / pace
        t = np.arange(0.0, T_ON + duration + 1.5, DT)
        s, modes = run(est, t, partner(t, duration, *PARTNERS[name]))
        errors[pace] = arrival_error(t, s, T_ON + duration, duration)
        check_bounded(s)
        assert modes[-1] == "partner"
    print(f"{name}: arrival error [% of motion time] by pace: {errors}")
    assert max(abs(e) for e in errors.values()) < 10.0, errors


@pytest.mark.parametrize("pace", (0.5, 1.0, 2.0))
def test_pause_halfway_holds_and_resumes(leader, pace):
    est = DiscreteProgressEstimator(leader)
    duration = leader.duration / pace
    t = np.arange(0.0, T_ON + duration + 2.5, DT)
    s, modes = run(est, t, partner(t, duration, *PARTNERS["new_turned"], pause=(0.5, 1.0)))
    tp = T_ON + 0.5 * duration
    during = s[(t >= tp + 0.05) & (t < tp + 1.0)]
    held = during[-1] - during[0]
    print(f"pace {pace}: progress at the pause {during[0]:.3f}, advance while paused {held:.4f}")
    assert held < 0.01                      # holds
    assert 0.3 < during[0] < 0.7            # where the partner stopped (half-way, filter lag)
    err = arrival_error(t, s, T_ON + duration + 1.0, duration)
    assert abs(err) < 10.0, err             # resumes and arrives with the partner
    check_bounded(s)
    assert modes[-1] == "partner"


@pytest.mark.parametrize("name", ("demonstrated", "new_turned", "long_turned"))
def test_noise_5mm(leader, name):
    est = DiscreteProgressEstimator(leader)
    g = np.random.default_rng(3)
    errors = {}
    for pace in PACES:
        duration = leader.duration / pace
        t = np.arange(0.0, T_ON + duration + 1.5, DT)
        poses = partner(t, duration, *PARTNERS[name])
        poses[:, :3] += g.normal(0.0, 0.005, (len(t), 3))
        s, _ = run(est, t, poses)
        errors[pace] = arrival_error(t, s, T_ON + duration, duration)
        check_bounded(s)
    print(f"{name}, 5 mm noise: arrival error [%] by pace: {errors}")
    # graceful: within 15 % everywhere, within 10 % from 0.75x to 1.5x
    assert max(abs(e) for e in errors.values()) < 15.0, errors
    assert max(abs(errors[p]) for p in (0.75, 1.0, 1.5)) < 10.0, errors


@pytest.mark.parametrize("pace", (0.5, 1.0, 2.0))
def test_dropout_of_0_3_s(leader, pace):
    est = DiscreteProgressEstimator(leader)
    duration = leader.duration / pace
    t = np.arange(0.0, T_ON + duration + 1.5, DT)
    t_drop = T_ON + 0.4 * duration
    s, _ = run(est, t, partner(t, duration, *PARTNERS["new_turned"]), skip=(t_drop, t_drop + 0.3))
    check_bounded(s)  # held during the dropout, caught up by at most max_step per update
    assert s[np.argmax(t >= t_drop + 0.29)] == s[np.argmax(t >= t_drop)]
    assert abs(arrival_error(t, s, T_ON + duration, duration)) < 10.0


@pytest.mark.parametrize("pace", (0.5, 1.0, 2.0))
def test_brief_reversal(leader, pace):
    est = DiscreteProgressEstimator(leader)
    duration = leader.duration / pace
    t = np.arange(0.0, T_ON + duration + 1.5, DT)
    args = PARTNERS["new_turned"]
    poses = partner(t, duration, *args)
    tr = T_ON + 0.4 * duration
    i = int(np.argmax(t >= tr))
    back = (t >= tr) & (t < tr + 0.2)
    d = poses[i + 1, :3] - poses[i, :3]
    d /= np.linalg.norm(d)
    w = np.interp(t[back], [tr, tr + 0.1, tr + 0.2], [0.0, 1.0, 0.0])
    poses[back] = poses[i]
    poses[back, :3] -= 0.03 * w[:, None] * d          # 3 cm back and forth again in 0.2 s
    after = t >= tr + 0.2
    poses[after] = partner(t[after] - 0.2, duration, *args)
    s, modes = run(est, t, poses)
    check_bounded(s)
    # holds while it reverses (after the lag compensation's overshoot: up to 0.08 at 2x)
    assert np.ptp(s[back]) < 0.1
    assert abs(arrival_error(t, s, T_ON + duration + 0.2, duration)) < 10.0
    assert modes[-1] == "partner"


@pytest.mark.parametrize("noise", (0.0, 0.005))
def test_still_partner_falls_back_to_time(leader, noise):
    est = DiscreteProgressEstimator(leader)
    t = np.arange(0.0, 4.0, DT)
    poses = np.tile([0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], (len(t), 1))
    poses[:, :3] += np.random.default_rng(1).normal(0.0, noise, (len(t), 3))
    s, modes = run(est, t, poses)
    timeout = DEFAULTS["start_timeout"] * leader.duration
    switch = int(np.argmax(np.array(modes) == "time"))
    assert modes[-1] == "time" and est.reason == "no onset"
    assert abs(t[switch] - timeout) <= 2 * DT
    assert np.all(s[:switch] == 0.0)
    check_bounded(s)
    # then the demonstrated pace (after the speed ramp)
    assert est.speed == 1.0
    assert s[-1] == pytest.approx((t[-1] - timeout - DEFAULTS["ramp_s"] / 2) / leader.duration, abs=0.02)


def test_other_motions_fall_back_to_time(leader):
    est = DiscreteProgressEstimator(leader)
    t = np.arange(0.0, 4.0, DT)
    rest = np.tile([0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], (len(t), 1))
    waving = rest.copy()
    waving[:, 0] += 0.15 * np.sin(2 * np.pi * t)
    waving[:, 1] += 0.15 * (1 - np.cos(2 * np.pi * t))
    away = rest.copy()
    away[:, 0] += 0.5 * t
    for poses, reason in ((waving, "moving back"), (away, "too far")):
        s, modes = run(est, t, poses)
        assert modes[-1] == "time" and est.reason == reason
        check_bounded(s)


def test_deterministic(leader):
    duration = leader.duration / 1.3
    t = np.arange(0.0, T_ON + duration + 1.0, DT)
    poses = partner(t, duration, *PARTNERS["long_turned"])
    poses[:, :3] += np.random.default_rng(5).normal(0.0, 0.005, (len(t), 3))
    a, _ = run(DiscreteProgressEstimator(leader), t, poses)
    est = DiscreteProgressEstimator(leader)
    b, _ = run(est, t, poses)
    c, _ = run(est, t, poses)  # a reset estimator is a new one
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_update_is_cheap(leader):
    est = DiscreteProgressEstimator(leader)
    t = np.arange(0.0, T_ON + leader.duration + 1.0, 0.001)
    poses = list(partner(t, leader.duration, *PARTNERS["new_turned"]))
    best = np.inf
    for _ in range(3):
        est.reset(0.0, poses[0])
        t0 = time.perf_counter()
        for tk, p in zip(t, poses):
            est.update(tk, p)
        best = min(best, (time.perf_counter() - t0) / len(t))
    print(f"update: {best * 1e6:.2f} us per call (1 kHz, a new pose every call)")
    assert best < 20e-6


@pytest.mark.parametrize("pace", (0.8, 1.25))
def test_tracking_gaps_at_1khz_are_not_pauses(leader, pace):
    """
    A 1 kHz stream that repeats the last pose for 15 ms now and then (a loaded tracker) keeps pace.

    Every 150 ms the partner's pose is held for 15 ms (the caller gets the last pose again, as a
    control loop faster than its tracker does), and the motion goes on where it would be. Taken for
    a pause, each gap would hold the speed profile until the speed came back to its peak, which a
    decelerating partner never does: the follower would arrive late by far more than 10 %.
    """
    dt = 0.001
    est = DiscreteProgressEstimator(leader)
    duration = leader.duration / pace
    t = np.arange(0.0, T_ON + duration + 1.5, dt)
    poses = partner(t, duration, *PARTNERS["new_turned"])
    k = np.arange(t.size)
    held = (k % 150) < 15
    last = np.maximum.accumulate(np.where(held, 0, k))  # the index of the last fresh pose
    s, modes = run(est, t, poses[last])
    err = arrival_error(t, s, T_ON + duration, duration)
    print(f"pace {pace}, 15 ms gaps every 150 ms at 1 kHz: arrival error {err:.1f} % of the motion time")
    assert abs(err) < 10.0, err
    assert modes[-1] == "partner"
    check_bounded(s)
