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
Faults injected into the real programs (node processes over DDS), and what the goal stream and the files do.

* The partner's stream stops (its process frozen with SIGSTOP), resumes (SIGCONT), and restarts from
  another process whose stamps start over: the tracker and the ccdmp node pause and resume by
  themselves, no goal while the leader is stale, no goal step beyond ``max_linear_speed``.
* The learner killed (SIGKILL) during a fit and during a recording: no half-written model, the
  recording up to the kill readable, the completed demonstrations intact, a clean restart.
* ``model_dir`` full (a 64 KiB tmpfs in a mount namespace of the learner's own): a one-line ENOSPC
  refusal, nothing partial left, the previous model intact. (Read-only: ``test_ccdmp_learner_paths``.)
* The ccdmp node killed mid-motion and restarted, with and without ``follower_state_topic``.
* Two learns at once, in one learner and in two learners sharing ``model_dir``.

Each test prints the figures it measured (``pytest -s``): they are the reliability table's.
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
import pytest
from std_msgs.msg import String
from std_srvs.srv import Trigger

from ccdmp_ros.io.bags import bag_info, read_pose_topic, write_pose_bag
from ccdmp_ros.io.model_file import load_model
from ccdmp_ros.nodes.ccdmp_learner import FLUSH_S
from ccdmp_ros.ros.qos import LATCHED_QOS, STREAM_PUB_QOS, STREAM_SUB_QOS
from helpers.data import compose, handover_demo, HANDOVER_OFFSET, write_handover_bag
from helpers.domains import ros_env
from helpers.nodes import _param_arg, log_file, PoseStreamer, process_output, REPO, RosHarness, stop_process
from msg_adapters import pose_to_pose_stamped

pytestmark = [pytest.mark.dds, pytest.mark.slow]

ROOT = os.geteuid() == 0
#: The partner's hand, still (m, quaternion x y z w).
HAND = np.array([0.6, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])

#: A partner tracker as its own process: ``python -c PARTNER BASE Y``. It publishes the hand at 100 Hz,
#: swaying 10 cm along x at 0.5 Hz (on the wall clock: after a freeze it is elsewhere), ``Y`` m along y;
#: stamped with the wall clock (``BASE`` 0) or from ``BASE`` s on (a replay: stamps that start over).
PARTNER = r"""
import math, sys, time
import numpy as np
import rclpy
from geometry_msgs.msg import PoseStamped
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from msg_adapters import pose_to_pose_stamped
base, y = float(sys.argv[1]), float(sys.argv[2])
rclpy.init()
node = rclpy.create_node("partner")
pub = node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
t0 = time.time()
k = 0
while True:
    now = time.time()
    pose = np.array([0.6 + 0.1 * math.sin(math.pi * now), y, 1.1, 0.0, 0.0, 0.0, 1.0])
    pub.publish(pose_to_pose_stamped(pose, now if base == 0 else base + now - t0, "world"))
    k += 1
    time.sleep(max(0.0, t0 + 0.01 * k - time.time()))
"""


def start(what, domain, params=None, ns=None, cwd=None, wrap=()):
    """
    Start ``python -m ccdmp_ros.nodes.<what>`` (or ``python -c`` of a script: ``what`` a list) as a user does.

    ``ns`` puts the node under a namespace; ``wrap`` is a command prefix (``unshare ...``) that execs it,
    so the process's pid stays the node's. Output goes to a log file (:func:`process_output`).
    """
    cmd = [sys.executable, "-c", *what] if isinstance(what, list) else [sys.executable, "-m", f"ccdmp_ros.nodes.{what}"]
    if params is not None or ns:
        cmd += ["--ros-args"] + (["-r", f"__ns:={ns}"] if ns else [])
        for k, v in (params or {}).items():
            cmd += ["-p", _param_arg(k, v)]
    log = log_file("ccdmp-faults")
    proc = subprocess.Popen([*wrap, *cmd], env=ros_env(domain), stdout=log, stderr=subprocess.STDOUT,
                            cwd=str(cwd or REPO))
    proc.log_path = log.name
    return proc


def kill(proc):
    """SIGKILL ``proc`` (no clean-up of any kind runs) and reap it."""
    proc.send_signal(signal.SIGKILL)
    proc.wait(timeout=10)


def gaps(arrivals, longer_than):
    """Return the ``(start, end)`` of every gap between consecutive arrivals longer than ``longer_than`` s."""
    a = np.asarray(arrivals)
    k = np.nonzero(np.diff(a) > longer_than)[0]
    return [(a[i], a[i + 1]) for i in k]


#: Output for less than this between two silences is one silence (a partner process that stutters as it starts).
RESUME_S = 0.2


def merged(found, shorter_than):
    """Return the gaps ``found`` with those that follow the previous one within ``shorter_than`` s joined."""
    out = []
    for start, end in found:
        if out and start - out[-1][1] < shorter_than:
            out[-1] = (out[-1][0], end)
        else:
            out.append((start, end))
    return out


def dedup(states):
    """Return the state names (first word) without repeats."""
    kinds = [s.split()[0] for s in states]
    return [k for i, k in enumerate(kinds) if i == 0 or k != kinds[i - 1]]


def clients(h, *services):
    """Return a new Trigger client of each service, once every one is matched (so the calls go out at once)."""
    out = [h.node.create_client(Trigger, s) for s in services]
    for c, s in zip(out, services):
        assert c.wait_for_service(timeout_sec=30), s
    time.sleep(0.5)  # matched both ways: the server's reply writer too
    return out


def call_async(h, service):
    """Call a Trigger service without waiting: the future."""
    (client,) = clients(h, service)
    return client.call_async(Trigger.Request())


def wait_done(h, futures, timeout=60):
    assert h.wait_for(lambda: all(f.done() for f in futures), timeout), "no answer"
    return [f.result() for f in futures]


def one_line_refusal(r, *words):
    assert not r.success, r.message
    assert r.message and "\n" not in r.message, r.message
    for w in words:
        assert w in r.message, (w, r.message)


@pytest.fixture(scope="module")
def handover_model(tmp_path_factory):
    """Return a discrete-discrete model learned from :func:`handover_demo` (2 s)."""
    from ccdmp_ros.io import jobs

    path = tmp_path_factory.mktemp("faults") / "handover.yaml"
    t, leader, follower = handover_demo()
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), output=str(path))
    return str(path)


