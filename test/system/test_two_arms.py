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
Two arms over real DDS: a tracker and a ccdmp node in /left and in /right, one partner, two models.

Four node processes started as a user starts them (``--ros-args -r __ns:=/left --params-file
config/two_arms.yaml``), each arm with its own handover model (learned here from two demonstrations
with different handover offsets), and one partner on ``/partner/pose`` shared by both. Each arm's
goals come out on its own topic and reach its own handover pose; stopping one leaves the other
running; the right arm runs with its leader topic remapped.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time

import numpy as np
import pytest
import yaml

from helpers.data import angle_between, compose, min_jerk, partner_motion, yaw_quat
from helpers.domains import ros_env
from helpers.nodes import log_file, PoseStreamer, process_output, REPO, RosHarness, stop_process
from helpers.rates import tick_rate

pytestmark = [pytest.mark.dds, pytest.mark.slow]

CONFIG = os.path.join(REPO, "config", "two_arms.yaml")

#: Each arm's handover pose in the partner hand's frame (facing the hand): the left hand takes the
#: object 8 cm to the hand's left, the right hand 8 cm to its right and 4 cm higher.
OFFSETS = {
    "/left": np.array([0.12, 0.08, 0.0, 0.0, 0.0, 1.0, 0.0]),
    "/right": np.array([0.10, -0.08, 0.04, 0.0, 0.0, 1.0, 0.0]),
}
#: Where each arm's hand is when the run starts (published on /NS/robot/pose).
STARTS = {
    "/left": np.array([0.1, 0.35, 0.9, 0.0, 0.0, 0.0, 1.0]),
    "/right": np.array([0.1, -0.35, 0.9, 0.0, 0.0, 0.0, 1.0]),
}
#: The right arm's leader topic, remapped on both of its nodes.
RIGHT_REMAP = "ccdmp/leader_pose:=tracked_partner"
#: The partner's hand during the run: still, away from the demonstrated poses, turned by 20 degrees.
PARTNER = np.concatenate([[0.7, 0.05, 1.05], yaw_quat(np.radians(20))])


def handover_demo(offset, start, duration=1.0, rate_hz=100.0):
    """Return a demonstration ``(t, leader, follower)``: the robot hand meets the moving partner at ``offset``."""
    t = np.arange(int(round(duration * rate_hz)) + 1) / rate_hz
    leader = partner_motion(t, duration, (0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30))
    end = compose(leader[-1], offset)
    end_yaw = 2 * np.arctan2(end[5], end[6])
    s = min_jerk(t / duration)[:, None]
    pos = start[:3] + s * (end[:3] - start[:3])
    follower = np.hstack([pos, np.array([yaw_quat(a) for a in s[:, 0] * end_yaw])])
    return t, leader, follower


@pytest.fixture(scope="module")
def models_dir(tmp_path_factory):
    """Return a folder with ``ccdmp_models/left/handover.yaml`` and ``right/handover.yaml`` (the config's paths)."""
    from ccdmp_ros.io import jobs

    root = tmp_path_factory.mktemp("two_arms")
    for ns, offset in OFFSETS.items():
        t, leader, follower = handover_demo(offset, STARTS[ns])
        out = root / "ccdmp_models" / ns.strip("/") / "handover.yaml"  # inside each learner's model_dir
        out.parent.mkdir(parents=True, exist_ok=True)
        result = jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader),
                                    n_basis=30, output=str(out))
        assert result["rmse_m"] < 0.005, result
    return root


def start_arm_node(module, ns, domain, cwd, remaps=()):
    """Start ``python -m ccdmp_ros.nodes.<module> --ros-args -r __ns:=NS --params-file config/two_arms.yaml``."""
    cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args", "-r", f"__ns:={ns}",
           "--params-file", CONFIG]
    for rule in remaps:
        cmd += ["-r", rule]
    log = log_file(f"{module}-{ns.strip('/')}")
    proc = subprocess.Popen(cmd, env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT, cwd=str(cwd))
    proc.log_path = log.name
    return proc


def file_values(ns, node):
    """Return the parameters ``config/two_arms.yaml`` gives node ``node`` in ``ns`` (later keys win)."""
    with open(CONFIG) as f:
        doc = yaml.safe_load(f)
    values = {}
    for key in ("/**", f"/**/{node}", f"{ns}/{node}"):
        values.update(doc.get(key, {}).get("ros__parameters", {}))
    return values


def outputs(procs):
    return "\n".join(f"--- {name}\n{process_output(p)}" for name, p in procs.items())


def final_goal(goals, since):
    window = goals.since(since)
    assert window, "no goals"
    return window[-1][2]


def assert_at_handover(goal, ns):
    expected = compose(PARTNER, OFFSETS[ns])
    err_mm = 1000 * np.linalg.norm(goal[:3] - expected[:3])
    assert err_mm < 5.0, f"{ns}: final goal {err_mm:.2f} mm from its handover pose"
    assert np.degrees(angle_between(goal[3:], expected[3:])) < 2.0, ns


