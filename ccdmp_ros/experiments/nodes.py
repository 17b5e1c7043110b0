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
Experiment 8: the handover of experiment 1 (case 2, the moving goal) through the real nodes.

The partner's hand motion is written to a rosbag2 bag (100 Hz, held still for :data:`HOLD_S`
first) and replayed with ``ccdmp play`` into ``leader_tracker`` -> ``ccdmp_node`` (separate
processes, localhost DDS, started as ``ccdmp demo`` starts them: :class:`ccdmp_ros.demo.Child`);
the demo's probe node (:class:`ccdmp_ros.demo.Probe`) receives the tracked leader and the goals,
and the demo's recorder (:class:`ccdmp_ros.demo.Recorder`) writes them to the bag ``run``.
The node runs the model learned offline in experiment 1 (``model.yaml``) and starts as soon as
the tracked leader flows; until the bag's own samples come through, the probe holds the partner
at the bag's first pose (see :func:`replay`).

The goals are compared with the offline rollout of the same model (``CCDMP.rollout``, what
``ccdmp rollout --leader BAG:/partner/pose`` computes) on the bag's partner motion, started at
the node's first goal, with the bag's clock mapped onto the nodes' by the median lag of the
tracked samples (``ccdmp play`` runs as a process of its own, so the replay's timing does not
depend on the probe's process):

* **local**: each goal in the frame of the leader pose the node used, against the offline
  follower in the offline leader's frame: exact up to rounding. The pose is identified among
  all tracked poses the probe received as the one that explains the goal (any other is off by
  the partner's motion between them); its age at the goal is reported;
* **global**: the goal against the offline rollout at the same time. The node's leader lags the
  bag by the tracker's and the node's sampling, two fixed-rate stages that each add between
  nothing and one period, so the lag moves by up to a period either side of its median: the
  stated tolerance is the partner's top speed times two periods (:data:`TOLERANCE_PERIODS`)
  plus 1 mm (:data:`TOLERANCE_EXTRA_M`), for 99 % of the goals; every goal (a stall of the
  shared machine included) is within the partner's top speed times the age of the leader pose it
  was computed from plus two periods, plus 1 mm: right for the input it had;
* **final**: the last goal against the offline rollout's, after the partner stopped.
"""
import gc
from pathlib import Path
import sys
import tempfile
import time

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.demo.probe import close_all, Probe, Recorder
from ccdmp_ros.demo.processes import check_all, check_clean_exit, Child, setup_env, start_nodes
from ccdmp_ros.demo.scenario import FRAME, GOAL_TOPIC, LEADER_TOPIC, PARTNER_TOPIC
from ccdmp_ros.experiments import handover, metrics
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "nodes"
TITLE = "The handover through the real nodes over DDS"
PAPER = "Fig. 4, case 2"
FIGURE = "nodes.png"

RATE_HZ = 100.0
HOLD_S = 0.5
MOTION_S = 3.0
TAIL_S = 0.3
BAG_T0 = 100.0
TOLERANCE_PERIODS = 2.0
TOLERANCE_EXTRA_M = 1e-3
#: Fewer goals than this: the run did not happen.
MIN_GOALS = 50


def partner_series():
    """Bag stamps (s) and the partner's poses: held still, then case 2's hand motion."""
    n = int(round((HOLD_S + MOTION_S) * RATE_HZ)) + 1
    t = np.arange(n) / RATE_HZ
    hands = {c[0]: c[3] for c in handover.cases(np.clip(t - HOLD_S, 0.0, None))}
    return BAG_T0 + t, hands["moving"]


def _node_specs(model_path):
    """
    Return ``(name, module, parameters)`` of the tracker and the ccdmp node (autostart).

    The node's staleness timeout is long: the probe holds the partner at the bag's first pose, one
    stamp, until the goals flow and the bag's own samples come through (up to a few seconds on a
    loaded machine), and a pose held with its stamp grows old (``leader_freshness``); a pause would
    stop the node's clock, which the comparison with the offline rollout does not model.
    """
    return [("leader_tracker", "leader_tracker", {
                "partner_topics": [PARTNER_TOPIC], "output_topic": LEADER_TOPIC, "world_frame": FRAME,
                "rate_hz": RATE_HZ, "stale_timeout_s": 0.5}),
            ("ccdmp_node", "ccdmp_node", {
                "model_path": str(model_path), "rate_hz": RATE_HZ, "leader_topic": LEADER_TOPIC,
                "goal_topic": GOAL_TOPIC, "leader_source": "topic", "world_frame": FRAME,
                "autostart": True, "stale_timeout_s": 5.0})]


def _player(bag, env, log_dir):
    """
    ``ccdmp play BAG`` in a process of its own, so that its timing does not depend on ours.

    It waits for both readers of the partner's topic (the tracker and the recorder): a player that
    had discovered only one of them once played the whole bag before the tracker was matched.
    """
    cmd = [sys.executable, "-m", "ccdmp_ros.cli", "play", str(bag), "--wait", "10", "--subscribers", "2"]
    return Child.command("ccdmp_play", cmd, env, log_dir)


def _hold(probe, pose, stamp, until, children, what, timeout=20.0):
    """Publish the partner's first pose (with the bag's first stamp) at the rate until ``until()``."""
    from msg_adapters import fill_pose_stamped

    t0 = time.monotonic()
    k = 0
    while not until():
        if time.monotonic() - t0 > timeout:
            raise CCDMPError(f"timed out after {timeout:g} s waiting for {what}")
        fill_pose_stamped(probe.msg, pose, stamp, FRAME)
        probe.partner_pub.publish(probe.msg)
        k += 1
        probe.spin_until_time(t0 + k / RATE_HZ)
        if k % 25 == 0:
            check_all(children)


def _wait_for_readers(probe, recorder):
    """Wait for the recorder, then for every reader and the goals' publisher to match."""
    graph, children = probe.node, probe.children
    probe.wait(recorder.ready.is_set, 20.0, "the recorder to subscribe", children)
    probe.wait(lambda: (graph.count_subscribers(PARTNER_TOPIC) >= 2 and graph.count_subscribers(LEADER_TOPIC) >= 3
                        and graph.count_publishers(GOAL_TOPIC) >= 1 and graph.count_subscribers(GOAL_TOPIC) >= 2),
               20.0, "the nodes' topics to match", children)