# --------------------------------------------------------------------------- the leader stream

V_MAX = 0.5  # m/s: the goal's speed limit in the leader test, low enough to bind on every resume
STALE_S = 0.3


def test_leader_stream_stops_resumes_and_restarts_from_another_process(handover_model, ros_domain):
    """
    Partner process frozen 1.2 s (SIGSTOP / SIGCONT), then killed and replaced by one whose stamps start at 1000 s.

    Each time: the tracker's output and the goals stop within ``stale_timeout_s`` (plus a tick or
    two), ``~/state`` says paused, and both resume by themselves once the partner is back; no goal
    is published more than ``stale_timeout_s`` after the last leader pose that reached it; across
    the resumes (the hand is elsewhere by then) the goal moves no more than ``max_linear_speed``
    allows per tick, and the limit does bind.
    """
    domain = ros_domain
    tracker = start("leader_tracker", domain, {"rate_hz": 100.0, "stale_timeout_s": STALE_S})
    node = start("ccdmp_node", domain, {"model_path": handover_model, "rate_hz": 100.0, "stale_timeout_s": STALE_S,
                                        "max_linear_speed": V_MAX})
    h = RosHarness(domain_id=domain)
    partners = [start([PARTNER, "0", "0.0"], domain)]
    try:
        states = h.log("/ccdmp/state", String, lambda m: (m.data,), qos=LATCHED_QOS)
        leader = h.poses("/ccdmp/leader_pose")
        goals = h.poses("/ccdmp/follower_goal")
        # both of our subscriptions matched and hearing before the first fault: a subscriber matched late
        # (discovery on a loaded machine can take seconds) would miss the freeze, or hear goals before
        # any of the leader poses behind them
        assert h.wait_for(lambda: goals.count() > 150 and leader.count() > 150, 30), \
            process_output(node) + process_output(tracker)
        t_ready = time.monotonic()
        # the stream stops and resumes: the partner's process frozen, then thawed
        os.kill(partners[0].pid, signal.SIGSTOP)
        t_stop = time.monotonic()
        time.sleep(1.2)
        os.kill(partners[0].pid, signal.SIGCONT)
        t_cont = time.monotonic()
        assert h.wait_for(lambda: len(goals.since(t_cont)) > 100, 10), process_output(node)
        # another process takes over: the first killed, a new one 0.3 m along y with stamps from 1000 s
        kill(partners[0])
        t_kill = time.monotonic()
        # the new process a second later: one that came up within stale_timeout_s (and a tick) would
        # leave no silence to see, and the restart is what this part is about
        time.sleep(1.0)
        partners.append(start([PARTNER, "1000", "0.3"], domain))
        # a second of goals after the new process's: the goals counted since the kill include the
        # ~stale_timeout_s of them before the stream stopped
        assert h.wait_for(lambda: len(goals.since(t_kill)) > 200, 30), process_output(node)
        time.sleep(0.3)
        g, lp = goals.since(t_ready), leader.since(t_ready)
        ga, gs, gp = np.array([r[0] for r in g]), np.array([r[1] for r in g]), np.array([r[2] for r in g])
        la = np.array([r[0] for r in lp])

        # two silences in the tracker's output and in the goals, one per fault, nothing more; but for a
        # pause the node said it made (~/state paused during the silence, running at its end) while the
        # tracker's output went on: its leader's poses arrived late (a loaded machine queues them, or
        # holds the node while DDS matches a new participant), and the node computes no goal from a pose
        # older than the timeout; that is the pause the node must make
        said = [(r[0], r[1]) for r in states.snapshot()]
        leader_gaps = gaps(la, 0.1)

        def announced_late_pause(gap):
            paused = any(text == "paused" and gap[0] - 0.05 <= t <= gap[1] for t, text in said)
            resumed = any(text in ("running", "reached") and abs(t - gap[1]) < 0.15 for t, text in said)
            quiet_leader = any(a < gap[1] and gap[0] < b for a, b in leader_gaps)
            return paused and resumed and not quiet_leader

        silences = {}
        for name, arrivals in (("leader", la), ("goals", ga)):
            # a new partner process whose first poses come, then stop for a while as DDS matches it to
            # its other readers (its publish() held ~0.3 s), has not yet come back: one restart silence
            found = merged(gaps(arrivals, 0.1), RESUME_S)
            if name == "goals":
                print("goal silences", [(a - t_stop, b - t_stop, announced_late_pause((a, b))) for a, b in found],
                      "states", [(t - t_stop, text) for t, text in said])
                found = [gap for gap in found if not announced_late_pause(gap)]
            assert len(found) == 2, (name, [(a - t_stop, b - t_stop) for a, b in found], t_cont - t_stop,
                                     t_kill - t_stop, [(t - t_stop, text) for t, text in said],
                                     process_output(node)[-2000:])
            freeze, restart = silences[name] = found
            # each begins within stale_timeout_s (and a tick or two) of the fault, ends after the partner is back
            assert 0 < freeze[0] - t_stop < STALE_S + 0.1 and freeze[1] > t_cont, (name, freeze, t_stop, t_cont)
            assert 0 < restart[0] - t_kill < STALE_S + 0.1, (name, restart, t_kill)
        # no goal from a stale leader: each arrives within stale_timeout_s (plus scheduling) of the last
        # new partner pose, i.e. the last tracker output with a new stamp (while the partner is silent
        # the tracker republishes its last pose, stamp and all, until it is stale; the node judges by
        # the stamp). Not the partner's poses as we hear them: a new publisher is matched by the
        # tracker up to a second before it is by us.
        every = leader.snapshot()  # from before the window too: its first goals' leader poses
        ls, arrived = np.array([r[1] for r in every]), np.array([r[0] for r in every])
        fresh = arrived[np.r_[True, np.diff(ls) != 0]]
        k = np.searchsorted(fresh, ga, side="right") - 1
        assert np.all(k >= 0)
        age = ga - fresh[k]
        assert age.max() < STALE_S + 0.05, f"a goal {age.max():.3f} s after the partner's last new pose"
        # the two fault silences of the goals (an announced late pause left out, as above)
        freeze_goal, restart_goal = silences["goals"]
        stop_after = freeze_goal[0] - t_stop
        # ... and resume by themselves, soon after the partner is back
        resume_freeze = freeze_goal[1] - t_cont
        resume_restart = restart_goal[1] - silences["leader"][1][1]
        assert resume_freeze < 0.3 and resume_restart < 0.3, (resume_freeze, resume_restart)
        # the new process's stamps (from 1000 s) are taken: the tracker restarted its ordering
        assert np.all(np.array([r[1] for r in lp if r[0] > restart[1]]) < 2000.0)

        # no jump: every goal step within max_linear_speed over its stamps (to 1 um: the stamps are
        # seconds as floats, 0.2 us apart at this epoch), binding on both resumes
        dt = np.diff(gs)
        step = np.linalg.norm(np.diff(gp[:, :3], axis=0), axis=1)
        assert np.all(dt > 0) and np.all(step <= V_MAX * dt + 1e-6), (step / dt).max()
        figures = []
        for gap in (freeze_goal, restart_goal):
            i = int(np.searchsorted(ga, gap[1]))
            over = slice(i, i + 100)  # the first second after the resume
            speed = step[over] / dt[over]
            moved = np.linalg.norm(gp[i + 100, :3] - gp[i - 1, :3])
            figures.append((1e3 * step[i - 1:i + 100].max(), speed.max(), moved))
            assert speed.max() > 0.99 * V_MAX, "the limit never bound: the test would not see a jump"
        # ~/state went paused and running again, twice (reached, the approach's end, is a running state)
        seen = dedup([s for _t, s in states.snapshot()])
        as_before = dedup(["running" if s == "reached" else s for s in seen])
        assert as_before[-5:] == ["running", "paused", "running", "paused", "running"], seen
        assert "reached" in seen[seen.index("paused"):], seen  # the approach ended after the first resume
        print(f"\nleader faults: goals stopped {stop_after * 1e3:.0f} ms after the freeze (stale_timeout_s "
              f"{STALE_S} s); resumed {resume_freeze * 1e3:.0f} ms after the thaw, {resume_restart * 1e3:.0f} ms "
              f"after the new process's first pose; largest age of the partner's last pose at a goal "
              f"{age.max() * 1e3:.0f} ms; "
              + "; ".join(f"resume {n}: largest step {s:.1f} mm, top speed {v:.3f} m/s, moved {m * 1e3:.0f} mm"
                          for n, (s, v, m) in zip(("thaw", "new process"), figures)))
    finally:
        h.close()
        for p in partners:
            stop_process(p)
        codes = stop_process(node), stop_process(tracker)
    assert codes == (0, 0), process_output(node) + process_output(tracker)
    assert "Traceback" not in process_output(node) + process_output(tracker)


