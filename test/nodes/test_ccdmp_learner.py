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

"""ccdmp_learner as its own process: learn from a bag, failures, record then learn."""

from __future__ import annotations

import json
import os
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest

from ccdmp_ros.io.bags import bag_topics, read_pose_topic, write_pose_bag
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, write_handover_bag
from helpers.nodes import process_output, RosHarness, start_node_process, stop_process
from msg_adapters import pose_to_pose_stamped

pytestmark = pytest.mark.dds


@pytest.fixture
def learner(tmp_path, ros_domain):
    domain = ros_domain
    proc = start_node_process("ccdmp_learner", domain, {"model_dir": str(tmp_path / "models")})
    h = RosHarness(domain_id=domain)
    try:
        h.wait_for_service("/ccdmp_learner/learn", timeout=30)
    except AssertionError:
        h.close()
        stop_process(proc)
        raise AssertionError(process_output(proc)) from None
    yield h, proc
    h.close()
    rc = stop_process(proc)
    assert rc == 0, process_output(proc)


def check_handover_model(path):
    """Check that the learned model reproduces the handover: demo leader in, demo handover pose out."""
    from ccdmp_ros.io.model_file import load_model

    model = load_model(path)
    assert model.mode == "discrete-discrete" and model.leader_is_observed
    t, leader, follower = handover_demo()
    tt = np.arange(0, 3.0, 0.01)
    lead = np.vstack([leader, np.repeat(leader[-1:], tt.size - len(leader), axis=0)])
    out, _lead, _levels = model.rollout(tt, leader_poses=lead, follower_start=follower[0])
    expected = compose(leader[-1], HANDOVER_OFFSET)
    assert np.linalg.norm(out[-1, :3] - expected[:3]) < 0.005
    # and it followed the demonstrated path, not just the end point
    assert np.max(np.linalg.norm(out[: len(t), :3] - follower[:, :3], axis=1)) < 0.02


def test_learn_round_trip_and_failures(learner, tmp_path):
    h, proc = learner
    bag = write_handover_bag(str(tmp_path / "demo"))
    output = tmp_path / "models" / "handover.yaml"  # the learner writes only under its model_dir
    h.set_params("ccdmp_learner", {"bag_path": bag, "output_path": str(output)})
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    info = json.loads(r.message)
    assert info["model"] == str(output) and info["mode"] == "discrete-discrete"
    assert info["samples"] == 201 and info["rmse_m"] < 0.005, info
    check_handover_model(str(output))
    good = output.read_bytes()

    short = str(tmp_path / "short")
    t, leader, follower = handover_demo()
    write_pose_bag(short, {"/partner/pose": (t[:2], leader[:2], "world"),
                           "/robot/pose": (t[:2], follower[:2], "world")})
    straight = str(tmp_path / "straight")
    write_pose_bag(straight, {"/robot/pose": (t, follower, "world")})
    (tmp_path / "not_a_bag").mkdir()
    failures = [
        ({"bag_path": str(tmp_path / "nowhere")}, "does not exist"),
        ({"bag_path": str(tmp_path / "not_a_bag")}, "not_a_bag"),
        ({"bag_path": bag, "follower_topic": "/nope"}, "/nope"),
        ({"bag_path": short, "follower_topic": "/robot/pose"}, ""),
        ({"bag_path": straight, "leader_topic": "", "mode": "discrete-discrete"},
         "leader_topic is empty"),
        ({"bag_path": straight, "leader_topic": "", "mode": "discrete-periodic"}, ""),
    ]
    for params, words in failures:
        results = h.set_params("ccdmp_learner", params)
        assert all(x.successful for x in results), [x.reason for x in results]
        r = h.trigger("/ccdmp_learner/learn")
        assert not r.success, (params, r.message)
        assert words in r.message and r.message and "\n" not in r.message, r.message
        # A failed fit never replaces the existing model.
        assert output.read_bytes() == good
    # The node kept serving: a good fit still works, now into a new file under model_dir.
    h.set_params("ccdmp_learner", {"bag_path": bag, "leader_topic": "/partner/pose",
                                   "mode": "discrete-discrete", "output_path": ""})
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message
    new = json.loads(r.message)["model"]
    assert new.startswith(str(tmp_path / "models")) and os.path.exists(new)


def test_learning_options_reach_the_model(learner, tmp_path):
    """smoothing_s, leader_scaling and follower_scaling are the learner's parameters too."""
    import yaml

    h, proc = learner
    bag = write_handover_bag(str(tmp_path / "demo"))
    output = tmp_path / "models" / "options.yaml"
    results = h.set_params("ccdmp_learner", {"bag_path": bag, "output_path": str(output), "smoothing_s": 0.2,
                                             "follower_scaling": "rotation", "leader_scaling": "none"})
    assert all(r.successful for r in results), [r.reason for r in results]
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    assert json.loads(r.message)["smoothing_s"] == pytest.approx(0.21)
    doc = yaml.safe_load(output.read_text())
    assert [lv["primitive"]["scaling"] for lv in doc["levels"]] == ["none", "rotation"]
    for name, value, words in [("smoothing_s", -1.0, "smoothing_s must be a finite number >= 0"),
                               ("follower_scaling", "sideways", "follower_scaling must be one of approach")]:
        (res,) = h.set_params("ccdmp_learner", {name: value})
        assert not res.successful and words in res.reason, res.reason


