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

""":func:`run_demo`: the demo's steps in order, one function each (see :mod:`ccdmp_ros.demo`)."""
from __future__ import annotations

from dataclasses import dataclass
import json
import os
from pathlib import Path
import shutil
import time

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import compose, to_frame
from ccdmp_ros.demo.plot import plot
from ccdmp_ros.demo.probe import close_all, Probe, Recorder
from ccdmp_ros.demo.processes import check_all, check_clean_exit, setup_env, start_nodes
from ccdmp_ros.demo.scenario import (demonstration, FRAME, GOAL_TOPIC, HOLD_S, LEADER_TOPIC, partner_motion,
                                     PARTNER_TOPIC, RATE_HZ, ROBOT_TOPIC, run_times, TAIL_S)
from ccdmp_ros.demo.summary import summarise

#: What a run writes into its folder (an earlier run's are removed first, nothing else is).
OUTPUTS = ("demonstration", "run", "model.yaml", "plot.png", "summary.json", "logs")
#: The topics recorded into the bag ``run``.
RUN_TOPICS = (PARTNER_TOPIC, LEADER_TOPIC, GOAL_TOPIC)
#: The services the demo calls; it waits until all of them exist.
SERVICES = frozenset({"/ccdmp_learner/learn", "/ccdmp_learner/set_parameters", "/ccdmp/reload",
                      "/ccdmp/start", "/ccdmp/stop", "/ccdmp/set_parameters"})
#: The partner stream must come through leader_tracker within this long (s).
TRACKER_TIMEOUT_S = 10.0
#: At least this many goals make a run.
MIN_GOALS = 10


@dataclass
class Demonstration:
    """The synthesised demonstration as written to the bag ``demonstration``."""

    t: np.ndarray
    partner: np.ndarray
    robot: np.ndarray
    bag: Path
    offset: np.ndarray  # the demonstrated handover pose in the partner's last frame


@dataclass
class Live:
    """
    What the run through the nodes returned.

    The learner's and the nodes' replies, what the demo's node sent and received.
    """

    learn: dict
    reload: str
    start: str
    sent: list
    leader: list
    goals: list


def run_demo(out_dir="ccdmp-demo") -> dict:
    """
    Run the handover demo (see :mod:`ccdmp_ros.demo`) and return its summary.

    Parameters
    ----------
    out_dir : str or os.PathLike
        Output folder (created; earlier demo outputs in it are replaced).

    Returns
    -------
    dict
        The content of ``summary.json``: ``final_distance_m`` (final follower goal to the
        handover pose = final partner pose composed with the demonstrated offset),
        ``final_local_offset`` / ``demonstrated_offset`` (the follower in the final partner frame,
        x y z in m), ``final_angle_deg``, ``rate_hz`` (goal stream from receive times),
        ``latency_ms`` (p50, p99), ``goals``, ``learn`` (the learner's JSON), paths, ...

    Raises
    ------
    CCDMPError
        One-line reason when any step fails (all child processes are stopped first).

    """
    t_begin = time.monotonic()
    env = setup_env()
    out = prepare(out_dir)
    demo = write_demonstration(out)
    live = run_nodes(out, env, demo.bag)
    summary = summarise(live.sent, live.leader, live.goals, demo.offset, live.learn)
    summary.update(outputs(out, demo, live))
    summary["wall_time_s"] = round(time.monotonic() - t_begin, 2)
    plot(out / "plot.png", demo.t, demo.partner, demo.robot, np.array([p for _, p in live.sent]),
         np.array([g[2] for g in live.goals]), compose(live.sent[-1][1], demo.offset))
    summary["wall_time_s"] = round(time.monotonic() - t_begin, 2)
    _write_json(out / "summary.json", summary)
    return summary