# --------------------------------------------------------------------------- the learner killed

def learner_up(proc, domain, h=None, ns=""):
    """
    Return a new harness once a (re)started learner serves; ``h``, the old one, is closed.

    A new participant: the old one still lists a killed learner's services until its DDS lease runs
    out, and a request sent to them before the new server is matched would be lost.
    """
    if h is not None:
        h.close()
    h = RosHarness(domain_id=domain)
    try:
        h.wait_for_service(f"{ns}/ccdmp_learner/learn", timeout=30)
    except AssertionError:
        h.close()
        raise AssertionError(process_output(proc)) from None
    return h


def files_of(folder):
    """Every file below ``folder`` (relative path -> bytes)."""
    out = {}
    for base, _dirs, files in os.walk(folder):
        for name in files:
            p = os.path.join(base, name)
            with open(p, "rb") as f:
                out[os.path.relpath(p, folder)] = f.read()
    return out


def publish_demo(h, duration, rate_hz=100.0, fault_at=None, fault=None):
    """
    Publish :func:`handover_demo` live on /partner/pose and /robot/pose (wall-clock stamps).

    ``fault()`` is called ``fault_at`` s in, and publishing stops there. Returns the robot poses sent.
    """
    pa = h.node.create_publisher(PoseStamped, "/partner/pose", STREAM_PUB_QOS)
    pr = h.node.create_publisher(PoseStamped, "/robot/pose", STREAM_PUB_QOS)
    assert h.wait_for(lambda: pa.get_subscription_count() >= 1 and pr.get_subscription_count() >= 1, 20)
    # matched both ways: the recorder's new subscriptions (made by record_start) can match these
    # publishers after the publishers matched them, and drop what comes in between
    time.sleep(0.5)
    t, leader, follower = handover_demo(duration, rate_hz)
    t0, base = time.monotonic(), time.time()
    for k in range(len(t)):
        if fault_at is not None and t[k] >= fault_at:
            fault()
            follower = follower[:k]
            break
        pa.publish(pose_to_pose_stamped(leader[k], base + t[k], "world"))
        pr.publish(pose_to_pose_stamped(follower[k], base + t[k], "world"))
        time.sleep(max(0.0, t0 + (k + 1) / rate_hz - time.monotonic()))
    h.node.destroy_publisher(pa)
    h.node.destroy_publisher(pr)
    return follower