def test_bad_parameters_refused(learner):
    h, _proc = learner
    for name, value, words in [
        ("mode", "discrete", "mode must be one of discrete-discrete"),
        ("n_basis", 0, "n_basis must be an integer in [2, 1000]"),
        ("n_basis", 12.5, "Wrong parameter type"),
        ("follower_topic", "", "follower_topic must be a topic name"),
        ("leader_topic", "bad topic", "leader_topic must be a valid topic name"),
        ("model_dir", "", "model_dir must be a non-empty string"),
    ]:
        (res,) = h.set_params("ccdmp_learner", {name: value})
        assert not res.successful, (name, value)
        assert words in res.reason, res.reason


def test_record_then_learn(learner, tmp_path):
    h, proc = learner
    r = h.trigger("/ccdmp_learner/record_stop")
    assert not r.success and r.message == "not recording"
    r = h.trigger("/ccdmp_learner/record_start")
    assert r.success, r.message
    # it says at once that nothing publishes the topics yet (the publishers come below)
    assert "/partner/pose (no publisher yet)" in r.message and "/robot/pose (no publisher yet)" in r.message, r.message
    assert not h.trigger("/ccdmp_learner/record_start").success  # already recording
    pa = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
    pr = h.node.create_publisher(PoseStamped, "/robot/pose", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pa.get_subscription_count() >= 1
                      and pr.get_subscription_count() >= 1, 20)
    t, leader, follower = handover_demo()
    # Learning while recording is refused.
    r = h.trigger("/ccdmp_learner/learn")
    assert not r.success and "record_stop" in r.message
    t0 = time.monotonic()
    base = time.time()
    for k in range(len(t)):
        pa.publish(pose_to_pose_stamped(leader[k], base + t[k], "world"))
        pr.publish(pose_to_pose_stamped(follower[k], base + t[k], "world"))
        time.sleep(max(0.0, t0 + (k + 1) * 0.01 - time.monotonic()))
    time.sleep(0.3)
    r = h.trigger("/ccdmp_learner/record_stop")
    assert r.success, r.message
    info = json.loads(r.message)
    assert info["messages"] == {"/partner/pose": len(t), "/robot/pose": len(t)}, info
    # per topic: the count, the span, when it began after record_start, and at rest at both ends (min-jerk)
    for topic in ("/partner/pose", "/robot/pose"):
        rep = info["topics"][topic]
        assert rep["messages"] == len(t) and rep["duration_s"] == pytest.approx(t[-1], abs=0.1), rep
        assert rep["first_after_s"] > 0.0 and rep["starts_moving"] is False and rep["ends_moving"] is False, rep
    (bag,) = h.get_params("ccdmp_learner", ["bag_path"])
    assert bag == info["bag"] and bag.startswith(str(tmp_path / "models"))
    tr, poses, frame = read_pose_topic(bag, "/robot/pose")
    assert frame == "world" and len(tr) == len(t)
    # the bag keeps what the publisher offered (reliable, depth of STREAM_PUB_QOS), not the recorder's guess
    (offered,) = bag_topics(bag)["/robot/pose"].qos
    assert offered.reliability.name == STREAM_PUB_QOS.reliability.name and offered.depth == STREAM_PUB_QOS.depth
    np.testing.assert_allclose(poses[:, :3], follower[:, :3], atol=1e-12)
    np.testing.assert_allclose(tr - tr[0], t, atol=1e-6)

    output = tmp_path / "models" / "recorded.yaml"
    h.set_params("ccdmp_learner", {"output_path": str(output)})
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message
    assert json.loads(r.message)["rmse_m"] < 0.005
    check_handover_model(str(output))

    # A recording that got nothing on a topic fails and leaves bag_path alone.
    h.set_params("ccdmp_learner", {"follower_topic": "/silent/pose"})
    assert h.trigger("/ccdmp_learner/record_start").success
    time.sleep(0.3)
    r = h.trigger("/ccdmp_learner/record_stop")
    assert not r.success and "/silent/pose" in r.message
    assert h.get_params("ccdmp_learner", ["bag_path"]) == [bag]


def _shifted_demo_bag(path, shift, goal_offset):
    """Write the handover with the whole scene moved by ``shift`` and the receiver's end ``goal_offset`` off."""
    t, leader, follower = handover_demo()
    s = (t / t[-1])[:, None] ** 2
    lead = leader.copy()
    lead[:, :3] += shift
    fol = follower.copy()
    fol[:, :3] += shift + s * goal_offset
    write_pose_bag(path, {"/partner/pose": (t, lead, "world"), "/robot/pose": (t, fol, "world")})
    return path


