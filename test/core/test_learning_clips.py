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
from ccdmp_ros.core.learning import cut_demonstration, learn_ccdmp, rest_onset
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