def prepare(out_dir) -> Path:
    """Return the output folder, resolved and created, an earlier run's :data:`OUTPUTS` removed."""
    out = Path(out_dir).resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
        for name in OUTPUTS:
            _remove(out / name)
        (out / "logs").mkdir()
    except OSError as exc:
        raise CCDMPError(f"cannot prepare output folder {str(out)!r}: {exc.strerror or exc}") from exc
    return out


def _remove(p: Path) -> None:
    if p.is_dir() and not p.is_symlink():
        shutil.rmtree(p)
    elif p.exists() or p.is_symlink():
        p.unlink()


def write_demonstration(out: Path) -> Demonstration:
    """Synthesise the demonstration and write it as the bag ``out/demonstration``."""
    from ccdmp_ros.io.bags import write_pose_bag

    t, partner, robot = demonstration()
    bag = out / "demonstration"
    write_pose_bag(bag, {PARTNER_TOPIC: (t, partner, FRAME), ROBOT_TOPIC: (t, robot, FRAME)})
    return Demonstration(t, partner, robot, bag, to_frame(partner[-1], robot[-1]))


def node_specs(out: Path) -> list:
    """``(name, module, parameters)`` of the three nodes: tracker, learner, ccdmp."""
    return [
        ("leader_tracker", "leader_tracker", {
            "partner_topics": [PARTNER_TOPIC], "output_topic": LEADER_TOPIC,
            "world_frame": FRAME, "rate_hz": RATE_HZ, "stale_timeout_s": 0.5}),
        ("ccdmp_learner", "ccdmp_learner", {
            "model_dir": str(out), "output_path": str(out / "model.yaml"),
            "leader_topic": PARTNER_TOPIC, "follower_topic": ROBOT_TOPIC,
            "mode": "discrete-discrete", "n_basis": 30}),
        ("ccdmp_node", "ccdmp_node", {
            "rate_hz": RATE_HZ, "leader_topic": LEADER_TOPIC, "goal_topic": GOAL_TOPIC,
            "leader_source": "topic", "world_frame": FRAME, "autostart": False,
            "stale_timeout_s": 0.5}),
    ]


def run_nodes(out: Path, env: dict, demo_bag: Path) -> Live:
    """
    Start the nodes, learn and load the model through them, stream the new partner motion while recording it.

    Every process is stopped at the end, also on failure.
    """
    from ccdmp_ros.ros.session import RosSession

    children = start_nodes(node_specs(out), env, out / "logs")
    session = recorder = None
    try:
        session = RosSession(f"ccdmp_demo_{os.getpid()}")
        probe = Probe(session)
        probe.children = children
        probe.wait(lambda: SERVICES <= _services(probe.node), 30.0, "the nodes' services", children)
        learn, reload_msg = learn_and_load(probe, demo_bag, out / "model.yaml")
        # the clients of the run's services made now: a new client is a discovery in every process, and
        # one made while the partner streams was followed by a tracker silent for a third of a second
        for service in ("/ccdmp/start", "/ccdmp/stop"):
            probe.session.wait_for_service(service)
        recorder = Recorder(out / "run", RUN_TOPICS)
        recorder.start()
        wait_for_readers(probe, recorder)
        hold_until_tracked(probe)
        start_msg = probe.trigger("/ccdmp/start")
        sent = stream_partner(probe)
        goals = finish_run(probe, recorder, out / "run")
        recorder = None
    finally:
        status = close_all(recorder, session, children)
    check_clean_exit(status)
    if len(goals) < MIN_GOALS:
        raise CCDMPError(f"only {len(goals)} goals received on {GOAL_TOPIC}")
    return Live(learn, reload_msg, start_msg, sent, list(probe.leader), goals)


def _services(node) -> set:
    return {name for name, _types in node.get_service_names_and_types()}


