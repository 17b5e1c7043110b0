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
How the follower hangs on the leader (:mod:`ccdmp_ros.core.leader_frame`).

Measured on the follower's path: with ``position`` a turning leader does not swing it, with
``heading`` a tilting one does not, the filter takes the leader's orientation noise out of the
follower's frame; online steps and offline rollouts give the same poses; the choice is learned with,
kept in the model file and refused in one line when it is wrong.
"""

import math

import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_frame import LeaderFrame
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.io.model_file import model_from_dict, model_to_dict
from helpers.data import handover_demo, yaw_quat


def _axis_quat(axis, angle):
    axis = np.asarray(axis, dtype=float) / np.linalg.norm(axis)
    return np.r_[math.sin(angle / 2) * axis, math.cos(angle / 2)]


def _learned(attachment="pose", cutoff=None):
    t, leader, follower = handover_demo()
    frame = LeaderFrame(attachment, cutoff)
    model, report = learn_ccdmp("discrete-discrete", (t, follower), (t, leader), leader_frame=frame)
    return model, report, (t, leader, follower)


def _turning(leader, axis, degrees):
    """Return the leader's poses turned about ``axis`` (world) by up to ``degrees`` along the motion."""
    out = leader.copy()
    for k, a in enumerate(np.linspace(0.0, math.radians(degrees), len(leader))):
        out[k, 3:] = quat.multiply(_axis_quat(axis, a), leader[k, 3:])
    return out


def test_a_position_attachment_is_not_swung_by_a_turning_leader():
    """``position``: the leader turning 90 degrees about the vertical leaves the follower's path where it was."""
    model, _, (t, leader, follower) = _learned("position")
    still, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    turned, _, _ = model.rollout(t, leader_poses=_turning(leader, (0, 0, 1), 90.0), follower_start=follower[0])
    assert np.abs(turned[:, :3] - still[:, :3]).max() < 1e-9
    # the same turn with the paper's full pose swings the follower round the hand by decimetres
    full, _, _ = _learned("pose")
    a, _, _ = full.rollout(t, leader_poses=leader, follower_start=follower[0])
    b, _, _ = full.rollout(t, leader_poses=_turning(leader, (0, 0, 1), 90.0), follower_start=follower[0])
    assert np.linalg.norm(b[-1, :3] - a[-1, :3]) > 0.1


def test_a_heading_attachment_turns_with_the_leader_about_the_vertical_only():
    """``heading``: a 40-degree tilt of the leader leaves the follower; a turn about the vertical turns its path."""
    model, _, (t, leader, follower) = _learned("heading")
    still, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    tilted, _, _ = model.rollout(t, leader_poses=_turning(leader, (1, 0, 0), 40.0), follower_start=follower[0])
    assert np.abs(tilted[:, :3] - still[:, :3]).max() < 1e-9
    turned_leader = _turning(leader, (0, 0, 1), 60.0)
    turned, _, _ = model.rollout(t, leader_poses=turned_leader, follower_start=follower[0])
    # the end seen from the turned leader's heading is the end seen from the unturned one's: the shape turned with it
    frame = LeaderFrame("heading")
    end_still = to_frame(frame.frames(t, leader)[-1], still[-1])
    end_turned = to_frame(frame.frames(t, turned_leader)[-1], turned[-1])
    assert np.linalg.norm(end_turned[:3] - end_still[:3]) < 2e-3
    assert np.linalg.norm(turned[-1, :3] - still[-1, :3]) > 0.05