def _play(probe, player, bag, first_pose, first_stamp):
    """
    Hold the first pose until the bag's own samples come through the tracker.

    Then let the bag play to its end and collect :data:`TAIL_S` more.
    """
    children = probe.children
    _hold(probe, first_pose, first_stamp, lambda: any(m[1] > first_stamp for m in probe.leader[-5:]),
          [*children, player], "the bag's poses through leader_tracker", timeout=30.0)
    while player.proc.poll() is None:
        probe.spin_until_time(time.monotonic() + 0.05)
        check_all(children)
    probe.spin_until_time(time.monotonic() + TAIL_S)
    if player.proc.returncode != 0:
        raise CCDMPError(f"ccdmp play {bag} failed (status {player.proc.returncode}): {player.last_line()}")


def replay(work, model_path, bag, first_pose, first_stamp):
    """
    Run the nodes on the bag; return the probe's leader and goal messages.

    The probe holds the partner at the bag's first pose (same stamp: the tracker accepts equal
    stamps) until the node's goals flow, then the bag is played, and the hold goes on until the
    bag's own samples come through the tracker (later holds are dropped as older): a slow start
    of any process or a late DDS match cannot make the node start in the middle of the motion
    or pause it.
    """
    from ccdmp_ros.ros.session import RosSession

    env = setup_env()
    (work / "logs").mkdir(exist_ok=True)
    children = start_nodes(_node_specs(model_path), env, work / "logs")
    session = recorder = player = None
    gc.collect()
    gc.disable()  # the probe's arrival times are measurements: no collection pauses while it listens
    try:
        session = RosSession(f"ccdmp_experiments_{id(work) % 100000}")
        probe = Probe(session)
        probe.children = children
        recorder = Recorder(work / "run", [PARTNER_TOPIC, LEADER_TOPIC, GOAL_TOPIC])
        recorder.start()
        _wait_for_readers(probe, recorder)
        _hold(probe, first_pose, first_stamp, lambda: bool(probe.goals), children, f"goals on {GOAL_TOPIC}")
        player = _player(bag, env, work / "logs")
        _play(probe, player, bag, first_pose, first_stamp)
        recorder.stop()
        recorder = None
    finally:
        gc.enable()
        if player is not None:
            player.stop()
        status = close_all(recorder, session, children)
    check_clean_exit(status)
    if len(probe.goals) < MIN_GOALS:
        raise CCDMPError(f"only {len(probe.goals)} goals received on {GOAL_TOPIC}")
    return probe.leader, probe.goals


def _identify(goals, stamps, arrival, lead_pose, local_off):
    """
    Return, per goal, the tracked pose the node used, its distance and its age.

    The tracked pose the node used (the one, among all the probe received, in whose frame the goal is closest to the
    offline local path: exact for the right one, off by the partner's motion for any other), that distance, and the
    pose's age at the goal (s; NaN while the partner is still and several poses explain the goal alike).
    """
    err = np.empty(len(goals))
    age = np.full(len(goals), np.nan)
    for k in range(len(goals)):
        # the goal in each candidate's frame, all candidates at once
        local = to_frame(lead_pose, np.broadcast_to(goals[k], (len(lead_pose), 7)))[:, :3]
        d = np.linalg.norm(local - local_off[k], axis=1)
        i = int(np.argmin(d))
        err[k] = d[i]
        if np.count_nonzero(d <= d[i] + 1e-7) == 1:
            age[k] = stamps[k] - arrival[i]
    return err, age


