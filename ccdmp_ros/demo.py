"""``ccdmp demo``: a handover learned from one demonstration, run end to end over localhost DDS.

What :func:`run_demo` does, in order:

1. Environment (for itself and its children): ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, the
   caller's ``ROS_DOMAIN_ID`` or :data:`DEFAULT_DOMAIN_ID`, ``ROS_LOG_DIR`` a temporary folder when
   unset.
2. Synthesises a handover demonstration (100 Hz, 3 s): the partner's hand (leader) moves towards a
   meeting point and turns a little; the robot's hand (follower) makes a minimum-jerk approach from
   the front of the partner's palm to the handover pose, a fixed pose in the partner hand's frame
   (:data:`HANDOVER_OFFSET`: 8 cm in front of the palm, facing it). Written as the rosbag2 bag
   ``DIR/demonstration`` (sqlite3, PoseStamped on ``/partner/pose`` and ``/robot/pose``, frame
   ``world``).
3. Starts ``leader_tracker``, ``ccdmp_learner`` and ``ccdmp_node`` as separate processes
   (``sys.executable -m ccdmp_ros.nodes.<name> --ros-args -p ...``), sets the learner's
   ``bag_path`` through its parameter service and calls ``/ccdmp_learner/learn`` (the model goes
   to ``DIR/model.yaml``), then sets ``ccdmp``'s ``model_path`` and calls ``/ccdmp/reload``. The
   ccdmp node runs with ``autostart:=false`` and ``leader_source:=topic``; ``/ccdmp/start`` is
   called once the partner stream flows through the tracker, at the start of the new motion.
4. Publishes a new partner motion that the demonstration did not contain (another start, a 35 deg
   turn plus a slow yaw and sideways drift that goes on until the end) on ``/partner/pose`` at
   100 Hz in real time (stamps = now), through ``leader_tracker`` -> ``/ccdmp/leader_pose`` ->
   ``ccdmp`` -> ``/ccdmp/follower_goal``, and records the three topics into the bag ``DIR/run``
   (:func:`ccdmp_ros.ros.tools.record_main` in a thread).
5. Writes ``DIR/model.yaml``, ``DIR/plot.png`` and ``DIR/summary.json`` (see :func:`run_demo`);
   node logs go to ``DIR/logs``.
6. Stops every child process (SIGINT, then SIGTERM, then SIGKILL, with timeouts), also on failure.
   Failures raise :class:`~ccdmp_ros.core.errors.CCDMPError` with a one-line reason.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError

__all__ = ["run_demo", "HANDOVER_OFFSET", "demonstration", "partner_motion", "compose",
           "to_local", "setup_env", "Child", "Probe", "Recorder"]

#: ROS_DOMAIN_ID used when the caller did not set one.
DEFAULT_DOMAIN_ID = 17
RATE_HZ = 100.0
DEMO_DURATION_S = 3.0
#: The new partner motion: main move, total streaming time (the drift goes on to the end).
RUN_MOVE_S = 3.5
RUN_DURATION_S = 5.0
#: Partner stream held at its start pose before the run starts (tracker output flowing).
HOLD_S = 0.5
#: After the partner stops, goals keep following its last pose; collected for this long.
TAIL_S = 0.3

#: Robot hand's handover pose in the partner hand's frame (x: palm normal): 8 cm in front of the
#: palm, turned by 180 deg about z so that the two hands face each other.
HANDOVER_OFFSET = np.array([0.08, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0])

PARTNER_TOPIC = "/partner/pose"
ROBOT_TOPIC = "/robot/pose"
LEADER_TOPIC = "/ccdmp/leader_pose"
GOAL_TOPIC = "/ccdmp/follower_goal"
FRAME = "world"


# --------------------------------------------------------------------------- geometry


def _yaw_quat(yaw) -> np.ndarray:
    yaw = np.asarray(yaw, dtype=float)
    z = np.zeros_like(yaw)
    return np.stack([z, z, np.sin(yaw / 2), np.cos(yaw / 2)], axis=-1)


def _min_jerk(s):
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def compose(frame, local) -> np.ndarray:
    """Global pose(s) (..., 7) of ``local`` given in the frame whose global pose is ``frame``."""
    frame = np.asarray(frame, dtype=float)
    local = np.asarray(local, dtype=float)
    return np.concatenate([frame[..., :3] + quat.rotate(frame[..., 3:], local[..., :3]),
                           quat.multiply(frame[..., 3:], local[..., 3:])], axis=-1)


def to_local(frame, pose) -> np.ndarray:
    """``pose`` (..., 7) expressed in the frame whose global pose is ``frame`` (inverse of compose)."""
    frame = np.asarray(frame, dtype=float)
    pose = np.asarray(pose, dtype=float)
    inv = quat.conjugate(frame[..., 3:])
    return np.concatenate([quat.rotate(inv, pose[..., :3] - frame[..., :3]),
                           quat.multiply(inv, pose[..., 3:])], axis=-1)


def _angle(q1, q2) -> float:
    """Rotation angle (rad) between unit quaternions."""
    return float(2.0 * np.arccos(min(1.0, abs(float(np.dot(q1, q2))))))


def demonstration(duration: float = DEMO_DURATION_S, rate_hz: float = RATE_HZ):
    """The handover demonstration.

    Returns
    -------
    t : ndarray (n,)
        Seconds from 0.
    partner : ndarray (n, 7)
        Partner hand: from (1.05, 0.35, 0.95), yaw 195 deg, along a minimum-jerk path to the
        meeting point (0.65, 0.05, 1.05), yaw 170 deg (a 25 deg turn); its x axis is the palm's
        normal, pointing at the robot.
    robot : ndarray (n, 7)
        Robot hand: from (0.25, -0.15, 0.85), yaw 0 (in front of the partner's palm), along a
        minimum-jerk path (orientation by slerp) to the handover pose
        ``compose(partner[-1], HANDOVER_OFFSET)``.
    """
    n = int(round(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    s = _min_jerk(t / duration)
    p0, p1 = np.array([1.05, 0.35, 0.95]), np.array([0.65, 0.05, 1.05])
    yaw0, yaw1 = np.radians(195.0), np.radians(170.0)
    partner = np.hstack([p0 + s[:, None] * (p1 - p0), _yaw_quat(yaw0 + s * (yaw1 - yaw0))])
    end = compose(partner[-1], HANDOVER_OFFSET)
    r0 = np.array([0.25, -0.15, 0.85, 0.0, 0.0, 0.0, 1.0])
    pos = r0[:3] + s[:, None] * (end[:3] - r0[:3])
    ori = quat.slerp(s, np.array([0.0, 1.0]), np.vstack([r0[3:], end[3:]]))
    robot = np.hstack([pos, ori])
    return t, partner, robot


def partner_motion(t) -> np.ndarray:
    """The new partner motion (not in the demonstration) at times ``t`` (s from its start).

    From (1.0, -0.30, 1.0), yaw 150 deg, a minimum-jerk move over :data:`RUN_MOVE_S` to
    (0.70, 0.20, 1.15), yaw 185 deg, plus a slow drift (2 cm/s sideways, 1 cm/s up,
    3 deg/s yaw) that never stops: the hand is still moving slowly when the run ends.
    """
    t = np.atleast_1d(np.asarray(t, dtype=float))
    s = _min_jerk(t / RUN_MOVE_S)[:, None]
    p0, p1 = np.array([1.0, -0.30, 1.0]), np.array([0.70, 0.20, 1.15])
    drift = np.array([0.0, 0.02, 0.01])
    pos = p0 + s * (p1 - p0) + t[:, None] * drift
    yaw = np.radians(150.0) + s[:, 0] * np.radians(35.0) + t * np.radians(3.0)
    return np.hstack([pos, _yaw_quat(yaw)])


# --------------------------------------------------------------------------- environment


def setup_env() -> dict:
    """Set the ROS environment in ``os.environ`` (inherited by the children); return it."""
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    domain = os.environ.get("ROS_DOMAIN_ID", "").strip()
    if not domain:
        os.environ["ROS_DOMAIN_ID"] = str(DEFAULT_DOMAIN_ID)
    elif not (domain.isdigit() and 0 <= int(domain) <= 232):
        raise CCDMPError(f"ROS_DOMAIN_ID={domain!r} is not a domain id (0-101 or 215-232)")
    if not os.environ.get("ROS_LOG_DIR"):
        os.environ["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ccdmp-demo-log-")
    env = dict(os.environ)
    env["PYTHONUNBUFFERED"] = "1"
    return env


# --------------------------------------------------------------------------- child processes


def _param_arg(name: str, value) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "[" + ",".join(_param_text(v) for v in value) + "]"
    else:
        text = _param_text(value)
    return f"{name}:={text}"


def _param_text(v) -> str:
    if isinstance(v, str):
        # quoted YAML string: paths with ':' or digits-only stay strings
        return "'" + v.replace("'", "''") + "'"
    return repr(v)


class Child:
    """A node subprocess whose output goes to a log file."""

    def __init__(self, name: str, module: str, params: dict, env: dict, log_dir: Path):
        self.name = name
        self.log_path = log_dir / f"{name}.log"
        cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args"]
        for k, v in params.items():
            cmd += ["-p", _param_arg(k, v)]
        self._log = open(self.log_path, "wb")
        try:
            self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL)
        except OSError as exc:
            self._log.close()
            raise CCDMPError(f"cannot start {name}: {exc}") from None

    def last_line(self) -> str:
        try:
            lines = [ln.strip() for ln in self.log_path.read_text(errors="replace").splitlines()
                     if ln.strip()]
        except OSError:
            return ""
        return lines[-1] if lines else ""

    def check_alive(self) -> None:
        rc = self.proc.poll()
        if rc is not None:
            if rc < 0:
                raise CCDMPError(f"{self.name} was killed by signal {-rc} (log: {self.log_path})")
            tail = self.last_line()
            raise CCDMPError(f"{self.name} exited with status {rc}" + (f": {tail}" if tail else ""))

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL; returns the exit status."""
        p = self.proc
        for sig, wait in ((signal.SIGINT, timeout), (signal.SIGTERM, 2.0), (signal.SIGKILL, 2.0)):
            if p.poll() is not None:
                break
            with contextlib.suppress(ProcessLookupError):
                p.send_signal(sig)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=wait)
        self._log.close()
        return p.poll()


