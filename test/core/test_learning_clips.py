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
Learning from clips as they are recorded (:mod:`ccdmp_ros.core.learning`): where the follower's motion ends.

A receiver's hand that takes the object is then carried on with it: its local motion ends where it
comes to rest in the leader's frame, not at the end of the clip, so the handover's timing is
learned and not the carrying away. A clip can be cut by time.
"""

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_frame import LeaderFrame
from ccdmp_ros.core.learning import (closest_approach, cut_demonstration, learn_ccdmp, learn_ccdmp_demonstrations,
                                     rest_onset)
from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.experiments.demos import min_jerk, poses

RATE = 100.0


def carried_handover(meet_share=0.6, duration=3.0, noise_m=0.0, seed=0):
    """
    Return a partner's hand moving on at 0.3 m/s for the whole clip, met by the receiver at ``meet_share`` of it.

    From then on the receiver's hand holds the object, 8 cm in front of the partner's hand, and is carried on.
    """
    t = np.arange(0.0, duration + 1e-9, 1 / RATE)
    lead_p = np.column_stack([0.8 - 0.3 * t, 0.1 * t, np.full(t.size, 1.0)])
    leader = poses(lead_p)
    hold = np.array([-0.08, 0.0, 0.0])
    start_local = np.array([-0.9, -0.4, -0.2])
    s = min_jerk(np.clip(t / (meet_share * duration), 0.0, 1.0))[:, None]
    local = start_local + s * (hold - start_local)
    follower = poses(lead_p + local)
    if noise_m:
        follower[:, :3] += np.random.default_rng(seed).normal(0.0, noise_m, (t.size, 3))
    return t, leader, follower


def test_the_local_motion_ends_where_the_receiver_takes_the_object():
    """Met at 1.8 s of a 3 s clip and carried on: the follower's primitive lasts about 1.8 s, not 3 s."""
    t, leader, follower = carried_handover()
    model, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader))
    # the rest starts within 1 mm of the hold: a minimum-jerk approach of 1 m is there 6 % before the meeting
    assert abs(report["follower_end_s"] - 1.8) < 1.8 * 0.06, report["follower_end_s"]
    assert abs(model.levels[1].duration - report["follower_end_s"]) < 1e-9
    assert report["rmse_m"] < 0.002
    clip, clip_report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader), follower_end="clip")
    assert clip_report["follower_end_s"] == pytest.approx(3.0) and clip.levels[1].duration == pytest.approx(3.0)
    # run with the partner: the follower takes the object 1.8 s in and is carried on with it, 8 cm in front of the hand
    f, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    miss = np.linalg.norm(to_frame(leader, f)[:, :3] - [-0.08, 0.0, 0.0], axis=1)
    assert miss[t >= 1.9].max() < 0.005, miss[t >= 1.9].max()
    assert miss[t <= 1.5].min() > 0.02  # and not before: it takes as long as the demonstrated receiver
    # the run's natural end is the handover, not the end of the recording
    assert model.natural_duration() == pytest.approx(3.0)  # the leader's own primitive still spans the clip
    assert clip.levels[1].duration - model.levels[1].duration > 1.0


def test_a_noisy_hold_is_still_a_rest():
    """
    3 cm of tracking noise on the receiver's hand (a body tracker): the rest is found from where the hand stays.

    Up to 0.35 s early: the last 4 cm of the approach take 0.3 s and lie within what the noise leaves after averaging.
    """
    t, leader, follower = carried_handover(noise_m=0.03, seed=3)
    k, where = rest_onset(t, to_frame(leader, follower)[:, :3])
    assert 1.8 - 0.35 < t[k] < 1.8 + 0.1, t[k]
    assert np.linalg.norm(where - [-0.08, 0.0, 0.0]) < 0.02


def test_a_reach_that_ends_with_the_clip_is_not_cut():
    """No hold at the end (the clip stops when the hand arrives): the whole clip is the follower's motion."""
    t, leader, follower = carried_handover(meet_share=1.0)
    assert rest_onset(t, to_frame(leader, follower)[:, :3]) is None
    _, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader))
    assert report["follower_end_s"] == pytest.approx(3.0)