def test_several_demonstrations_from_bags_and_from_collected_recordings(learner, tmp_path):
    """``bag_paths``: one model from three bags, its spread and each one's errors; the learning choices reach it."""
    h, proc = learner
    offsets = [np.array([0.01, 0.0, 0.0]), np.array([-0.01, 0.005, 0.0]), np.array([0.0, -0.005, 0.01])]
    bags = [_shifted_demo_bag(str(tmp_path / f"demo{i}"), np.array([0.1 * i, -0.05 * i, 0.0]), off)
            for i, off in enumerate(offsets)]
    output = tmp_path / "models" / "several.yaml"
    results = h.set_params("ccdmp_learner", {"bag_paths": bags, "output_path": str(output),
                                             "leader_frame": "heading", "follower_end": "clip"})
    assert all(r.successful for r in results), [r.reason for r in results]
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    res = json.loads(r.message)
    assert res["demonstrations"] == 3 and len(res["per_demonstration"]) == 3
    rms = float(np.sqrt(np.mean(np.sum((np.array(offsets) - np.mean(offsets, axis=0)) ** 2, axis=1))))
    assert res["spread_end_m"] == pytest.approx(rms, abs=0.003)
    assert res["leader_frame"]["attachment"] == "heading"
    from ccdmp_ros.io.model_file import load_model

    model = load_model(str(output))
    t, leader, follower = handover_demo()
    f, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    # the mean of the three receivers' ends: 8 mm from the demonstrated one, not any single bag's
    assert np.linalg.norm(f[-1, :3] - (follower[-1, :3] + np.mean(offsets, axis=0))) < 0.004
    # a bag named twice, and one that is not there
    (res_dup,) = h.set_params("ccdmp_learner", {"bag_paths": [bags[0], bags[0]]})
    assert not res_dup.successful and "twice" in res_dup.reason
    h.set_params("ccdmp_learner", {"bag_paths": [bags[0], str(tmp_path / "missing")]})
    r = h.trigger("/ccdmp_learner/learn")
    assert not r.success and "missing" in r.message and "does not exist" in r.message


def test_collected_recordings_learn_together(learner, tmp_path):
    """``collect_recordings``: two record_start/record_stop before one learn give a model of two demonstrations."""
    h, proc = learner
    assert all(r.successful for r in h.set_params("ccdmp_learner", {"collect_recordings": True}))
    pa = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
    pr = h.node.create_publisher(PoseStamped, "/robot/pose", STREAM_PUB_QOS)
    recorded = []
    for shift in (0.0, 0.05):
        assert h.trigger("/ccdmp_learner/record_start").success
        assert h.wait_for(lambda: pa.get_subscription_count() >= 1 and pr.get_subscription_count() >= 1, 20)
        t, leader, follower = handover_demo(duration=1.0)
        base = time.time()
        t0 = time.monotonic()
        for k in range(len(t)):
            pa.publish(pose_to_pose_stamped(leader[k] + [shift, 0, 0, 0, 0, 0, 0], base + t[k], "world"))
            pr.publish(pose_to_pose_stamped(follower[k] + [shift, 0, 0, 0, 0, 0, 0], base + t[k], "world"))
            time.sleep(max(0.0, t0 + (k + 1) * 0.01 - time.monotonic()))
        time.sleep(0.3)
        r = h.trigger("/ccdmp_learner/record_stop")
        assert r.success, r.message
        recorded.append(json.loads(r.message)["bag"])
    (paths,) = h.get_params("ccdmp_learner", ["bag_paths"])
    assert list(paths) == recorded
    h.set_params("ccdmp_learner", {"output_path": str(tmp_path / "models" / "two.yaml")})
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    assert json.loads(r.message)["demonstrations"] == 2


def test_clean_recordings_drops_a_tracking_jump(learner, tmp_path):
    """A follower bag with one sample 0.5 m off (a swapped marker): with clean_recordings it is dropped and said so."""
    t, leader, follower = handover_demo()
    jumped = follower.copy()
    jumped[100, :3] += [0.5, 0.0, 0.0]
    bag = str(tmp_path / "jump")
    write_pose_bag(bag, {"/partner/pose": (t, leader, "world"), "/robot/pose": (t, jumped, "world")})
    output = tmp_path / "models" / "clean.yaml"
    h, proc = learner
    params = {"bag_path": bag, "output_path": str(output), "clean_recordings": True}
    assert all(r.successful for r in h.set_params("ccdmp_learner", params))
    r = h.trigger("/ccdmp_learner/learn")
    assert r.success, r.message + process_output(proc)
    res = json.loads(r.message)
    assert res["follower_import"]["jumps_dropped"] == 1 and res["leader_import"]["jumps_dropped"] == 0
    check_handover_model(str(output))
