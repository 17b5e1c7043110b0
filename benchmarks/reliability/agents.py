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
The two helper processes of the reliability scripts: a partner publisher and a goal-stream recorder.

Both are started by ``flood.py``, ``soak.py`` and ``two_hosts.py`` beside the real nodes, as
processes of their own (so that in the two-host run they can sit on either host):

* ``agents.py partner --topic T --schedule RATE:SECONDS,...`` publishes the partner's pose (a
  slow circle of radius :data:`RADIUS_M` with a yaw oscillation, see :func:`partner_pose`) at each
  rate of the schedule in turn, holding the last one until SIGINT/SIGTERM. It prints
  ``origin T`` (the wall-clock time, s, of its motion's t = 0), ``segment K RATE T_NS`` when a
  segment begins (monotonic ns), ``done K N T_NS`` when it ends
  (N poses sent) and ``sent N`` at the end.
* ``agents.py recorder --out FILE.npz`` records the goal stream, the tracked leader and the
  ``ccdmp`` node's ``~/state`` with their arrival times (monotonic ns, shared by every process of
  the machine, in every network namespace) and writes them to ``FILE.npz`` on SIGINT/SIGTERM.
  It prints ``count GOALS LEADERS`` once a second.

Both read and write serialized messages (:mod:`msg_adapters.cdr`), as the nodes do, so that they
keep up at 5 kHz and 1 kHz.
"""

from __future__ import annotations

import argparse
from array import array
import math
import signal
import sys
import threading
import time

#: The partner's motion: a horizontal circle around CENTER, and a yaw oscillation.
CENTER = (0.6, 0.0, 1.1)
RADIUS_M = 0.1
CIRCLE_PERIOD_S = 4.0
YAW_AMPLITUDE_RAD = 0.4
YAW_PERIOD_S = 6.0


def partner_pose(t: float) -> list:
    """Return the partner's pose ``[x, y, z, qx, qy, qz, qw]`` at time ``t`` (s)."""
    a = 2.0 * math.pi * t / CIRCLE_PERIOD_S
    yaw = YAW_AMPLITUDE_RAD * math.sin(2.0 * math.pi * t / YAW_PERIOD_S)
    return [CENTER[0] + RADIUS_M * math.cos(a), CENTER[1] + RADIUS_M * math.sin(a), CENTER[2],
            0.0, 0.0, math.sin(yaw / 2.0), math.cos(yaw / 2.0)]


def _context():
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    ctx = Context()
    rclpy.init(args=[], context=ctx, signal_handler_options=SignalHandlerOptions.NO)
    return ctx


def _stop_event() -> threading.Event:
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop


def _schedule(text: str) -> list:
    """``"200:3,5000:10"`` -> ``[(200.0, 3.0), (5000.0, 10.0)]``."""
    out = []
    for part in text.split(","):
        rate, _, seconds = part.partition(":")
        out.append((float(rate), float(seconds or "inf")))
    return out