def test_a_clip_is_cut_by_time():
    t, leader, _ = carried_handover()
    tc, pc = cut_demonstration((t + 100.0, leader), 0.5, 2.0)
    assert tc[0] == pytest.approx(100.5) and tc[-1] == pytest.approx(102.0) and len(tc) == len(pc) == 151
    assert cut_demonstration((t, leader))[0] is t
    for args, word in (((5.0, None), "keeps 0 samples"), ((-1.0, None), "start"), ((None, float("nan")), "end"),
                       ((2.0, 1.0), "keeps 0 samples"), ((True, None), "start")):
        with pytest.raises(CCDMPError) as err:
            cut_demonstration((t, leader), *args)
        assert word in str(err.value) and "\n" not in str(err.value)


def test_an_unknown_follower_end_is_refused():
    t, leader, follower = carried_handover()
    with pytest.raises(CCDMPError, match="follower end"):
        learn_ccdmp("discrete-discrete", (t, follower), (t, leader), follower_end="goal")


def _partner_demo(rng, duration, goal_local, start=(0.9, 0.4, 1.0), yaw=0.0):
    """Return a partner's hand moving 40 cm and a receiver meeting it at ``goal_local`` in its frame at the end."""
    t = np.arange(0.0, duration + 1e-9, 1 / RATE)
    s = min_jerk(t / duration)[:, None]
    start = np.asarray(start, dtype=float)
    direction = np.array([np.cos(yaw), np.sin(yaw), 0.0])
    leader = poses(start - 0.4 * s * direction)
    local_start = np.array([-0.7, -0.3, -0.1])
    local = local_start + s * (goal_local - local_start)
    return t, leader, poses(leader[:, :3] + local)


def test_several_demonstrations_average_the_local_goal_and_keep_the_spread():
    """
    Five partners from different places at their own pace, each receiver meeting the hand 3 cm off the mean.

    The model's local goal is the demonstrations' mean (within the noise of five), its duration their mean,
    and the spread between them is reported: what a single demonstration cannot know.
    """
    rng = np.random.default_rng(11)
    mean_goal = np.array([-0.08, 0.0, 0.02])
    durations = [1.6, 1.8, 2.0, 2.2, 2.4]
    goals = [mean_goal + rng.normal(0.0, 0.03, 3) for _ in durations]
    demos = []
    for d, g, k in zip(durations, goals, range(5)):
        t, leader, follower = _partner_demo(rng, d, g, start=(0.9 - 0.1 * k, 0.4 + 0.05 * k, 1.0), yaw=0.2 * k)
        demos.append(((t, follower), (t, leader)))
    model, report = learn_ccdmp_demonstrations("discrete-discrete", demos, leader_frame=LeaderFrame("position"))
    local_goal = model.levels[1].primitive.primitive.goal[:3]
    assert np.linalg.norm(local_goal - np.mean(goals, axis=0)) < 2e-3
    assert model.levels[1].duration == pytest.approx(np.mean(durations), abs=0.02)
    rms = float(np.sqrt(np.mean(np.sum((np.array(goals) - np.mean(goals, axis=0)) ** 2, axis=1))))
    assert report["spread_end_m"] == pytest.approx(rms, rel=0.05)
    assert report["demonstrations"] == 5 and len(report["per_demonstration"]) == 5
    # each demonstration run again with its partner: reported, and at most as far off as its goal and its pace make it
    for p, g, d in zip(report["per_demonstration"], goals, durations):
        assert p["duration_s"] == pytest.approx(d, abs=0.011)
        assert np.linalg.norm(g - np.mean(goals, axis=0)) - 0.01 < p["end_error_m"] < 0.3, p
    # with one demonstration the model ends on that one's goal
    one, _ = learn_ccdmp_demonstrations("discrete-discrete", demos[:1], leader_frame=LeaderFrame("position"))
    assert np.linalg.norm(one.levels[1].primitive.primitive.goal[:3] - goals[0]) < 2e-3


