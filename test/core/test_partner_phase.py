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
The canonical clock driven by a periodic partner (issue 9, item 1), offline through the core.

A periodic-periodic model is learned from a bimanual-like demonstration at 1 Hz: the partner
(leader) draws an ellipse with a wobble, the robot (follower) a larger one a quarter cycle ahead.
The partner then moves elsewhere at another tempo; the follower's clock phase must stay in phase
with the partner's true phase (the one its poses were generated with).
"""
import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.partner_phase import PeriodicPhaseEstimator

RATE_HZ = 100.0


def pattern(phi, center=(0.5, 0.0, 1.0), radius=0.05):
    """Return partner poses (n, 7) at phases ``phi`` (cycles): an ellipse with a wobble, level."""
    c = np.asarray(center, dtype=float)
    w = 2 * np.pi * np.asarray(phi, dtype=float)
    n = w.size
    return np.column_stack([c[0] + radius * np.cos(w), c[1] + 0.6 * radius * np.sin(w) + 0.02 * np.sin(2 * w),
                            np.full(n, c[2]), np.zeros((n, 3)), np.ones(n)])


@pytest.fixture(scope="module")
def model():
    t = np.arange(0, 6.0, 1 / RATE_HZ)
    leader = pattern(t)
    follower = pattern(t + 0.25, center=(0.5, 0.3, 1.0), radius=0.08)
    m, _ = learn_ccdmp("periodic-periodic", (t, follower), leader=(t, leader), n_basis=30)
    m.set_clock_source("partner")
    return m


def partner(frequency, duration=14.0, phi0=0.3, center=(0.2, -0.4, 0.9), noise_m=0.0, seed=0):
    """Return (t, true phase, poses) of a partner whose frequency (Hz) is ``frequency(t)``."""
    t = np.arange(0, duration, 1 / RATE_HZ)
    f = np.array([frequency(x) for x in t])
    phi = phi0 + np.concatenate([[0.0], np.cumsum(f[:-1]) / RATE_HZ])
    poses = pattern(phi, center=center)
    poses[:, :3] += np.random.default_rng(seed).normal(0.0, noise_m, (t.size, 3))
    return t, phi, poses


def follow(model, t, poses):
    """Step the model online; return the follower's clock progress (cycles) and the goals."""
    model.reset(t[0], leader_pose=poses[0])
    progress, goals = [], []
    for ti, p in zip(t, poses):
        pose, _ = model.step(float(ti), p)
        progress.append(model.clock.progress[-1])
        goals.append(pose.copy())
    return np.array(progress), np.array(goals)


def phase_error(progress, phi):
    """Follower phase minus partner phase, in cycles within [-0.5, 0.5)."""
    return (progress - phi + 0.5) % 1.0 - 0.5


@pytest.mark.parametrize("ratio", [0.8, 1.0, 1.25])
def test_follower_locks_to_a_slower_or_faster_partner_within_three_cycles(model, ratio):
    t, phi, poses = partner(lambda x: ratio)
    progress, _ = follow(model, t, poses)
    err = phase_error(progress, phi)
    after3 = (phi - phi[0]) >= 3.0
    assert np.abs(err[after3]).max() < 0.05, np.abs(err[after3]).max()
    assert model.estimator.frequency == pytest.approx(ratio, rel=0.03)
    assert model.estimator.mode == "partner"
    # and on time it would not: the same partner against the demonstrated tempo drifts away
    if ratio != 1.0:
        model.set_clock_source("time")
        try:
            on_time, _ = follow(model, t, poses)
        finally:
            model.set_clock_source("partner")
        assert np.abs(phase_error(on_time, phi)[after3]).max() > 0.2