def rate_of(items):
    """Return the goal stream's rate on its node's tick grid (the stamps: the ticks the node ran)."""
    return tick_rate([it[1] for it in items])


def test_two_arms_in_namespaces(models_dir, ros_domain):
    """Two followers, one partner: own goals, own handover poses, stop one and the other runs on."""
    procs = {}
    for ns in OFFSETS:
        remaps = [RIGHT_REMAP] if ns == "/right" else []
        procs[f"{ns}/leader_tracker"] = start_arm_node("leader_tracker", ns, ros_domain, models_dir, remaps)
        procs[f"{ns}/ccdmp"] = start_arm_node("ccdmp_node", ns, ros_domain, models_dir, remaps)
    h = RosHarness(domain_id=ros_domain)
    streams = []
    try:
        goals = {ns: h.poses(f"{ns}/ccdmp/follower_goal") for ns in OFFSETS}
        tracked_right = h.poses("/right/tracked_partner", frame=True)
        partner = PoseStreamer(h.node, "/partner/pose", PARTNER, rate_hz=100.0)
        streams = [partner] + [PoseStreamer(h.node, f"{ns}/robot/pose", STARTS[ns], rate_hz=50.0) for ns in OFFSETS]
        # One partner topic, read by both arms' trackers.
        assert h.wait_for(lambda: partner.pub.get_subscription_count() >= 2, 30), outputs(procs)
        for s in streams:
            s.start()
        assert h.wait_for(lambda: all(g.count() >= 5 for g in goals.values()), 30), outputs(procs)
        t_run = time.monotonic()

        # The file's values, merged per arm, are each node's parameters.
        for name in procs:
            ns, node = name.rsplit("/", 1)
            expected = file_values(ns, node)
            got = h.get_params(f"{ns}/{node}", sorted(expected), timeout=20)
            assert dict(zip(sorted(expected), got)) == expected, name
        # The right arm's leader topic is remapped on both of its nodes; the left one is not.
        assert h.node.count_publishers("/right/tracked_partner") == 1
        assert h.node.count_subscribers("/right/tracked_partner") >= 2  # its ccdmp node and this test
        assert h.node.count_publishers("/right/ccdmp/leader_pose") == 0
        assert h.node.count_publishers("/left/ccdmp/leader_pose") == 1
        np.testing.assert_allclose(tracked_right.last()[2], PARTNER, atol=1e-12)

        # Each arm reaches its own handover pose (the motion lasts 1 s) and holds it.
        time.sleep(max(0.0, t_run + 2.0 - time.monotonic()))
        finals = {ns: final_goal(goals[ns], t_run + 1.5) for ns in OFFSETS}
        for ns in OFFSETS:  # both streams at the config's 100 Hz
            window = goals[ns].since(t_run + 0.5)
            assert 85 <= rate_of(window) <= 115, (ns, rate_of(window))
        for ns, goal in finals.items():
            assert_at_handover(goal, ns)
            # it travelled there from its own start
            assert np.linalg.norm(goals[ns].since(0)[0][2][:3] - goal[:3]) > 0.3, ns
        assert np.linalg.norm(finals["/left"][:3] - finals["/right"][:3]) > 0.1

        # Stop the left arm: its goals stop, the right arm's keep coming at their rate.
        h.trigger("/left/ccdmp/stop", check=True)
        t_stop = time.monotonic()
        time.sleep(1.2)
        late_left = [g for g in goals["/left"].since(t_stop) if g[0] > t_stop + 0.2]
        assert late_left == [], f"{len(late_left)} left goals after /left/ccdmp/stop"
        right = goals["/right"].since(t_stop + 0.2)
        assert len(right) > 80 and 85 <= rate_of(right) <= 115, (len(right), rate_of(right))
        assert_at_handover(right[-1][2], "/right")
    finally:
        for s in streams:
            s.stop()
        h.close()
        rcs = {name: stop_process(p) for name, p in procs.items()}
    assert all(rc == 0 for rc in rcs.values()), outputs(procs)


@pytest.mark.parametrize("ns", ["/left", "/right"])
def test_learner_reads_its_arm(ns, ros_domain):
    """The learner's keys of config/two_arms.yaml apply in its namespace (in-process, no DDS traffic)."""
    import rclpy

    from ccdmp_ros.nodes.ccdmp_learner import LearnerNode

    context = rclpy.Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = LearnerNode(context=context, cli_args=["--ros-args", "-r", f"__ns:={ns}", "--params-file", CONFIG])
        try:
            assert node.get_fully_qualified_name() == f"{ns}/ccdmp_learner"
            shared = file_values(ns, "no_such_node")  # the /** keys, for the nodes that declare them
            for name, value in file_values(ns, "ccdmp_learner").items():
                if name in shared and not node.has_parameter(name):
                    continue
                assert node.get_parameter(name).value == value, name
            assert node.topics() == ("/partner/pose", f"{ns}/robot/pose")
        finally:
            node.recorder.destroy_node()
            node.destroy_node()
    finally:
        rclpy.shutdown(context=context)