def test_learner_killed_during_a_fit_and_during_a_recording(tmp_path, ros_domain):
    """
    SIGKILL of the learner 0.5 s into a fit (1000 basis functions, 6000 samples), then 1.5 s into a recording.

    The fit: the previous model at ``output_path`` is left byte for byte and loadable, nothing else
    appears in ``model_dir`` (no temporary file). The recording: the demonstration recorded and
    stopped before is intact, and the one being recorded is kept up to the kill, less at most the
    last ``FLUSH_S`` (it was all lost: the learner kept a recording in memory until ``record_stop``);
    ``ccdmp bag info`` and the readers read it. The learner restarts cleanly and learns, from it too.
    """
    domain = ros_domain
    models = tmp_path / "models"
    small = write_handover_bag(str(tmp_path / "small"))
    t, leader, follower = handover_demo(duration=6.0, rate_hz=1000.0)
    big = str(tmp_path / "big")
    write_pose_bag(big, {"/partner/pose": (t, leader, "world"), "/robot/pose": (t, follower, "world")})
    params = {"model_dir": str(models), "bag_path": small, "output_path": str(models / "m.yaml")}
    proc = start("ccdmp_learner", domain, params)
    h = None
    try:
        h = learner_up(proc, domain)
        assert h.trigger("/ccdmp_learner/learn").success
        before = files_of(models)
        h.set_params("ccdmp_learner", {"bag_path": big, "n_basis": 1000}, check=True)
        answer = call_async(h, "/ccdmp_learner/learn")
        time.sleep(0.5)
        assert not answer.done(), "the fit was over before the kill"
        kill(proc)
        assert files_of(models) == before, sorted(files_of(models))
        assert load_model(str(models / "m.yaml")).mode == "discrete-discrete"

        # restarted: it learns (the same fit, to measure how long the killed one had to go)
        # restarted: it learns
        proc = start("ccdmp_learner", domain, params)
        h = learner_up(proc, domain, h)
        r = h.trigger("/ccdmp_learner/learn")
        assert r.success, r.message
        assert load_model(str(models / "m.yaml")).mode == "discrete-discrete"

        # a demonstration recorded and stopped, then one killed 1.5 s into its recording
        assert h.trigger("/ccdmp_learner/record_start").success
        publish_demo(h, 0.5)
        time.sleep(0.2)
        r = h.trigger("/ccdmp_learner/record_stop")
        assert r.success, r.message
        done_bag = os.path.join(str(models), os.path.basename(json.loads(r.message)["bag"]))
        done_before = files_of(done_bag)
        r = h.trigger("/ccdmp_learner/record_start")
        assert r.success, r.message
        sent = publish_demo(h, 2.0, fault_at=1.5, fault=lambda: kill(proc))  # killed while the poses flow
        assert files_of(done_bag) == done_before
        assert len(read_pose_topic(done_bag, "/robot/pose")[0]) == 51
        partial = [p for p in os.listdir(models) if p.startswith("demo-") and p != os.path.basename(done_bag)]
        assert partial, f"the recording in progress is lost: {sorted(os.listdir(models))}"
        (partial,) = partial
        partial = os.path.join(str(models), partial)
        info = bag_info(partial)
        tr, poses, _frame = read_pose_topic(partial, "/robot/pose")
        n = len(tr)
        lost = len(sent) - n
        # kept in order, as sent, up to the last flush before the kill
        np.testing.assert_allclose(poses[:, :3], sent[:n, :3], atol=1e-12)
        assert info.topics["/partner/pose"].count >= n - 1 and lost <= FLUSH_S * 100 + 5, (lost, info)
        cli = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "bag", "info", partial], env=ros_env(domain),
                             capture_output=True, text=True, timeout=60)
        assert cli.returncode == 0 and f"Count: {n}" in cli.stdout, cli.stdout + cli.stderr

        # restarted again: a clean start, it learns from the partial recording
        proc = start("ccdmp_learner", domain, dict(params, bag_path=partial, output_path=""))
        h = learner_up(proc, domain, h)
        r = h.trigger("/ccdmp_learner/learn")
        assert r.success, r.message
        load_model(json.loads(r.message)["model"])
        print(f"\nlearner killed: 0.5 s into a fit: model_dir unchanged; 1.5 s into a recording "
              f"({len(sent)} samples a topic): {n} kept, the last {lost} ({lost * 10} ms) lost; the stopped "
              f"recording intact")
    finally:
        if h is not None:
            h.close()
        code = stop_process(proc)
    assert code == 0, process_output(proc)
    assert "Traceback" not in process_output(proc), process_output(proc)