@pytest.mark.parametrize("change", [1.2, 1 / 1.2])
def test_a_20_percent_change_of_tempo_relocks_within_three_cycles(model, change):
    t, phi, poses = partner(lambda x: 1.0 if x < 6.0 else change, duration=16.0)
    progress, _ = follow(model, t, poses)
    err = phase_error(progress, phi)
    cycles_since = phi - phi[np.searchsorted(t, 6.0)]
    assert np.abs(err[(phi - phi[0] >= 3.0) & (cycles_since < 0)]).max() < 0.05  # locked before
    assert np.abs(err[cycles_since >= 3.0]).max() < 0.05  # and again three cycles after
    assert np.abs(err).max() < 0.5


def test_a_partner_that_stops_holds_the_clock_and_the_goal_does_not_jump(model):
    # the partner stops for 1.5 s at 5.3 s (a person's hand still: 1 mm of tracking noise) and goes on
    t = np.arange(0, 12.0, 1 / RATE_HZ)
    phi = np.where(t < 5.3, 0.3 + t, np.where(t < 6.8, 5.6, 0.3 + t - 1.5))
    poses = pattern(phi, center=(0.2, -0.4, 0.9))
    poses[:, :3] += np.random.default_rng(4).normal(0.0, 0.001, (t.size, 3))
    progress, goals = follow(model, t, poses)
    still = (t > 5.6) & (t < 6.8)
    assert np.ptp(progress[still]) < 0.02  # the clock holds
    assert np.ptp(progress[(t >= 5.3) & (t < 6.8)]) < 0.25  # it noticed within a quarter of a cycle
    # no jump in the goal when the partner starts again: steps no larger than while it moved
    steps = np.linalg.norm(np.diff(goals[:, :3], axis=0), axis=1)
    restart = (t[1:] > 6.8) & (t[1:] < 7.5)
    assert steps[restart].max() < 1.5 * steps[t[1:] < 5.3].max()
    err = phase_error(progress, phi)
    assert np.abs(err[t > 6.8 + 3.0]).max() < 0.05  # in phase again three cycles later


def test_noise_dropouts_and_a_brief_reversal_degrade_gracefully(model):
    # 5 mm of noise; the partner turns back for 0.2 s at 9 s (its phase runs backwards, continuously)
    t, phi, poses = partner(lambda x: -1.1 if 9.0 <= x < 9.2 else 1.1, noise_m=0.005)
    # a 0.3 s dropout at 6 s: the tracker republishes its last pose
    drop = (t >= 6.0) & (t < 6.3)
    poses[drop] = poses[np.flatnonzero(drop)[0] - 1]
    progress, goals = follow(model, t, poses)
    assert np.all(np.diff(progress) >= 0.0)  # never backwards
    # never a jump: at most 1.5 times the partner's rate per step (the bounded catch-up)
    assert np.diff(progress).max() <= 1.001 * 1.5 * 2.5 * model.estimator.f_demo / RATE_HZ
    assert np.all(np.isfinite(goals))
    err = phase_error(progress, phi)
    assert np.abs(err[(t > 4.0) & (t < 6.0)]).max() < 0.06  # 5 mm of noise: still within 0.06
    assert np.abs(err[(t > 7.5) & (t < 9.0)]).max() < 0.06  # in phase again soon after the dropout
    assert np.abs(err[t > 9.2 + 3.0 / 1.1]).max() < 0.06  # and three cycles after the reversal


def test_a_partner_three_times_as_fast_saturates_without_jumps(model):
    t, phi, poses = partner(lambda x: 3.0)
    progress, goals = follow(model, t, poses)
    est = model.estimator
    lo, hi = 0.4, 2.5
    assert lo <= est.frequency <= hi  # the estimate stays in its range: the follower cannot go 3x
    # (the follower's progress: the leader's times the ratio of the demonstrated periods, 1 within 0.1 %)
    assert np.all(np.diff(progress) >= 0.0) and np.diff(progress).max() <= 1.001 * 1.5 * hi * est.f_demo / RATE_HZ
    steps = np.linalg.norm(np.diff(goals[:, :3], axis=0), axis=1)
    assert steps.max() < 0.05  # no jump of the goal (5 cm at 100 Hz is 5 m/s)