def learn_and_load(probe, demo_bag: Path, model_path: Path):
    """
    Learn from the demonstration bag through the learner node, load the model into ccdmp.

    ``(the learner's JSON, ccdmp's reload message)``.
    """
    probe.set_params("ccdmp_learner", {"bag_path": str(demo_bag)})
    learn_msg = probe.trigger("/ccdmp_learner/learn", timeout=60.0)
    try:
        learn = json.loads(learn_msg)
    except ValueError:
        learn = {"message": learn_msg}
    if not model_path.is_file():
        raise CCDMPError(f"/ccdmp_learner/learn succeeded but wrote no {model_path}")
    probe.set_params("ccdmp", {"model_path": str(model_path)})
    return learn, probe.trigger("/ccdmp/reload")


def wait_for_readers(probe, recorder) -> None:
    """
    Wait for the recorder, then for every reader: ``/partner/pose`` tracker + recorder.

    ``/ccdmp/leader_pose`` ccdmp + recorder + probe; ``/ccdmp/follower_goal`` recorder + probe.
    """
    graph, children = probe.node, probe.children
    probe.wait(recorder.ready.is_set, 15.0, "the recorder to subscribe", children)
    probe.wait(lambda: (probe.partner_pub.get_subscription_count() >= 2
                        and graph.count_subscribers(LEADER_TOPIC) >= 3
                        and graph.count_subscribers(GOAL_TOPIC) >= 2
                        and graph.count_publishers(GOAL_TOPIC) >= 1), 15.0,
               "the topics to match", children)


def hold_until_tracked(probe) -> None:
    """
    Publish the partner's start pose at the rate for :data:`HOLD_S`.

    And on until the tracker's output reaches the probe.
    """
    first = partner_motion(0.0)[0]
    period = 1.0 / RATE_HZ
    t0 = time.monotonic()
    k = 0
    while time.monotonic() - t0 < HOLD_S or not probe.leader:
        if time.monotonic() - t0 > TRACKER_TIMEOUT_S:
            check_all(probe.children)
            raise CCDMPError(f"no pose on {LEADER_TOPIC} from leader_tracker within {TRACKER_TIMEOUT_S:g} s")
        probe.publish(first)
        k += 1
        probe.spin_until_time(t0 + k * period)


def stream_partner(probe) -> list:
    """Publish the new partner motion in real time; ``[(stamp s, pose)]`` as sent."""
    period = 1.0 / RATE_HZ
    poses = partner_motion(run_times())
    sent = []
    t1 = time.monotonic()
    for i, pose in enumerate(poses):
        probe.spin_until_time(t1 + i * period)
        sent.append((probe.publish(pose), pose))
        if i % 25 == 0:
            check_all(probe.children)
    return sent


def finish_run(probe, recorder, run_bag: Path) -> list:
    """Collect the goals for :data:`TAIL_S` more, stop ccdmp, close the bag; the goals received."""
    probe.spin_until_time(time.monotonic() + TAIL_S)
    goals = list(probe.goals)
    probe.trigger("/ccdmp/stop")
    probe.spin_until_time(time.monotonic() + 0.05)
    check_all(probe.children)
    recorder.stop()
    if recorder.rc != 0:
        raise CCDMPError(f"recording {run_bag} failed (status {recorder.rc})")
    return goals


def outputs(out: Path, demo: Demonstration, live: Live) -> dict:
    """Return the summary's entries about the files: paths, the run bag's message counts read back."""
    from ccdmp_ros.io.bags import read_pose_topic

    run_bag = out / "run"
    return {
        "out_dir": str(out),
        "demonstration_bag": str(demo.bag),
        "run_bag": str(run_bag),
        "run_bag_messages": {topic: int(len(read_pose_topic(run_bag, topic)[0])) for topic in RUN_TOPICS},
        "model": str(out / "model.yaml"),
        "plot": str(out / "plot.png"),
        "reload": live.reload,
        "start": live.start,
        "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]),
    }


def _write_json(path: Path, value) -> None:
    tmp = path.with_name(path.name + ".tmp")
    tmp.write_text(json.dumps(value, indent=2) + "\n")
    os.replace(tmp, path)
