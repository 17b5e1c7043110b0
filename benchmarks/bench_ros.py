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
ROS benchmark: goal-stream rate, period jitter and partner-to-goal latency at 100/500/1000 Hz.

Set-up (all on localhost-only DDS, one domain of its own)
--------------------------------------------------------
* ``leader_tracker`` and ``ccdmp_node`` run as separate processes, exactly as users start them
  (``python -m ccdmp_ros.nodes.<node> --ros-args -p ...``), with a handover model learned at
  start from a synthetic demonstration; ``rate_hz`` of both is set to the rate under test
  through their parameter services (which also exercises run-time rate changes).
* Side by side, in the same run, a trivial **timer relay** (``--timer-relay``): keeps the latest
  input and republishes it from an rclpy timer at the rate under test, the plain rclpy way to
  write a fixed-rate node, without any work (the tracker schedules its control loop in the spin
  loop instead, the ccdmp node in a thread of its own, see ``ccdmp_ros.ros.control_loop.ControlLoop``).
  The ccdmp node publishes all its outputs (goal, twist, phase, state, diagnostics, planned path)
  and runs its goal limiter on every tick with the limits at 0 (pass-through): the latency
  probe's steps are teleports, which the default limits would spread over a quarter second.
* And a trivial **relay** process (this script with ``--relay``):
  subscribe ``/bench/relay_in`` -> republish on ``/bench/relay``, with the same executor
  (EventsExecutor in a spin_once loop) and the same QoS as the nodes. It is the floor of what
  any Python node pipeline can do here. For each rate the two pipelines are measured one
  after the other (the partner stream goes to one input at a time), so that on a two-core
  machine neither steals the other's CPU; the idle pipeline stays up (the tracker publishes
  nothing while its partner is stale, the ccdmp node pauses).
* This process publishes the partner pose at the rate under test from a dedicated thread and
  receives the goal and relay streams with an EventsExecutor in another thread.