def test_ccdmp_record_killed(tmp_path, ros_domain):
    """
    ``ccdmp record`` killed (SIGKILL) 1 s into a recording: the bag up to the kill, less at most its last ``FLUSH_S``.

    It kept nothing before (sqlite3 committed at the close only: a .db3 with no message), and then a
    folder with no ``metadata.yaml``, which rosbags refused to open ("Expected metadata file ... does
    not exist"). Each flush now writes the metadata of what it committed: rosbags opens the folder as
    it is, with the counts ``ccdmp bag info`` prints and the samples the pose reader reads.
    """
    from ccdmp_ros.ros.recorder import FLUSH_S as RECORD_FLUSH_S

    domain = ros_domain
    out = tmp_path / "rec"
    proc = start([f"from ccdmp_ros.cli import main; main(['record', '-o', '{out}', '/partner/pose', '/robot/pose'])"],
                 domain)
    h = RosHarness(domain_id=domain)
    try:
        sent = publish_demo(h, 2.0, fault_at=1.0, fault=lambda: kill(proc))
    finally:
        h.close()
        stop_process(proc)
    tr, poses, _frame = read_pose_topic(str(out), "/robot/pose")
    n = len(tr)
    np.testing.assert_allclose(poses[:, :3], sent[:n, :3], atol=1e-12)
    assert len(sent) - n <= RECORD_FLUSH_S * 100 + 5, (len(sent), n)
    # the folder is a whole bag: rosbags itself opens it, and its metadata counts what the flush
    # committed (a kill between the commit and the metadata's rename leaves the counts one flush behind)
    from rosbags.rosbag2 import Reader

    with Reader(out) as reader:
        counted = {c.topic: c.msgcount for c in reader.connections}
        read = sum(1 for c, _t, _raw in reader.messages() if c.topic == "/robot/pose")
    assert read == n and n - RECORD_FLUSH_S * 100 - 5 <= counted["/robot/pose"] <= n, (counted, read, n)
    assert set(counted) == {"/partner/pose", "/robot/pose"}
    cli = subprocess.run([sys.executable, "-m", "ccdmp_ros.cli", "bag", "info", str(out)], env=ros_env(domain),
                         capture_output=True, text=True, timeout=60)
    assert cli.returncode == 0 and "/robot/pose" in cli.stdout, cli.stdout + cli.stderr
    print(f"\nccdmp record killed 1 s in: {n} of {len(sent)} samples a topic kept")