def compare(model, bag_t, bag_poses, leader, goals):
    """Return the goals against the offline rollout (see the module docstring); measures and series."""
    from ccdmp_ros.core.trajectory import resample_poses

    stamp = np.array([g[1] for g in goals])
    G = np.array([g[2] for g in goals])
    arrival = np.array([m[0] for m in leader], dtype=np.int64) * 1e-9
    lead_stamp = np.array([m[1] for m in leader])
    lead_pose = np.array([m[2] for m in leader])
    used = np.searchsorted(arrival, stamp, side="right") - 1
    if used[0] < 0:
        raise CCDMPError("the first goal came before any tracked leader pose reached the probe")
    e = stamp - stamp[0]
    # the bag's clock on the nodes' clock: each bag sample at its first arrival (the tracker
    # repeats its last one until it is stale), the median lag maps bag time onto ROS time
    first = np.r_[True, np.diff(lead_stamp) > 0]
    played = first & (lead_stamp > bag_t[0])
    lag = arrival[played] - (lead_stamp[played] - bag_t[0])
    dt = 1e-3
    grid = np.arange(int(np.ceil(e[-1] / dt)) + 2) * dt
    lead_off = resample_poses(bag_t, bag_poses, bag_t[0] + np.clip(stamp[0] + grid - np.median(lag), 0.0, None))
    fol_off, _, _ = model.rollout(grid, leader_poses=lead_off)
    local_off = to_frame(lead_off, fol_off)[:, :3]
    at = e / dt

    def sample(a):
        return np.stack([np.interp(at, np.arange(len(a)), a[:, j]) for j in range(3)], axis=1)

    off, off_local = sample(fol_off[:, :3]), sample(local_off)
    local_err, age = _identify(G, stamp, arrival[first], lead_pose[first], off_local)
    speed = np.linalg.norm(np.gradient(bag_poses[:, :3], bag_t, axis=0), axis=1)
    tol = float(speed.max() * TOLERANCE_PERIODS / RATE_HZ + TOLERANCE_EXTRA_M)
    tol_age = float(speed.max() * (np.nanmax(age) + TOLERANCE_PERIODS / RATE_HZ) + TOLERANCE_EXTRA_M)
    glob = metrics.distances(G, off)
    row = {"goals": int(len(G)), "duration_s": float(e[-1]),
           "held_before_bag_s": float(np.median(lag) - stamp[0]),
           "delivery_spread_ms": float(1e3 * (np.percentile(lag, 99) - np.percentile(lag, 1))),
           # the node's tick rate: its stamps' median period (the ticks it says it ran); what arrived is
           # delivered_hz (a probe held back on a loaded machine loses goals the node did publish)
           "rate_hz": float(1.0 / np.median(np.diff(stamp))),
           "delivered_hz": float((len(G) - 1) / e[-1]),
           "local_max_error_m": float(local_err.max()),
           "node_input_age_ms": {"p50": float(1e3 * np.nanmedian(age)), "max": float(1e3 * np.nanmax(age))},
           "global_max_error_m": float(glob.max()), "global_max_error_at_s": float(e[np.argmax(glob)]),
           "global_p99_error_m": float(np.percentile(glob, 99)), "tolerance_for_input_age_m": tol_age,
           "global_rmse_m": float(np.sqrt(np.mean(glob**2))),
           "tolerance_m": tol, "partner_top_speed_mps": float(speed.max()),
           "final_error_m": float(glob[-1])}
    return row, {"e": e, "goals": G, "offline": off, "global_error": glob, "local_error": local_err,
                 "partner": bag_poses}


def compute(work_dir=None):
    """
    Learn, write the bag, replay it through the nodes, compare.

    ``work_dir``: where the bags, the model and the node logs go (default: a new temporary folder).
    """
    from ccdmp_ros.io.bags import write_pose_bag
    from ccdmp_ros.io.model_file import save_model

    work = Path(work_dir) if work_dir is not None else Path(tempfile.mkdtemp(prefix="ccdmp-experiment-nodes-"))
    work.mkdir(parents=True, exist_ok=True)
    model, report, _ = handover.learn()
    model_path = work / "model.yaml"
    save_model(model, model_path, source={"follower": "experiments.handover", "leader": "experiments.handover"},
               fit=report)
    bag_t, bag_poses = partner_series()
    bag = work / "partner"
    if bag.exists():
        raise CCDMPError(f"{bag} exists: use a new work folder")
    write_pose_bag(bag, {PARTNER_TOPIC: (bag_t, bag_poses, FRAME)})
    t0 = time.monotonic()
    leader, goals = replay(work, model_path, bag, bag_poses[0], bag_t[0])
    row, series = compare(model, bag_t, bag_poses, leader, goals)
    row["wall_time_s"] = round(time.monotonic() - t0, 2)
    return {"row": row, "series": series, "work_dir": str(work)}