def test_several_demonstrations_predict_new_partners_better_than_one():
    """
    Ten demonstrations against each one alone, every receiver's goal 4 cm (per axis) off the mean: twenty new partners.

    The mean goal is the best guess: its median miss is about 1.54 sigma (64 mm), a single demonstration's sqrt(2)
    times that (one random goal guessing another).
    """
    rng = np.random.default_rng(5)
    mean_goal = np.array([-0.08, 0.0, 0.02])

    def demo():
        d = rng.uniform(1.6, 2.4)
        t, leader, follower = _partner_demo(rng, d, mean_goal + rng.normal(0.0, 0.04, 3),
                                            start=rng.uniform([0.6, 0.2, 0.9], [1.0, 0.6, 1.1]),
                                            yaw=rng.uniform(-0.5, 0.5))
        return ((t, follower), (t, leader))

    train = [demo() for _ in range(10)]
    new = [demo() for _ in range(20)]
    frame = LeaderFrame("position")

    def end_errors(model):
        """Median distance from each new receiver's end, the partner held at its end pose 1.5 s longer."""
        out = []
        for (t, follower), (_, leader) in new:
            tt = np.arange(0.0, t[-1] + 1.5, 1 / RATE)
            held = np.vstack([leader, np.tile(leader[-1], (tt.size - t.size, 1))])
            f, _, _ = model.rollout(tt, leader_poses=held, follower_start=follower[0])
            out.append(np.linalg.norm(f[-1, :3] - follower[-1, :3]))
        return np.median(out)

    several, _ = learn_ccdmp_demonstrations("discrete-discrete", train, leader_frame=frame)
    singles = [end_errors(learn_ccdmp_demonstrations("discrete-discrete", [d], leader_frame=frame)[0])
               for d in train[:5]]
    got = end_errors(several)
    assert got < np.median(singles) / 1.2 and got < 1.54 * 0.04 * 1.25, (got, singles)


def test_several_demonstrations_refuse_what_they_cannot_average():
    rng = np.random.default_rng(0)
    t, leader, follower = _partner_demo(rng, 2.0, np.array([-0.08, 0.0, 0.0]))
    pair = ((t, follower), (t, leader))
    for mode, demos, word in (("discrete-discrete", [], "at least one"),
                              ("discrete-periodic", [pair, pair], "only discrete followers"),
                              ("discrete-discrete", [pair, ((t, follower), None)], "each needs its leader"),
                              ("discrete-discrete", [pair, (1, 2, 3)], "demonstration 2")):
        with pytest.raises(CCDMPError) as err:
            learn_ccdmp_demonstrations(mode, demos)
        assert word in str(err.value) and "\n" not in str(err.value)


def test_a_handover_can_end_where_the_hand_comes_closest():
    """A tracked wrist takes the object 5 cm from it at 1.5 s and is carried 15 cm off: ``closest`` ends at 1.5 s."""
    t = np.arange(0.0, 3.0 + 1e-9, 1 / RATE)
    leader = poses(np.column_stack([0.8 - 0.3 * t, 0.1 * t, np.full(t.size, 1.0)]))
    near = np.array([-0.05, 0.0, 0.0])
    s = min_jerk(np.clip(t / 1.5, 0, 1))[:, None]
    after = min_jerk(np.clip((t - 1.5) / 1.0, 0, 1))[:, None]
    local = np.array([-0.9, -0.4, -0.2]) + s * (near - [-0.9, -0.4, -0.2]) + after * np.array([-0.15, 0.0, 0.0])
    follower = poses(leader[:, :3] + local)
    assert closest_approach(t, local) == pytest.approx(150, abs=2)
    _, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader), follower_end="closest")
    assert report["follower_end_s"] == pytest.approx(1.5, abs=0.02)