# --------------------------------------------------------------------------- model_dir full

def _private_mounts() -> bool:
    return ROOT and shutil.which("unshare") is not None and \
        subprocess.run(["unshare", "-m", "true"], capture_output=True).returncode == 0


@pytest.mark.skipif(not _private_mounts(), reason="a full model_dir needs root and mount namespaces (unshare -m)")
@pytest.mark.shares_cores  # files and answers, no timing
def test_model_dir_full(tmp_path, ros_domain):
    """
    ``model_dir`` a 64 KiB tmpfs (in the learner's own mount namespace), a model of 190 KiB learned into it.

    ``success: false`` with one line naming ENOSPC, no partial or temporary file left, the previous
    model byte for byte; the learner goes on serving.
    """
    domain = ros_domain
    models = tmp_path / "models"
    models.mkdir()
    wrap = ["unshare", "-m", "--propagation", "private", "sh", "-c",
            f'mount -t tmpfs -o size=64k tmpfs "{models}" || exit 97; exec "$@"', "sh"]
    bag = write_handover_bag(str(tmp_path / "demo"), rate_hz=1000.0)  # 2001 samples: room for 1000 functions
    proc = start("ccdmp_learner", domain, {"model_dir": str(models), "bag_path": bag,
                                           "output_path": str(models / "m.yaml")}, wrap=wrap)
    h = None
    try:
        h = learner_up(proc, domain)
        seen = f"/proc/{proc.pid}/root{models}"  # the learner's view of its model_dir
        assert h.trigger("/ccdmp_learner/learn").success  # 30 functions: 7 KiB, it fits
        before = files_of(seen)
        assert list(before) == ["m.yaml"] and files_of(models) == {}, "the tmpfs is the learner's only"
        h.set_params("ccdmp_learner", {"n_basis": 1000}, check=True)
        for output in (str(models / "m.yaml"), ""):  # over the previous model, and a new file
            h.set_params("ccdmp_learner", {"output_path": output}, check=True)
            r = h.trigger("/ccdmp_learner/learn")
            one_line_refusal(r, "No space left on device")
            refusal = r.message
            assert files_of(seen) == before, sorted(files_of(seen))
        assert load_model(os.path.join(seen, "m.yaml")).mode == "discrete-discrete"
        h.set_params("ccdmp_learner", {"n_basis": 30}, check=True)
        r = h.trigger("/ccdmp_learner/learn")
        assert r.success, r.message
        print(f"\nmodel_dir full: {refusal!r}; the previous model intact, nothing else written")
    finally:
        if h is not None:
            h.close()
        code = stop_process(proc)
    assert code == 0, process_output(proc)
    assert "Traceback" not in process_output(proc), process_output(proc)