# --------------------------------------------------------------------------- the demo's node


class Probe:
    """The demo's own node: partner publisher, goal/leader listeners, service clients."""

    def __init__(self, session):
        from geometry_msgs.msg import PoseStamped

        from ccdmp_ros.ros.common import STREAM_PUB_QOS, STREAM_SUB_QOS

        self.session = session
        self.children = ()
        self.node = session.node
        self.clock = self.node.get_clock()
        self.msg = PoseStamped()
        self.partner_pub = self.node.create_publisher(PoseStamped, PARTNER_TOPIC, STREAM_PUB_QOS)
        self.leader = []  # (arrival ns, stamp s, pose)
        self.goals = []
        self.node.create_subscription(PoseStamped, LEADER_TOPIC, self._cb(self.leader),
                                      STREAM_SUB_QOS)
        self.node.create_subscription(PoseStamped, GOAL_TOPIC, self._cb(self.goals),
                                      STREAM_SUB_QOS)

    def _cb(self, store):
        from msg_adapters import pose_stamped_to_array

        clock = self.clock

        def cb(msg):
            now = clock.now().nanoseconds
            stamp, pose = pose_stamped_to_array(msg)
            store.append((now, stamp, np.array(pose, dtype=float)))
        return cb

    def now_s(self) -> float:
        return self.clock.now().nanoseconds * 1e-9

    def publish(self, pose) -> float:
        from msg_adapters import fill_pose_stamped

        stamp = self.now_s()
        fill_pose_stamped(self.msg, pose, stamp, FRAME)
        self.partner_pub.publish(self.msg)
        return stamp

    def spin_until_time(self, deadline: float) -> None:
        """Spin (serving callbacks) until ``time.monotonic()`` reaches ``deadline``."""
        while (left := deadline - time.monotonic()) > 0:
            self.session.spin_once(min(left, 0.005))

    def wait(self, predicate, timeout: float, what: str, children=()) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            for c in children:
                c.check_alive()
            if time.monotonic() > end:
                raise CCDMPError(f"timed out after {timeout:g} s waiting for {what}")
            self.session.spin_once(0.02)

    def set_params(self, node_name: str, values: dict, timeout: float = 10.0) -> None:
        from rcl_interfaces.srv import SetParameters

        from ccdmp_ros.ros import tools as ros_tools

        client = self.node.create_client(SetParameters, f"/{node_name}/set_parameters")
        try:
            req = SetParameters.Request(parameters=[
                ros_tools.parameter_msg(k, v, str(v), 0) for k, v in values.items()])
            resp = ros_tools.call_service(self.session, client, req, timeout,
                                          f"setting parameters of {node_name}", threading.Event(),
                                          resend_s=ros_tools.PARAMETER_RESEND_S)
        finally:
            self.node.destroy_client(client)
        for (k, v), r in zip(values.items(), resp.results):
            if not r.successful:
                raise CCDMPError(f"{node_name} refused {k}={v!r}: {' '.join(r.reason.split())}")

    def trigger(self, service: str, timeout: float = 10.0):
        try:
            return self._trigger(service, timeout)
        except CCDMPError:
            for c in self.children:  # a dead node is the better reason
                c.check_alive()
            raise

    def _trigger(self, service: str, timeout: float):
        from std_srvs.srv import Trigger

        from ccdmp_ros.ros import tools as ros_tools

        client = self.node.create_client(Trigger, service)
        try:
            resp = ros_tools.call_service(self.session, client, Trigger.Request(), timeout,
                                   f"service {service}", threading.Event())
        finally:
            self.node.destroy_client(client)
        if not resp.success:
            raise CCDMPError(f"{service} failed: {' '.join(resp.message.split())}")
        return resp.message