def test_the_estimate_is_deterministic_and_online_equals_offline(model):
    t, phi, poses = partner(lambda x: 0.9, duration=6.0, noise_m=0.002)
    online, goals = follow(model, t, poses)
    follower, _, _ = model.rollout(t, leader_poses=poses)
    assert np.abs(follower - goals).max() <= 1e-9
    again, _ = follow(model, t, poses)
    assert np.array_equal(online, again)


def test_the_phase_output_carries_the_partner_phase_and_frequency(model):
    t, phi, poses = partner(lambda x: 1.2, duration=6.0)
    follow(model, t, poses)
    ph = model.phase
    assert ph[4] == pytest.approx(1.2, rel=0.03)
    assert abs(((ph[3] / (2 * np.pi) - phi[-1]) + 0.5) % 1.0 - 0.5) < 0.05


def test_partner_clock_needs_an_observed_leader_with_a_primitive(model):
    t = np.arange(0, 6.0, 1 / RATE_HZ)
    m, _ = learn_ccdmp("discrete-periodic", (t, pattern(t)))  # decomposed: the leader is a primitive
    with pytest.raises(CCDMPError, match="observed leader"):
        m.set_clock_source("partner")
    with pytest.raises(CCDMPError, match="clock source must be one of"):
        model.set_clock_source("wall")
    with pytest.raises(CCDMPError, match="periodic primitive"):
        PeriodicPhaseEstimator(None)


# --------------------------------------------------------------------------- a discrete partner (item 2)

@pytest.fixture(scope="module")
def handover():
    from ccdmp_ros.experiments.partner_clock import learn_models

    return learn_models()[1]


def _handover_run(model, pace, pause=None):
    """Return (t, partner arrival, follower local distance to its local goal) for a partner at ``pace``."""
    from ccdmp_ros.core.poses import to_frame
    from ccdmp_ros.experiments.partner_clock import DEMO_S, hand

    duration = DEMO_S / pace
    t = np.arange(0, duration + 3.0, 1 / RATE_HZ)
    motion_t = t if pause is None else np.where(t < pause[0], t, np.maximum(pause[0], t - pause[1]))
    p1 = np.array([0.55, 0.1, 1.0])
    partner = hand(motion_t, duration, (0.8, 0.5, 1.05), p1, np.radians(-10), np.radians(20))
    model.set_clock_source("partner")
    model.reset(0.0, leader_pose=partner[0])
    follower = np.array([model.step(float(ti), p)[0].copy() for ti, p in zip(t, partner)])
    goal = to_frame(model.demonstration["leader"][-1], model.demonstration["follower"][-1])
    local = to_frame(partner, follower)
    return t, partner, np.linalg.norm(local[:, :3] - goal[:3], axis=1), np.linalg.norm(partner[:, :3] - p1, axis=1)


@pytest.mark.parametrize("pace", [0.5, 2.0])
def test_a_discrete_partner_at_half_or_twice_the_pace_brings_the_follower_with_it(handover, pace):
    t, _partner, robot, hand_to_goal = _handover_run(handover, pace)
    duration = 2.0 / pace
    partner_at = t[np.argmax(hand_to_goal <= 0.005)]
    robot_at = t[np.argmax(robot <= 0.005)]
    assert abs(robot_at - partner_at) <= 0.10 * duration, (robot_at, partner_at, duration)
    assert handover.estimator.mode == "partner"


def test_a_discrete_partner_that_pauses_halfway_pauses_the_follower_in_its_frame(handover):
    t, _partner, robot, _ = _handover_run(handover, 1.0, pause=(1.0, 1.0))
    paused = (t > 1.15) & (t < 2.0)  # the partner holds still from 1 s to 2 s
    assert np.ptp(robot[paused]) < 0.005  # the follower holds in the partner's frame (within 5 mm)
    assert robot[t > 2.0].min() < 0.005  # and arrives after the partner went on