def run_partner(args) -> None:
    """Publish the partner pose by the schedule (see the module docstring)."""
    from geometry_msgs.msg import PoseStamped
    import rclpy

    from ccdmp_ros.ros.qos import STREAM_PUB_QOS
    from msg_adapters import PoseStampedEncoder

    stop = _stop_event()
    ctx = _context()
    node = rclpy.create_node("reliability_partner", context=ctx)
    pub = node.create_publisher(PoseStamped, args.topic, STREAM_PUB_QOS)
    enc = PoseStampedEncoder(args.frame)
    deadline = time.monotonic() + 30.0
    while pub.get_subscription_count() < 1 and not stop.is_set() and time.monotonic() < deadline:
        time.sleep(0.02)
    sent = 0
    t_origin = time.time()
    print(f"origin {t_origin!r}", flush=True)  # partner_pose(stamp - origin): what goals can be traced back to
    for k, (rate, seconds) in enumerate(_schedule(args.schedule)):
        start = time.monotonic()
        print(f"segment {k} {rate:g} {time.monotonic_ns()}", flush=True)
        n = _publish_for(pub, enc, rate, seconds, start, t_origin, stop)
        print(f"done {k} {n} {time.monotonic_ns()}", flush=True)
        sent += n
        if stop.is_set():
            break
    stop.wait()
    print(f"sent {sent}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def _publish_for(pub, enc, rate, seconds, start, t_origin, stop) -> int:
    """Publish at ``rate`` Hz for ``seconds`` (or until ``stop``); return how many were sent."""
    period = 1.0 / rate
    t_next = start
    end = start + seconds
    n = 0
    while not stop.is_set():
        now = time.monotonic()
        if now >= end:
            break
        wall_ns = time.time_ns()
        pub.publish(enc.encode_ns(partner_pose(wall_ns * 1e-9 - t_origin), wall_ns))
        n += 1
        t_next += period
        delay = t_next - time.monotonic()
        if delay > 0:
            time.sleep(delay)
        elif delay < -0.05:  # far behind: do not burst to catch up
            t_next = time.monotonic()
    return n


class _Log:
    """Arrival (monotonic ns), stamp (ns) and pose of every message on one PoseStamped topic."""

    def __init__(self, node, topic, qos):
        from geometry_msgs.msg import PoseStamped
        import numpy as np

        from msg_adapters import decode_pose_stamped

        self._decode = decode_pose_stamped
        self._scratch = np.zeros(7)
        self.arrival = array("q")
        self.stamp = array("q")
        self.pose = array("d")
        node.create_subscription(PoseStamped, topic, self._cb, qos, raw=True)

    def _cb(self, raw) -> None:
        t = time.monotonic_ns()
        stamp_ns, _frame = self._decode(raw, self._scratch)
        self.arrival.append(t)
        self.stamp.append(stamp_ns)
        self.pose.extend(self._scratch)

    def arrays(self, name: str) -> dict:
        import numpy as np

        return {f"{name}_arrival": np.frombuffer(self.arrival, dtype=np.int64),
                f"{name}_stamp": np.frombuffer(self.stamp, dtype=np.int64),
                f"{name}_pose": np.frombuffer(self.pose, dtype=float).reshape(-1, 7)}


def run_recorder(args) -> None:
    """Record goals, leader and state until SIGINT/SIGTERM, then write ``args.out``."""
    import numpy as np
    import rclpy
    from std_msgs.msg import String

    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    from ccdmp_ros.ros.executor import make_executor
    from ccdmp_ros.ros.qos import LATCHED_QOS

    stop = _stop_event()
    ctx = _context()
    node = rclpy.create_node("reliability_recorder", context=ctx)
    # best effort as the nodes' readers, with a deep history: a stall of this process on a loaded
    # machine delays what it records (the arrival times) instead of losing goals (their stamps stay)
    qos = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1000, reliability=ReliabilityPolicy.BEST_EFFORT,
                     durability=DurabilityPolicy.VOLATILE)
    goals = _Log(node, args.goal_topic, qos)
    leader = _Log(node, args.leader_topic, qos)
    states = []
    node.create_subscription(String, args.state_topic, lambda m: states.append((time.monotonic_ns(), m.data)),
                             LATCHED_QOS)
    ex = make_executor("events", context=ctx)
    ex.add_node(node)
    next_print = time.monotonic()
    while not stop.is_set():
        ex.spin_once(timeout_sec=0.05)
        if time.monotonic() >= next_print:
            print(f"count {len(goals.arrival)} {len(leader.arrival)}", flush=True)
            next_print += 1.0
    ex.shutdown()
    data = {**goals.arrays("goal"), **leader.arrays("leader"),
            "state_arrival": np.array([s[0] for s in states], dtype=np.int64),
            "state_text": np.array([s[1] for s in states], dtype=str)}
    np.savez(args.out, **data)
    print(f"wrote {args.out}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown(context=ctx)


def main() -> None:
    """Run one agent (see the module docstring)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    sub = parser.add_subparsers(dest="agent", required=True)
    p = sub.add_parser("partner")
    p.add_argument("--topic", default="/mocap/partner_hand/pose")
    p.add_argument("--frame", default="world")
    p.add_argument("--schedule", default="200", help="RATE:SECONDS,...; the last rate is held")
    r = sub.add_parser("recorder")
    r.add_argument("--out", required=True)
    r.add_argument("--goal-topic", default="/ccdmp/follower_goal")
    r.add_argument("--leader-topic", default="/ccdmp/leader_pose")
    r.add_argument("--state-topic", default="/ccdmp/state")
    args = parser.parse_args()
    (run_partner if args.agent == "partner" else run_recorder)(args)


if __name__ == "__main__":
    sys.exit(main())