class Recorder:
    """``ros_tools.record_main`` in a thread, stopped with an event."""

    def __init__(self, path: Path, topics):
        from ccdmp_ros.ros import tools as ros_tools

        self.stop_event = threading.Event()
        self.ready = threading.Event()
        self.rc = None
        self.output = ""
        args = argparse.Namespace(output=str(path), topics=list(topics), storage="sqlite3",
                                  duration=None, stop_event=self.stop_event,
                                  ready_event=self.ready)
        self._stdout = io.StringIO()

        def run():
            self.rc = ros_tools.record_main(args)

        self._run = run
        self.thread = None

    def start(self):
        self.thread = threading.Thread(target=self._run, name="ccdmp-demo-record", daemon=True)
        self.thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        if self.thread is None:
            return
        self.stop_event.set()
        # record_main prints one JSON line on stdout when it closes the bag: keep it out of
        # the demo's own JSON output (nothing else prints while this waits).
        with contextlib.redirect_stdout(self._stdout):
            self.thread.join(timeout)
        self.output = self._stdout.getvalue().strip()
        if self.thread.is_alive():
            raise CCDMPError(f"the recorder did not stop within {timeout:g} s")
        self.thread = None


# --------------------------------------------------------------------------- main job


_OUTPUTS = ("demonstration", "run", "model.yaml", "plot.png", "summary.json", "logs")