# --------------------------------------------------------------------------- two learns at once

def learned_from(path, bag):
    """Check the model at ``path`` is complete, loads, and was learned from ``bag``."""
    import yaml

    with open(path) as f:
        doc = yaml.safe_load(f)
    assert doc["source"]["follower"].startswith(bag + ":"), (path, doc["source"])
    load_model(path)


@pytest.mark.shares_cores  # answers and files; its two durations are printed, not bounded
def test_two_learns_at_once(tmp_path, ros_domain):
    """
    Two learn calls at once: to one learner (the second waits for the first), and to two learners sharing model_dir.

    Each call gets a complete model of its own, learned from its own bag, that loads; none is lost
    to the other's file.
    """
    domain = ros_domain
    models = tmp_path / "models"
    bags = [write_handover_bag(str(tmp_path / f"demo{k}"), duration=2.0 + k) for k in range(2)]
    common = {"model_dir": str(models), "follower_topic": "/robot/pose"}
    procs = [start("ccdmp_learner", domain, dict(common, bag_path=bag), ns=ns)
             for bag, ns in zip(bags, ("/left", "/right"))]
    h = RosHarness(domain_id=domain)
    try:
        for ns, p in zip(("/left", "/right"), procs):
            h.wait_for_service(f"{ns}/ccdmp_learner/learn", timeout=30)
        # one learner, two callers at once
        callers = clients(h, *["/left/ccdmp_learner/learn"] * 2)
        t0 = time.monotonic()
        answers = wait_done(h, [c.call_async(Trigger.Request()) for c in callers])
        one_s = time.monotonic() - t0
        assert all(r.success for r in answers), [r.message for r in answers]
        paths = [json.loads(r.message)["model"] for r in answers]
        assert len(set(paths)) == 2, paths
        for p in paths:
            learned_from(p, bags[0])
        # two learners, one model_dir, at once (both warm: the first learn of a process imports scipy, 2 s)
        warm = json.loads(h.trigger("/right/ccdmp_learner/learn", check=True).message)["model"]
        both = clients(h, "/left/ccdmp_learner/learn", "/right/ccdmp_learner/learn")
        t0 = time.monotonic()
        answers = wait_done(h, [c.call_async(Trigger.Request()) for c in both])
        two_s = time.monotonic() - t0
        assert all(r.success for r in answers), [r.message for r in answers]
        paths2 = [json.loads(r.message)["model"] for r in answers]
        assert len(set(paths + paths2 + [warm])) == 5, paths + paths2
        for p, bag in zip(paths2, bags):
            learned_from(p, bag)
        assert sorted(os.listdir(models)) == sorted(os.path.basename(p) for p in paths + paths2 + [warm])
        print(f"\ntwo learns at once: one learner {one_s:.2f} s for both, two learners {two_s:.2f} s; "
              f"four complete models: {', '.join(os.path.basename(p) for p in paths + paths2)}")
    finally:
        h.close()
        codes = [stop_process(p) for p in procs]
    assert codes == [0, 0], [process_output(p) for p in procs]