What is measured, and how
-------------------------
* **achieved rate**: received goals / time span, over the measurement window (8 s).
* **period p50/p99**: of the inter-arrival times of goals at this process (so it includes
  DDS delivery and this process's own scheduling), and **jitter p99**: p99 of
  ``|period - 1/rate|``. ``stamp p99`` is the p99 period of the goals' header stamps, i.e. the
  node's own timer jitter, free of transport.
* **latency**: the partner pose alternates between two positions 0.5 m apart along x, 20 times
  a second (every ``rate/20``-th message). A translation of the leader translates the CCDMP
  goal by exactly the same vector (``p_follower = p_leader + R_leader p_local``, orientation
  unchanged), so the first goal that shows the new side is the first goal computed from that
  partner sample. Latency = its arrival time - the publish time of the partner message, both
  on this process's monotonic clock: no clock comparison across processes and no
  instrumentation in the nodes. The goal pipeline includes two fixed-rate samplers (the
  tracker's timer and the ccdmp timer), so on top of three DDS hops it waits on average about
  one period and at worst about two periods of the rate: that is the honest latency a
  controller sees. The relay has one hop fewer and no sampler.
  Measurement starts after the follower's local motion has ended (the goal then only moves
  with the leader).
* **CPU**: user+system time of each node process over the window (``/proc``), in % of a core.

Results are printed as a markdown table and written to ``benchmarks/ros_results.md``.
Run: ``ROS_LOG_DIR=$(mktemp -d) .venv/bin/python benchmarks/bench_ros.py`` (``make bench``).

"""

from __future__ import annotations

import argparse
import math
import os
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

import readme_tables  # beside this script

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DOMAIN = 99
RATES = (100, 500, 1000)
TOGGLE_HZ = 20.0
STEP_M = 0.5
SETTLE_S = 1.5
MEASURE_S = 8.0
X0 = 0.6


def _env() -> dict:
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    env["ROS_DOMAIN_ID"] = str(DOMAIN)
    env["ROS_LOG_DIR"] = tempfile.mkdtemp(prefix="ccdmp-bench-log-")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


# --------------------------------------------------------------------------- relay process
def relay_main() -> None:
    """Run the trivial relay: /partner/pose -> /bench/relay, same executor and QoS as the nodes."""
    from geometry_msgs.msg import PoseStamped
    import rclpy
    from rclpy.node import Node

    from ccdmp_ros.ros.executor import run_node
    from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS

    rclpy.init()
    node = Node("bench_relay")
    pub = node.create_publisher(PoseStamped, "/bench/relay", STREAM_PUB_QOS)
    node.create_subscription(PoseStamped, "/bench/relay_in", pub.publish, STREAM_SUB_QOS)
    run_node(node)


def timer_relay_main() -> None:
    """
    Run the trivial timer relay: the plain rclpy fixed-rate node, with no work in it.

    It keeps the latest /bench/timer_in and republishes it on /bench/timer_relay from an rclpy
    timer at ``rate_hz`` (while the input is fresh).
    """
    from geometry_msgs.msg import PoseStamped
    import rclpy
    from rclpy.node import Node

    from ccdmp_ros.ros.executor import run_node
    from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS

    rclpy.init()
    node = Node("bench_timer_relay")
    node.declare_parameter("rate_hz", 100.0)
    pub = node.create_publisher(PoseStamped, "/bench/timer_relay", STREAM_PUB_QOS)
    state = {"msg": None, "arrival": 0.0}

    def on_msg(msg):
        state["msg"] = msg
        state["arrival"] = time.monotonic()

    def tick():
        if state["msg"] is not None and time.monotonic() - state["arrival"] < 0.2:
            pub.publish(state["msg"])

    node.create_subscription(PoseStamped, "/bench/timer_in", on_msg, STREAM_SUB_QOS)
    timer = [node.create_timer(0.01, tick)]

    def on_set(params):
        from rcl_interfaces.msg import SetParametersResult

        for prm in params:
            if prm.name == "rate_hz":
                node.destroy_timer(timer[0])
                timer[0] = node.create_timer(1.0 / float(prm.value), tick)
        return SetParametersResult(successful=True)

    node.add_on_set_parameters_callback(on_set)
    run_node(node)


# --------------------------------------------------------------------------- helpers
def _hand(t: np.ndarray) -> np.ndarray:
    """Return the demonstrated partner's hand (n, 7) at times ``t`` (s): a 2 s minimum-jerk reach."""
    s = np.clip(np.asarray(t, dtype=float) / 2.0, 0, 1)
    s = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    return np.hstack([np.array([0.9, 0.4, 1.0]) + s * np.array([-0.3, -0.4, 0.1]),
                      np.tile([0.0, 0.0, 0.0, 1.0], (s.shape[0], 1))])


class HandoverRepeats:
    """
    The partner's hand doing the demonstrated reach at ``pace`` times its speed, again and again.

    Each repetition: ``REST_S`` still at the start, the reach, ``REST_S`` still at its end; then the
    hand is back at the start (the bench resets the run there, a new handover).
    """

    REST_S = 0.5

    def __init__(self, pace: float) -> None:
        self.pace = pace
        self.period = 2.0 / pace + 2 * self.REST_S
        self._cycle = -1

    def __call__(self, t: float):
        """Return the pose at ``t`` (s from the first start) and whether a repetition began."""
        cycle, u = divmod(t, self.period)
        again = int(cycle) != self._cycle
        self._cycle = int(cycle)
        return _hand(np.array([max(u - self.REST_S, 0.0) * self.pace]))[0], again


def _handover_model(folder: str) -> str:
    """Learn a handover model from a synthetic minimum-jerk demonstration."""
    from ccdmp_ros.io import jobs

    t = np.arange(201) / 100.0
    s = np.clip(t / 2.0, 0, 1)
    s = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    leader = _hand(t)
    end = leader[-1, :3] + np.array([0.12, 0.0, 0.02])
    follower = np.hstack([np.array([0.1, -0.1, 0.9]) + s * (end - np.array([0.1, -0.1, 0.9])),
                          np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    path = os.path.join(folder, "handover.yaml")
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader),
                       output=path)
    return path


def _cpu_s(pid: int) -> float:
    with open(f"/proc/{pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def _start(args, log_dir):
    log = open(os.path.join(log_dir, f"{args[0].replace('/', '_')}.log"), "w")
    return subprocess.Popen(args[1:], env=_env(), stdout=log, stderr=subprocess.STDOUT, cwd=REPO)


class Stream:
    """Arrivals (monotonic ns), header stamps and x of one PoseStamped topic."""

    def __init__(self, node, topic, qos):
        from geometry_msgs.msg import PoseStamped

        self.arrival = []
        self.stamp = []
        self.x = []
        self.recording = False
        node.create_subscription(PoseStamped, topic, self._cb, qos)

    def _cb(self, msg):
        if self.recording:
            self.arrival.append(time.monotonic_ns())
            st = msg.header.stamp
            self.stamp.append(st.sec * 10**9 + st.nanosec)
            self.x.append(msg.pose.position.x)

    def reset(self):
        self.arrival, self.stamp, self.x = [], [], []


class Partner:
    """Publishes the partner pose at ``rate`` Hz, toggling x by STEP_M at TOGGLE_HZ."""

    def __init__(self, node, qos):
        from geometry_msgs.msg import PoseStamped

        from msg_adapters import fill_pose_stamped

        self._fill = fill_pose_stamped
        self.pubs = {"goal": node.create_publisher(PoseStamped, "/partner/pose", qos),
                     "relay": node.create_publisher(PoseStamped, "/bench/relay_in", qos),
                     "timer": node.create_publisher(PoseStamped, "/bench/timer_in", qos)}
        self.target = "goal"
        self.msg = PoseStamped()
        self.rate = 100.0
        self.toggles = []  # (publish monotonic ns, new side 0/1)
        self.recording = False
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self.pose = np.array([X0, 0.0, 1.1, 0.0, 0.0, 0.0, 1.0])
        self.motion = None  # a function of time (s) -> pose (7,), instead of the toggles
        self.motion_t0 = 0.0
        self.repeats = threading.Event()  # set when the motion starts over (the bench resets the run)

    def start(self):
        self._thread.start()

    def stop(self):
        self._stop.set()
        self._thread.join()

    def _run(self):
        k, side = 0, 0
        rate = self.rate
        t_next = time.monotonic()
        while not self._stop.is_set():
            if rate != self.rate:
                rate, k, t_next = self.rate, 0, time.monotonic()
            every = max(1, int(round(rate / TOGGLE_HZ)))
            motion = self.motion
            toggled = motion is None and k % every == 0
            if motion is not None:
                pose, again = motion(time.monotonic() - self.motion_t0)
                self.pose[:] = pose
                if again:
                    self.repeats.set()
            elif toggled:
                side = 1 - side
                self.pose[0] = X0 + STEP_M * side
            self._fill(self.msg, self.pose, time.time(), "world")
            t_pub = time.monotonic_ns()
            self.pubs[self.target].publish(self.msg)
            if toggled and self.recording:
                self.toggles.append((t_pub, side))
            k += 1
            t_next += 1.0 / rate
            delay = t_next - time.monotonic()
            if delay > 0:
                time.sleep(delay)
            elif delay < -0.05:  # fell far behind: do not burst to catch up
                t_next = time.monotonic()


def _latencies(toggles, stream, x_ref):
    """Latency (ms) from each toggle to the first arrival showing the new side."""
    arr = np.asarray(stream.arrival)
    if arr.size == 0:
        return np.array([]), len(toggles)
    side = (np.asarray(stream.x) - x_ref) > STEP_M / 2
    out, missed = [], 0
    for j, (t_pub, new) in enumerate(toggles):
        t_end = toggles[j + 1][0] if j + 1 < len(toggles) else t_pub + 10**9
        idx = np.searchsorted(arr, t_pub, side="right")
        hit = None
        while idx < arr.size and arr[idx] < t_end:
            if side[idx] == bool(new):
                hit = arr[idx]
                break
            idx += 1
        if hit is None:
            missed += 1
        else:
            out.append((hit - t_pub) / 1e6)
    return np.asarray(out), missed


def _row(rate, name, stream, toggles, x_ref, cpu):
    arr = np.asarray(stream.arrival, dtype=np.int64)
    n = arr.size
    if n < 3:
        return f"| {rate} | {name} | {n} msgs | | | | | | | |"
    span = (arr[-1] - arr[0]) / 1e9
    periods = np.diff(arr) / 1e6
    nominal = 1000.0 / rate
    stamps = np.diff(np.asarray(stream.stamp, dtype=np.int64)) / 1e6
    lat, missed = _latencies(toggles, stream, x_ref)
    lat50 = f"{np.percentile(lat, 50):.2f}" if lat.size else "-"
    lat99 = f"{np.percentile(lat, 99):.2f}" if lat.size else "-"
    return (f"| {rate} | {name} | {(n - 1) / span:.1f} | {np.percentile(periods, 50):.3f} | "
            f"{np.percentile(periods, 99):.3f} | {np.percentile(np.abs(periods - nominal), 99):.3f} | "
            f"{np.percentile(stamps, 99):.3f} | {lat50} | {lat99} | {lat.size}/{len(toggles)} | "
            f"{cpu} |")


# --------------------------------------------------------------------------- bench
PARTNER_PACE = 0.8


def _partner_clock_row(node, params_client, partner, goals, procs, loads) -> str:
    """
    Measure the goal stream at the last rate with ``clock_source: partner`` (the estimator in every tick).

    The partner does the demonstrated reach at :data:`PARTNER_PACE` times its speed, again and
    again (:class:`HandoverRepeats`); each repetition is a new run (``~/reset``). Besides rate,
    jitter and CPU it reports when the node's estimate of the partner's progress (``~/phase``)
    reached the end of the demonstrated motion, against the partner's own arrival, in % of the
    partner's motion time (the time clock would be 20 % early): the estimator followed the partner.
    """
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import SetParameters
    from rclpy.parameter import Parameter
    from std_msgs.msg import Float64MultiArray
    from std_srvs.srv import Trigger

    from ccdmp_ros.core.canonical_clock import DEFAULT_ALPHA
    from ccdmp_ros.ros.qos import STREAM_SUB_QOS

    rate = RATES[-1]
    req = SetParameters.Request(parameters=[ParameterMsg(
        name="clock_source", value=Parameter("clock_source", value="partner").get_parameter_value())])
    res = params_client.call(req, timeout_sec=10)
    if res is None or not res.results[0].successful:
        raise RuntimeError("could not set the ccdmp node's clock_source to partner")
    reload, reset = (node.create_client(Trigger, f"/ccdmp/{name}") for name in ("reload", "reset"))
    for client in (reload, reset):
        client.wait_for_service(timeout_sec=30)
    motion = HandoverRepeats(PARTNER_PACE)
    seen = []  # (arrival s since the motion's start, the partner's estimated progress)

    def on_phase(msg):
        if goals.recording and msg.data[3] > 0.0:
            seen.append((time.monotonic() - partner.motion_t0, -math.log(msg.data[3]) / DEFAULT_ALPHA))

    node.create_subscription(Float64MultiArray, "/ccdmp/phase", on_phase, STREAM_SUB_QOS)
    partner.repeats.clear()
    partner.motion_t0 = time.monotonic()
    partner.motion = motion
    partner.target = "goal"
    res = reload.call(Trigger.Request(), timeout_sec=30)
    if res is None or not res.success:
        raise RuntimeError(f"ccdmp ~/reload failed: {None if res is None else res.message}")
    t_end = time.monotonic() + SETTLE_S + MEASURE_S
    t_rec = t_end - MEASURE_S
    cpu0 = None
    while time.monotonic() < t_end:
        if partner.repeats.wait(0.01):
            partner.repeats.clear()
            reset.call_async(Trigger.Request())  # a new handover: the run starts over
        if cpu0 is None and time.monotonic() >= t_rec:
            goals.reset()
            cpu0 = {n: _cpu_s(p.pid) for n, p in procs.items()}
            load0 = os.getloadavg()[0]
            goals.recording = True
    goals.recording = False
    cpu = {n: 100 * (_cpu_s(p.pid) - cpu0[n]) / MEASURE_S for n, p in procs.items()}
    loads.append(max(load0, os.getloadavg()[0]))
    partner.motion = None
    # per repetition: when the estimated progress reached 1, against the partner's arrival
    reach = 2.0 / PARTNER_PACE
    errors = []
    for cycle in sorted({int(t // motion.period) for t, _ in seen}):
        mine = [(t - cycle * motion.period, p) for t, p in seen if int(t // motion.period) == cycle]
        # from this repetition's run on (the reset is asynchronous: the last run's phase comes first)
        begun = next((k for k, (_t, p) in enumerate(mine) if p < 0.5), None)
        done = [t for t, p in mine[begun:] if p >= 1.0] if begun is not None else []
        if done:
            errors.append((done[0] - motion.REST_S - reach) / reach * 100.0)
    arrival = ", ".join(f"{e:+.0f}" for e in errors) + " %" if errors else "-"
    return (_row(rate, f"tracker + ccdmp, clock driven by a partner at {PARTNER_PACE:g}x (arrival {arrival})",
                 goals, [], 0.0, f"{cpu['leader_tracker']:.0f} + {cpu['ccdmp']:.0f}").replace("| 0/0 |", "| - |"))


def bench() -> str:
    from rcl_interfaces.msg import Parameter as ParameterMsg
    from rcl_interfaces.srv import SetParameters
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    from ccdmp_ros.ros.executor import make_executor, spin_loop
    from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS

    work = tempfile.mkdtemp(prefix="ccdmp-bench-")
    model = _handover_model(work)
    py = sys.executable
    procs = {
        "leader_tracker": _start(["tracker", py, "-m", "ccdmp_ros.nodes.leader_tracker",
                                  "--ros-args", "-p", "rate_hz:=100.0"], work),
        # the latency probe's partner steps are 0.5 m teleports, which the goal limits would spread
        # over a quarter second: limits 0 pass them through while the limiter still runs every tick
        "ccdmp": _start(["ccdmp", py, "-m", "ccdmp_ros.nodes.ccdmp_node", "--ros-args",
                         "-p", f"model_path:={model}", "-p", "rate_hz:=100.0",
                         "-p", "max_linear_speed:=0.0", "-p", "max_linear_acceleration:=0.0",
                         "-p", "max_angular_speed:=0.0"], work),
        "relay": _start(["relay", py, os.path.abspath(__file__), "--relay"], work),
        "timer_relay": _start(["timer_relay", py, os.path.abspath(__file__), "--timer-relay"], work),
    }
    ctx = Context()
    os.environ.update({k: v for k, v in _env().items() if k.startswith("ROS_")})
    rclpy.init(context=ctx, domain_id=DOMAIN)
    node = rclpy.create_node("bench", context=ctx)
    goals = Stream(node, "/ccdmp/follower_goal", STREAM_SUB_QOS)
    relay = Stream(node, "/bench/relay", STREAM_SUB_QOS)
    timer_relay = Stream(node, "/bench/timer_relay", STREAM_SUB_QOS)
    partner = Partner(node, STREAM_PUB_QOS)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    stop = threading.Event()
    spin = threading.Thread(target=spin_loop, args=(ex, ctx, 0.05, stop), daemon=True)
    spin.start()
    rows, loads = [], []
    try:
        deadline = time.monotonic() + 60
        while partner.pubs["goal"].get_subscription_count() < 1 or \
                partner.pubs["relay"].get_subscription_count() < 1 or \
                partner.pubs["timer"].get_subscription_count() < 1 or \
                node.count_publishers("/ccdmp/follower_goal") < 1 or \
                node.count_publishers("/bench/relay") < 1:
            if time.monotonic() > deadline:
                raise RuntimeError("nodes did not come up: see logs in " + work)
            time.sleep(0.05)
        clients = {n: node.create_client(SetParameters, f"/{n}/set_parameters")
                   for n in ("leader_tracker", "ccdmp", "bench_timer_relay")}
        for c in clients.values():
            c.wait_for_service(timeout_sec=30)
        partner.start()
        time.sleep(3.5)  # the follower's local motion (2 s) ends; goal = leader + offset
        for rate in RATES:
            for name, c in clients.items():
                req = SetParameters.Request(parameters=[ParameterMsg(
                    name="rate_hz", value=Parameter("rate_hz", value=float(rate))
                    .get_parameter_value())])
                res = c.call(req, timeout_sec=10)
                if res is None or not res.results[0].successful:
                    raise RuntimeError(f"could not set {name} rate_hz to {rate}")
            partner.rate = float(rate)
            for target, stream in (("goal", goals), ("relay", relay), ("timer", timer_relay)):
                partner.target = target
                time.sleep(SETTLE_S)
                stream.reset()
                partner.toggles = []
                cpu0 = {n: _cpu_s(p.pid) for n, p in procs.items()}
                load0 = os.getloadavg()[0]
                stream.recording = partner.recording = True
                time.sleep(MEASURE_S)
                stream.recording = partner.recording = False
                cpu = {n: 100 * (_cpu_s(p.pid) - cpu0[n]) / MEASURE_S for n, p in procs.items()}
                loads.append(max(load0, os.getloadavg()[0]))
                toggles = list(partner.toggles)
                if target == "goal":
                    gx = np.asarray(goals.x)
                    rows.append(_row(rate, "tracker + ccdmp", goals, toggles,
                                     float(gx.min()) if gx.size else 0.0,
                                     f"{cpu['leader_tracker']:.0f} + {cpu['ccdmp']:.0f}"))
                elif target == "relay":
                    rows.append(_row(rate, "relay", relay, toggles, X0, f"{cpu['relay']:.0f}"))
                else:
                    rows.append(_row(rate, "timer relay", timer_relay, toggles, X0,
                                     f"{cpu['timer_relay']:.0f}"))
                print(rows[-1], flush=True)
        rows.append(_partner_clock_row(node, clients["ccdmp"], partner, goals, procs, loads))
        print(rows[-1], flush=True)
    finally:
        partner.stop() if partner._thread.is_alive() else None
        stop.set()
        ex.shutdown()
        spin.join(timeout=5)
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        for p in procs.values():
            p.send_signal(2)
        for p in procs.values():
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
    header = ("| rate (Hz) | stream | achieved (Hz) | period p50 (ms) | period p99 (ms) | "
              "jitter p99 (ms) | stamp period p99 (ms) | latency p50 (ms) | latency p99 (ms) | "
              "steps seen | CPU (% core) |\n"
              "|---|---|---|---|---|---|---|---|---|---|---|")
    info = (f"{os.cpu_count()} cores, Python {sys.version.split()[0]}, "
            f"{time.strftime('%Y-%m-%d %H:%M')}; {MEASURE_S:g} s per rate; latency from "
            f"{TOGGLE_HZ:g} Hz partner steps of {STEP_M} m (see benchmarks/bench_ros.py). "
            f"1-min load average during the windows: {min(loads):.2f}-{max(loads):.2f} "
            f"(other work on the machine shows up here).")
    return "\n".join([header, *rows]) + "\n\n" + info + "\n"


def main() -> None:
    """Run the benchmark (or, with ``--relay``, the relay node)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--relay", action="store_true", help="run the relay node (internal)")
    parser.add_argument("--timer-relay", action="store_true", help="run the timer relay node (internal)")
    parser.add_argument("--out", default=os.path.join(HERE, "ros_results.md"))
    args = parser.parse_args()
    if args.relay:
        relay_main()
        return
    if args.timer_relay:
        timer_relay_main()
        return
    table = bench()
    text = "# ROS benchmark: goal stream vs. a trivial relay\n\n" + table
    print("\n" + text)
    with open(args.out, "w") as f:
        f.write(text)
    readme_tables.replace_block("ros", table)


if __name__ == "__main__":
    main()