def _clean(out: Path) -> None:
    """Remove the outputs of an earlier run (only the demo's own files)."""
    for name in _OUTPUTS:
        p = out / name
        if p.is_dir() and not p.is_symlink():
            shutil.rmtree(p)
        elif p.exists() or p.is_symlink():
            p.unlink()


def run_demo(out_dir="ccdmp-demo") -> dict:
    """Run the handover demo (see the module docstring) and return its summary.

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
    out = Path(out_dir).resolve()
    try:
        out.mkdir(parents=True, exist_ok=True)
        _clean(out)
        (out / "logs").mkdir()
    except OSError as exc:
        raise CCDMPError(f"cannot prepare output folder {str(out)!r}: {exc.strerror or exc}") \
            from None

    from ccdmp_ros.io.bags import read_pose_topic, write_pose_bag

    # 2. the demonstration
    t_demo, demo_partner, demo_robot = demonstration()
    demo_bag = out / "demonstration"
    write_pose_bag(demo_bag, {PARTNER_TOPIC: (t_demo, demo_partner, FRAME),
                              ROBOT_TOPIC: (t_demo, demo_robot, FRAME)})
    offset = to_local(demo_partner[-1], demo_robot[-1])  # the demonstrated handover pose (local)
    model_path = out / "model.yaml"
    run_bag = out / "run"

    children: list[Child] = []
    recorder = None
    session = None
    try:
        # 3. the nodes
        log_dir = out / "logs"
        children.append(Child("leader_tracker", "leader_tracker", {
            "partner_topics": [PARTNER_TOPIC], "output_topic": LEADER_TOPIC,
            "world_frame": FRAME, "rate_hz": RATE_HZ, "stale_timeout_s": 0.5}, env, log_dir))
        children.append(Child("ccdmp_learner", "ccdmp_learner", {
            "model_dir": str(out), "output_path": str(model_path),
            "leader_topic": PARTNER_TOPIC, "follower_topic": ROBOT_TOPIC,
            "mode": "discrete-discrete", "n_basis": 30}, env, log_dir))
        children.append(Child("ccdmp_node", "ccdmp_node", {
            "rate_hz": RATE_HZ, "leader_topic": LEADER_TOPIC, "goal_topic": GOAL_TOPIC,
            "leader_source": "topic", "world_frame": FRAME, "autostart": False,
            "stale_timeout_s": 0.5}, env, log_dir))

        from ccdmp_ros.ros.tools import RosSession

        session = RosSession(f"ccdmp_demo_{os.getpid()}")
        probe = Probe(session)
        probe.children = children
        graph = session.node

        def services():
            return {name for name, _types in graph.get_service_names_and_types()}

        need = {"/ccdmp_learner/learn", "/ccdmp_learner/set_parameters", "/ccdmp/reload",
                "/ccdmp/start", "/ccdmp/stop", "/ccdmp/set_parameters"}
        probe.wait(lambda: need <= services(), 30.0, "the nodes' services", children)

        # learn from the demonstration bag through the learner node
        probe.set_params("ccdmp_learner", {"bag_path": str(demo_bag)})
        learn_msg = probe.trigger("/ccdmp_learner/learn", timeout=60.0)
        try:
            learn = json.loads(learn_msg)
        except ValueError:
            learn = {"message": learn_msg}
        if not model_path.is_file():
            raise CCDMPError(f"/ccdmp_learner/learn succeeded but wrote no {model_path}")
        probe.set_params("ccdmp", {"model_path": str(model_path)})
        reload_msg = probe.trigger("/ccdmp/reload")

        # 4. record, wait for every reader, then stream the partner
        recorder = Recorder(run_bag, [PARTNER_TOPIC, LEADER_TOPIC, GOAL_TOPIC])
        recorder.start()
        probe.wait(recorder.ready.is_set, 15.0, "the recorder to subscribe", children)
        # readers: /partner/pose tracker + recorder; /ccdmp/leader_pose ccdmp + recorder + probe;
        # /ccdmp/follower_goal recorder + probe
        probe.wait(lambda: (probe.partner_pub.get_subscription_count() >= 2
                            and graph.count_subscribers(LEADER_TOPIC) >= 3
                            and graph.count_subscribers(GOAL_TOPIC) >= 2
                            and graph.count_publishers(GOAL_TOPIC) >= 1), 15.0,
                   "the topics to match", children)

        sent = []  # (stamp s, pose)
        first = partner_motion(0.0)[0]
        period = 1.0 / RATE_HZ
        t0 = time.monotonic()
        k = 0
        # hold the start pose until the tracker's output flows
        while time.monotonic() - t0 < HOLD_S or not probe.leader:
            if time.monotonic() - t0 > 10.0:
                for c in children:
                    c.check_alive()
                raise CCDMPError(f"no pose on {LEADER_TOPIC} from leader_tracker within 10 s")
            probe.publish(first)
            k += 1
            probe.spin_until_time(t0 + k * period)
        start_msg = probe.trigger("/ccdmp/start")
        n_run = int(round(RUN_DURATION_S * RATE_HZ)) + 1
        t_run = np.arange(n_run) * period
        run_poses = partner_motion(t_run)
        t1 = time.monotonic()
        for i in range(n_run):
            probe.spin_until_time(t1 + i * period)
            sent.append((probe.publish(run_poses[i]), run_poses[i]))
            if i % 25 == 0:
                for c in children:
                    c.check_alive()
        probe.spin_until_time(time.monotonic() + TAIL_S)
        goals_end = len(probe.goals)
        probe.trigger("/ccdmp/stop")
        probe.spin_until_time(time.monotonic() + 0.05)
        for c in children:
            c.check_alive()
        recorder.stop()
        if recorder.rc != 0:
            raise CCDMPError(f"recording {run_bag} failed (status {recorder.rc})")
        recorder = None
    finally:
        if recorder is not None:
            with contextlib.suppress(Exception):
                recorder.stop()
        if session is not None:
            session.close()
        status = {c.name: c.stop() for c in children}
    bad = {k: v for k, v in status.items() if v != 0}
    if bad:
        raise CCDMPError("nodes did not exit cleanly: "
                         + ", ".join(f"{k} status {v}" for k, v in bad.items()))

    # 5. results
    goals = probe.goals[:goals_end]
    if len(goals) < 10:
        raise CCDMPError(f"only {len(goals)} goals received on {GOAL_TOPIC}")
    summary = _summarise(sent, probe.leader, goals, offset, learn)
    # the bags read back
    counts = {}
    for topic in (PARTNER_TOPIC, LEADER_TOPIC, GOAL_TOPIC):
        t_b, p_b, frame = read_pose_topic(run_bag, topic)
        counts[topic] = int(len(t_b))
    _, run_goals, _ = read_pose_topic(run_bag, GOAL_TOPIC)
    summary.update({
        "out_dir": str(out),
        "demonstration_bag": str(demo_bag),
        "run_bag": str(run_bag),
        "run_bag_messages": counts,
        "model": str(model_path),
        "plot": str(out / "plot.png"),
        "reload": reload_msg,
        "start": start_msg,
        "ros_domain_id": int(os.environ["ROS_DOMAIN_ID"]),
        "wall_time_s": round(time.monotonic() - t_begin, 2),
    })
    _plot(out / "plot.png", t_demo, demo_partner, demo_robot, np.array([p for _, p in sent]),
          np.array([g[2] for g in goals]), compose(sent[-1][1], offset))
    summary["wall_time_s"] = round(time.monotonic() - t_begin, 2)
    tmp = out / "summary.json.tmp"
    tmp.write_text(json.dumps(summary, indent=2) + "\n")
    os.replace(tmp, out / "summary.json")
    return summary


def _summarise(sent, leader, goals, offset, learn) -> dict:
    """Distances, rate and latency from what the demo's node sent and received."""
    final_partner = sent[-1][1]
    handover = compose(final_partner, offset)
    final_goal = goals[-1][2]
    local = to_local(final_partner, final_goal)

    arrivals = np.array([g[0] for g in goals], dtype=np.int64) * 1e-9
    periods = np.diff(arrivals)
    rate = (len(arrivals) - 1) / (arrivals[-1] - arrivals[0])

    # Latency, partner publish -> the goal that used it. The goal's header stamp is the ROS
    # time of the ccdmp step that computed it; that step used the latest /ccdmp/leader_pose
    # received before it, and each leader pose carries the stamp of the partner message it
    # tracks (= the partner's publish time, stamps = now). The demo's node receives the
    # tracker's output at (within a fraction of a ms) the same time as ccdmp does, so for each
    # goal we take the latest leader pose that reached the demo before the goal's stamp;
    # latency = goal arrival at the demo - that partner stamp. All on one machine's system
    # clock. It includes the two 100 Hz sampling stages (tracker timer, ccdmp timer: 0-10 ms
    # each) besides transport; near a tie of the two timers the match can be one sample off.
    lead_arr = np.array([m[0] for m in leader], dtype=np.int64)
    lead_stamp = np.array([m[1] for m in leader])
    goal_stamp_ns = np.array([int(round(g[1] * 1e9)) for g in goals], dtype=np.int64)
    # Only while the partner streams: after it stops, the tracker republishes its last sample
    # (old stamp) until that goes stale, which is not latency.
    first_s, last_s = sent[0][0], sent[-1][0]
    idx = np.searchsorted(lead_arr, goal_stamp_ns, side="right") - 1
    streaming = (goal_stamp_ns * 1e-9 >= first_s) & (goal_stamp_ns * 1e-9 <= last_s + 0.005)
    ok = idx >= 0
    use = ok & streaming
    latency = arrivals[use] - lead_stamp[idx[use]]
    transport = arrivals - goal_stamp_ns * 1e-9  # ccdmp publish -> demo receive
    lead_s = lead_arr * 1e-9
    in_run = (lead_s >= first_s) & (lead_s <= last_s + 0.005)
    tracker_hop = lead_s[in_run] - lead_stamp[in_run]  # partner publish -> tracker output received

    # frame following while the partner still moves: each goal vs the leader pose it used
    # composed with the offset (independent of lag)
    sel = np.flatnonzero(use & (goal_stamp_ns * 1e-9 > last_s - 1.0))
    follow_err = [float(np.linalg.norm(goals[j][2][:3]
                                       - compose(leader[idx[j]][2], offset)[:3])) for j in sel]

    def pct(x, q):
        return round(float(np.percentile(x, q)) * 1e3, 3) if len(x) else None

    return {
        "final_distance_m": float(np.linalg.norm(final_goal[:3] - handover[:3])),
        "final_angle_deg": float(np.degrees(_angle(final_goal[3:], handover[3:]))),
        "final_local_offset": [float(v) for v in local[:3]],
        "demonstrated_offset": [float(v) for v in offset[:3]],
        "handover_pose": [float(v) for v in handover],
        "final_goal": [float(v) for v in final_goal],
        "final_partner": [float(v) for v in final_partner],
        "start_goal_to_handover_m": float(np.linalg.norm(goals[0][2][:3] - handover[:3])),
        "follow_error_last_s_max_m": max(follow_err) if follow_err else None,
        "goals": len(goals),
        "partner_messages": len(sent),
        "rate_hz": float(rate),
        "period_ms": {"p50": pct(periods, 50), "p99": pct(periods, 99), "max": pct(periods, 100)},
        "latency_ms": {"p50": pct(latency, 50), "p99": pct(latency, 99),
                       "samples": int(len(latency)),
                       "definition": "goal arrival - stamp of the partner pose the goal used, "
                                     "while the partner streams"},
        "latency_components_ms": {
            "partner_to_tracker_output_p50": pct(tracker_hop, 50),
            "partner_to_tracker_output_p99": pct(tracker_hop, 99),
            "goal_transport_p50": pct(transport, 50),
            "goal_transport_p99": pct(transport, 99)},
        "learn": learn,
    }