def test_a_follower_is_not_refused_for_its_own_tracking_jitter():
    """
    A body tracker's wrist (25 mm of noise per axis at 30 Hz): the fit smooths the noise, learn keeps it.

    The limit is three times the demonstration's own jitter (at most 150 mm); a clean demonstration keeps 50 mm.
    """
    t = np.arange(0.0, 3.0 + 1e-9, 1 / 30)
    leader = poses(np.column_stack([0.8 - 0.3 * t, 0.1 * t, np.full(t.size, 1.0)]))
    s = min_jerk(t / 3.0)[:, None]
    local = np.array([-1.5, -0.4, -0.2]) + s * np.array([1.42, 0.4, 0.2])
    clean = poses(leader[:, :3] + local)
    noisy = clean.copy()
    noisy[:, :3] += np.random.default_rng(2).normal(0.0, 0.025, (t.size, 3))
    model, report = learn_ccdmp("discrete-discrete", (t, noisy), (t, leader), position_only=True)
    assert 0.025 < report["jitter_m"] < 0.05 and report["rmse_limit_m"] > report["rmse_m"] > 0.02
    # what it learned is the motion under the noise
    f, _, _ = model.rollout(t, leader_poses=leader, follower_start=noisy[0])
    assert np.sqrt(np.mean(np.sum((f[:, :3] - clean[:, :3]) ** 2, axis=1))) < 0.035
    _, clean_report = learn_ccdmp("discrete-discrete", (t, clean), (t, leader))
    assert clean_report["rmse_limit_m"] == pytest.approx(0.05)


def test_a_position_only_follower_keeps_the_orientation_it_starts_with():
    """A skeleton keypoint has no orientation: none is learned, and the follower keeps its start orientation."""
    from ccdmp_ros.io.model_file import model_from_dict, model_to_dict

    t, leader, follower = carried_handover()
    turning = leader.copy()
    turning[:, 3:] = np.array([[0.0, 0.0, np.sin(a / 2), np.cos(a / 2)] for a in np.linspace(0, 1.0, t.size)])
    model, report = learn_ccdmp("discrete-discrete", (t, follower), (t, turning), position_only=True)
    assert report["position_only"] and model.levels[1].position_only
    start = follower[0].copy()
    start[3:] = [0.0, 0.0, np.sin(0.35), np.cos(0.35)]  # the robot's hand, turned 40 degrees
    f, _, _ = model.rollout(t, leader_poses=turning, follower_start=start)
    assert np.abs(f[:, 3:] - start[3:]).max() < 1e-12
    model.reset(t[0], follower_start=start, leader_pose=turning[0])
    for k in range(0, t.size, 10):
        pose, twist = model.step(float(t[k]), turning[k])
        assert np.abs(pose[3:] - start[3:]).max() < 1e-12 and np.all(twist[3:] == 0.0)
    back = model_from_dict(model_to_dict(model))
    assert back.levels[1].position_only and not back.levels[0].position_only
    doc = model_to_dict(model)
    doc["levels"][1]["position_only"] = "yes"
    with pytest.raises(CCDMPError, match="position_only"):
        model_from_dict(doc)


def test_a_clip_that_ends_moving_has_no_rest():
    """Cut out of a reach while the hand still moves at 1-2 m/s: no rest, the whole clip is learned (not 128 mm off)."""
    t = np.arange(0.0, 2.0 + 1e-9, 1 / 30)
    leader = poses(np.column_stack([0.8 - 0.3 * t, 0.1 * t, np.full(t.size, 1.0)]))
    s = min_jerk(0.1 + 0.7 * t / 2.0)[:, None]  # the middle of a reach: moving at both ends
    local = np.array([-1.2, -0.4, -0.2]) + s * np.array([1.1, 0.4, 0.2])
    follower = poses(leader[:, :3] + local)
    follower[:, :3] += np.random.default_rng(0).normal(0.0, 0.002, (t.size, 3))
    assert rest_onset(t, local) is None
    _, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader))
    assert report["follower_end_s"] == pytest.approx(2.0) and report["rmse_m"] < 0.02