EXACT_M = 1e-4
FINAL_M = 1e-3
RATE_TOL = 0.1


def claims(r):
    """Return the claims that the nodes compute what the offline model computes, judged on the numbers."""
    x = r["row"]
    return [
        claim(f"each goal, seen from the leader pose the node used, is the offline rollout's (within "
              f"{EXACT_M * 1e6:g} um)", x["local_max_error_m"] < EXACT_M, local_max_error_m=x["local_max_error_m"]),
        claim("99 % of the goals are within the stated tolerance of the offline rollout at the same elapsed time "
              f"(partner's top speed x {TOLERANCE_PERIODS:g} periods + {mm(TOLERANCE_EXTRA_M, 0)} mm = "
              f"{mm(x['tolerance_m'])} mm), and every goal within its input's age of it",
              x["global_p99_error_m"] <= x["tolerance_m"]
              and x["global_max_error_m"] <= x["tolerance_for_input_age_m"],
              global_p99_error_m=x["global_p99_error_m"], global_max_error_m=x["global_max_error_m"],
              tolerance_m=x["tolerance_m"]),
        claim(f"after the partner stops the last goal is within {mm(FINAL_M, 0)} mm of the offline one, and the goals "
              f"came at {RATE_HZ:g} Hz (within {100 * RATE_TOL:g} %)",
              x["final_error_m"] < FINAL_M and abs(x["rate_hz"] / RATE_HZ - 1.0) <= RATE_TOL,
              final_error_m=x["final_error_m"], rate_hz=x["rate_hz"]),
    ]


def plot(r, path):
    """Top view of the goals over DDS and the offline rollout; the errors over time."""
    s, x = r["series"], r["row"]
    fig, axes = figure(1, 2, (12, 4.8))
    ax = axes[0]
    ax.plot(s["partner"][:, 0], s["partner"][:, 1], color="tab:green", lw=3, alpha=0.5, label="partner (bag)")
    ax.plot(s["offline"][:, 0], s["offline"][:, 1], color="k", lw=3, alpha=0.35, label="offline rollout")
    ax.plot(s["goals"][:, 0], s["goals"][:, 1], ".", color="tab:red", ms=2, label="goals over DDS")
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"{x['goals']} goals at {x['rate_hz']:.1f} Hz: leader_tracker -> ccdmp_node", fontsize=9)
    ax = axes[1]
    ax.semilogy(s["e"], np.maximum(s["global_error"], 1e-9), color="tab:red", lw=1, label="goal vs offline")
    ax.semilogy(s["e"], np.maximum(s["local_error"], 1e-9), color="tab:blue", lw=1,
                label="in the frame of the leader pose used")
    ax.axhline(x["tolerance_m"], color="0.4", ls="--", lw=1, label="stated tolerance")
    ax.set_xlabel("elapsed since the run's start [s]")
    ax.set_ylabel("distance [m]")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    ax.set_title("the nodes against the offline model", fontsize=9)
    fig.suptitle("Through the real nodes (experiment 1, case 2, replayed from a bag over localhost DDS)", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute (the nodes' files in a temporary folder), draw ``nodes.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    x = r["row"]
    age = x["node_input_age_ms"]
    rows = [[x["goals"], num(x["rate_hz"], 1), num(x["held_before_bag_s"]), f"{x['local_max_error_m']:.1e}",
             mm(x["global_max_error_m"]), mm(x["global_rmse_m"], 3), mm(x["tolerance_m"]), f"{x['final_error_m']:.1e}",
             f"{num(age['p50'], 1)} / {num(age['max'], 1)}"]]
    cols = ["goals", "rate [Hz]", "held still before the bag [s]", "local max error [m]", "global max error [mm]",
            "global RMSE [mm]", "tolerance [mm]", "final error [m]", "leader age at the node p50 / max [ms]"]
    headline = (f"{x['goals']} goals over DDS: {mm(x['global_max_error_m'])} mm at most from the offline rollout "
                f"(tolerance {mm(x['tolerance_m'])} mm), {x['local_max_error_m']:.0e} m in the leader's frame")
    return row(sys.modules[__name__], headline, claims(r), cols, rows, {"row": x})