def test_the_orientation_filter_keeps_the_leaders_noise_out_of_the_followers_path():
    """
    5-degree orientation noise of a 30 Hz leader at a 0.5 m lever arm: the 1 Hz filter cuts the follower's jitter 2.5x.

    White noise through a first-order filter keeps ``sqrt(a / (2 - a))`` of its spread (``a = 1 - exp(-2 pi fc dt)``):
    0.32 at 1 Hz and 30 Hz.
    """
    rng = np.random.default_rng(4)
    t = np.arange(0, 3.0, 1 / 30)
    leader = np.tile([0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
    noisy = leader.copy()
    for k in range(t.size):
        noisy[k, 3:] = quat.exp(rng.normal(0.0, math.radians(5.0) / 2, 3))  # about 5 degrees of rotation
    local = np.array([0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])

    def jitter(frame):
        frames = frame.frames(t, noisy)
        pts = frames[:, :3] + quat.rotate(frames[:, 3:], np.tile(local[:3], (t.size, 1)))
        return float(np.sqrt(np.mean(np.sum((pts - pts.mean(axis=0)) ** 2, axis=1))))

    raw, filtered = jitter(LeaderFrame("pose")), jitter(LeaderFrame("pose", 1.0))
    assert raw > 0.03  # 5 degrees at 0.5 m: about 4 cm of swing
    assert filtered < raw / 2.5, (raw, filtered)


def test_the_filter_follows_a_turn_with_its_time_constant():
    """A 90-degree turn of the leader: the filtered frame has turned 1 - 1/e of it one time constant later."""
    fc = 2.0
    tc = 1.0 / (2 * math.pi * fc)
    t = np.arange(0, 1.0, 0.001)
    leader = np.tile([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0], (t.size, 1))
    leader[t >= 0.2, 3:] = yaw_quat(math.pi / 2)
    frames = LeaderFrame("pose", fc).frames(t, leader)
    yaw = 2 * np.arctan2(frames[:, 5], frames[:, 6])
    k = np.searchsorted(t, 0.2 + tc)
    assert abs(yaw[k] - (1 - math.exp(-1)) * math.pi / 2) < math.radians(1.5)
    assert abs(yaw[-1] - math.pi / 2) < math.radians(0.5)
    assert np.all(np.diff(yaw) >= -1e-12)  # a first-order response: no overshoot


@pytest.mark.parametrize("attachment, cutoff", [("pose", None), ("pose", 1.5), ("heading", None),
                                                ("heading", 0.8), ("position", None)])
def test_online_steps_give_the_offline_rollout(attachment, cutoff):
    """Stepped with the observed leader sample by sample, the follower is where the offline rollout puts it."""
    model, _, (t, leader, follower) = _learned(attachment, cutoff)
    turned = _turning(_turning(leader, (0, 0, 1), 70.0), (1, 0, 0), 25.0)
    offline, _, _ = model.rollout(t, leader_poses=turned, follower_start=follower[0])
    model.reset(t[0], follower_start=follower[0], leader_pose=turned[0])
    online = np.array([model.step(float(tk), turned[k])[0].copy() for k, tk in enumerate(t)])
    assert np.abs(online[:, :3] - offline[:, :3]).max() < 1e-6


def test_learning_with_a_position_attachment_ignores_the_leaders_orientation_noise():
    """
    A leader tracked with 8-degree orientation noise: learned on its position, the reproduction stays within 5 mm.

    Learned on its full pose, the noise swings the follower's local path at the lever arm by about 5 cm (as with a
    real giver's hand: 82 mm RMSE against 4 mm without the leader's orientation): a model that jitters with it.
    """
    rng = np.random.default_rng(7)
    t, leader, follower = handover_demo()
    noisy = leader.copy()
    for k in range(t.size):
        noisy[k, 3:] = quat.multiply(quat.exp(rng.normal(0.0, math.radians(8.0) / 2, 3)), leader[k, 3:])
    _, pose_report = learn_ccdmp("discrete-discrete", (t, follower), (t, noisy))
    _, pos_report = learn_ccdmp("discrete-discrete", (t, follower), (t, noisy), leader_frame=LeaderFrame("position"))
    assert pos_report["rmse_m"] < 0.005, pos_report["rmse_m"]
    assert pose_report["jitter_m"] > 0.03 and pose_report["rmse_m"] > 10 * pos_report["rmse_m"], pose_report


def test_the_model_file_keeps_the_choice_and_refuses_a_wrong_one():
    model, _, (t, leader, follower) = _learned("heading", 2.5)
    doc = model_to_dict(model)
    assert doc["leader_frame"] == {"attachment": "heading", "orientation_cutoff_hz": 2.5}
    back = model_from_dict(doc)
    assert back.leader_frame.attachment == "heading" and back.leader_frame.orientation_cutoff_hz == 2.5
    a, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    b, _, _ = back.rollout(t, leader_poses=leader, follower_start=follower[0])
    assert np.abs(a - b).max() < 1e-9
    del doc["leader_frame"]  # a file from before the choice existed: the paper's full pose
    assert model_from_dict(doc).leader_frame.attachment == "pose"
    for bad, word in (({"attachment": "elbow"}, "attachment"), ({"orientation_cutoff_hz": -1.0}, "cutoff"),
                      ({"orientation_cutoff_hz": True}, "cutoff"), ("position", "leader_frame")):
        doc["leader_frame"] = bad
        with pytest.raises(CCDMPError) as err:
            model_from_dict(doc)
        assert word in str(err.value) and "\n" not in str(err.value)


def test_bad_choices_are_refused_in_one_line():
    for args in (("elbow",), ("pose", 0.0), ("pose", float("nan")), ("pose", True), ("pose", 1e6)):
        with pytest.raises(CCDMPError) as err:
            LeaderFrame(*args)
        assert "\n" not in str(err.value)