# --------------------------------------------------------------------------- the ccdmp node killed

class Robot:
    """A robot that follows the goals exactly: it publishes the last goal it got as its pose, at 100 Hz."""

    def __init__(self, h, start):
        self.stream = PoseStreamer(h.node, "/robot/pose", start)
        h.node.create_subscription(PoseStamped, "/ccdmp/follower_goal", self._on_goal, STREAM_SUB_QOS)

    def _on_goal(self, msg):
        p = msg.pose
        self.stream.pose = np.array([p.position.x, p.position.y, p.position.z, p.orientation.x, p.orientation.y,
                                     p.orientation.z, p.orientation.w])


def test_ccdmp_node_killed_mid_motion_and_restarted(handover_model, ros_domain):
    """
    SIGKILL of the ccdmp node 1 s into its 2 s approach, and a new node process, as a supervisor would restart it.

    With ``follower_state_topic`` (the robot's pose) the new run's first goal is where the robot is
    (it followed the last goal: within 1 mm of it) and the run reaches the handover pose. Killed
    there and restarted without it, the new process knows nothing of the last goal: its first goal
    is the demonstrated start (in the hand's frame), however far from where the robot is
    (measured; the goal limiter has no goal to move from).
    """
    domain = ros_domain
    handover = compose(HAND, HANDOVER_OFFSET)
    params = {"model_path": handover_model, "rate_hz": 100.0, "follower_state_topic": "/robot/pose"}
    h = RosHarness(domain_id=domain)
    leader = PoseStreamer(h.node, "/ccdmp/leader_pose", HAND)
    robot = Robot(h, [0.1, -0.1, 0.9, 0.0, 0.0, 0.0, 1.0])  # the demonstration's start
    goals = h.poses("/ccdmp/follower_goal")
    procs = []
    try:
        leader.start()
        robot.stream.start()
        runs = []
        for with_state, kill_after in ((True, 1.0), (True, 2.5), (False, 0.3)):
            t_start = time.monotonic()
            procs.append(start("ccdmp_node", domain, params if with_state else
                               dict(params, follower_state_topic="")))
            assert h.wait_for(lambda: goals.count() and goals.last()[0] > t_start, 30), process_output(procs[-1])
            time.sleep(kill_after)  # 1 s into the approach; then at the handover pose; then at once
            kill(procs[-1])
            time.sleep(0.2)
            runs.append(np.array([g[2] for g in goals.since(t_start)]))
        jump = [np.linalg.norm(runs[k + 1][0, :3] - runs[k][-1, :3]) for k in range(2)]
        # from the robot's pose: where the last goal sent it, and on to the handover pose
        assert jump[0] < 1e-3, jump
        assert np.linalg.norm(runs[1][-1, :3] - handover[:3]) < 0.005
        # without follower_state_topic: the demonstrated start again (in the hand's frame), wherever the robot is
        _t, demo_leader, demo_follower = handover_demo()
        assert np.allclose(demo_leader[0, 3:], [0, 0, 0, 1])  # the demonstrated hand's frame starts unturned
        demonstrated = HAND[:3] + demo_follower[0, :3] - demo_leader[0, :3]
        assert np.linalg.norm(runs[2][0, :3] - demonstrated) < 1e-3, (runs[2][0], demonstrated)
        assert jump[1] > 0.5
        print(f"\nccdmp node killed 1 s into the approach: restarted with follower_state_topic, first goal "
              f"{jump[0] * 1e3:.2f} mm from the last; restarted without it (killed at the handover pose), "
              f"{jump[1] * 1e3:.0f} mm away (the demonstrated start)")
    finally:
        leader.stop()
        robot.stream.stop()
        h.close()
        for p in procs:
            stop_process(p)
    assert "Traceback" not in "".join(process_output(p) for p in procs)