def _plot(path: Path, t_demo, demo_partner, demo_robot, partner, goals, handover) -> None:
    """Top (x-y) and side (x-z) views: new partner path, goals, demonstration, handover pose."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 2, figsize=(11, 4.8), dpi=90)
    for ax, (i, j, name) in zip(axes, ((0, 1, "top view (x-y)"), (0, 2, "side view (x-z)"))):
        ax.plot(demo_partner[:, i], demo_partner[:, j], color="0.7", lw=1.2, ls="--",
                label="demonstration: partner")
        ax.plot(demo_robot[:, i], demo_robot[:, j], color="0.4", lw=1.2, ls="--",
                label="demonstration: robot")
        ax.plot(partner[:, i], partner[:, j], color="tab:orange", lw=2,
                label="new partner motion")
        ax.plot(goals[:, i], goals[:, j], color="tab:blue", lw=2, label="follower goals (ccdmp)")
        for traj, c in ((partner, "tab:orange"), (goals, "tab:blue")):
            ax.plot(traj[0, i], traj[0, j], "o", color=c, ms=7, mfc="white")
            ax.plot(traj[-1, i], traj[-1, j], "s", color=c, ms=7)
        if i == 0 and j == 1:  # palm normals of the partner (heading) every 0.5 s
            step = max(1, len(partner) // 10)
            d = quat.rotate(partner[::step, 3:], np.array([1.0, 0.0, 0.0])) * 0.05
            ax.quiver(partner[::step, 0], partner[::step, 1], d[:, 0], d[:, 1], color="tab:orange",
                      angles="xy", scale_units="xy", scale=1, width=0.004)
        ax.plot(handover[i], handover[j], "*", color="tab:red", ms=15,
                label="handover pose (final partner + offset)")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]" if j == 1 else "z [m]")
        ax.set_title(name)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].plot([], [], "ko", mfc="white", label="start")
    axes[0].plot([], [], "ks", label="end")
    axes[1].legend(*axes[0].get_legend_handles_labels(), fontsize=7, loc="lower right")
    fig.suptitle("CCDMP handover: robot goal follows a new partner motion in the partner's frame",
                 fontsize=10)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
