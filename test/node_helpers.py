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
Test helpers for the node tests: the harness (a RosSession), node subprocesses, pose streams, demonstrations.

Every helper keeps DDS on localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), on the
test's own ``ROS_DOMAIN_ID`` and logs into a temporary ``ROS_LOG_DIR``.
"""

from __future__ import annotations

import atexit
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from ccdmp_ros.ros.session import RosSession
from msg_adapters import pose_to_pose_stamped
from ros_env import ros_env, shifted_domain  # noqa: F401  (ros_env: localhost-only subprocess environment)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="ccdmp-test-log-"))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
#: Where the node subprocesses' output goes: one folder per test run, removed when it ends (a
#: failing test has already put the output it needs into its message, see process_output).
LOG_DIR = tempfile.mkdtemp(prefix="ccdmp-test-logs-")
atexit.register(shutil.rmtree, LOG_DIR, ignore_errors=True)


def log_file(prefix: str):
    """Return a new file in :data:`LOG_DIR`, open for writing, for a subprocess's output."""
    return tempfile.NamedTemporaryFile(prefix=f"{prefix}-", suffix=".log", dir=LOG_DIR, delete=False)


def _param_arg(name: str, value) -> str:
    if isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (list, tuple)):
        text = "[" + ",".join(_yaml_scalar(v) for v in value) + "]"
    else:
        text = _yaml_scalar(value)
    return f"{name}:={text}"


def _yaml_scalar(v) -> str:
    if isinstance(v, str):
        return "'" + v.replace("'", "''") + "'" if v == "" or ":" in v or v[0] in "[{" else v
    return repr(v)


def start_node_process(module: str, domain_id: int, params: dict | None = None,
                       params_file: str | None = None, cwd: str | None = None) -> subprocess.Popen:
    """
    Start ``python -m ccdmp_ros.nodes.<module> --ros-args -p ...`` as a subprocess.

    stdout and stderr go to a temporary file (read with :func:`process_output`).
    """
    cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args"]
    if params_file:
        cmd += ["--params-file", params_file]
    for k, v in (params or {}).items():
        cmd += ["-p", _param_arg(k, v)]
    log = log_file(module)
    proc = subprocess.Popen(cmd, env=ros_env(domain_id), stdout=log, stderr=subprocess.STDOUT,
                            cwd=cwd or REPO)
    proc.log_path = log.name  # type: ignore[attr-defined]
    return proc


def process_output(proc) -> str:
    """Everything the node subprocess printed so far."""
    with open(proc.log_path, encoding="utf-8", errors="replace") as f:
        return f.read()


def stop_process(proc, timeout: float = 10.0) -> int:
    """SIGINT the process (as Ctrl-C does) and wait; SIGKILL it if it does not exit."""
    if proc.poll() is None:
        proc.send_signal(2)
        try:
            proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return proc.returncode


class RosHarness(RosSession):
    """
    The tests' :class:`~ccdmp_ros.ros.session.RosSession`.

    Node ``test_probe`` on its own context on ``domain_id``, a single-threaded executor spun in a thread (unless
    ``spin`` is false: the test spins ``h.executor`` itself), failures raised as AssertionError.

    Nodes under test join with ``h.add_node(Node(context=h.context, ...))``; the helpers
    (``wait_for``, ``wait_for_service``, ``trigger``, ``set_params``, ``get_params``, ``poses``,
    ``log``, ``pose_publisher``) are the session's.
    """

    error_type = AssertionError

    def __init__(self, domain_id: int, spin: bool = True):
        domain_id = shifted_domain(domain_id)  # CCDMP_TEST_DOMAIN_BASE moves fixed ids too
        super().__init__("test_probe", domain_id=domain_id, executor="single", spin_thread=spin)


class PoseStreamer:
    """Publishes a (changeable) pose on a topic at a fixed rate from a thread, stamped with the node's clock."""

    def __init__(self, node, topic, pose, rate_hz=100.0, frame="world"):
        self.pub = node.create_publisher(PoseStamped, topic, STREAM_PUB_QOS)
        self.pose = np.asarray(pose, dtype=float)
        self.frame = frame
        self.period = 1.0 / rate_hz
        self.clock = node.get_clock()
        self._stop = threading.Event()
        self._thread = None

    def start(self):
        self._stop.clear()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def stop(self):
        self._stop.set()
        if self._thread:
            self._thread.join()

    def _run(self):
        while not self._stop.is_set():
            t = self.clock.now().nanoseconds * 1e-9
            self.pub.publish(pose_to_pose_stamped(self.pose, t, self.frame))
            time.sleep(self.period)


# --------------------------------------------------------------------------- demonstrations

#: The robot hand's handover pose in the partner hand's frame: 12 cm in front of the hand,
#: 2 cm above, facing it (turned by 180 degrees about z).
HANDOVER_OFFSET = np.array([0.12, 0.0, 0.02, 0.0, 0.0, 1.0, 0.0])


def yaw_quat(a: float) -> np.ndarray:
    """Quaternion (x, y, z, w) of a rotation by ``a`` rad about z."""
    return np.array([0.0, 0.0, np.sin(a / 2), np.cos(a / 2)])


def compose(frame: np.ndarray, local: np.ndarray) -> np.ndarray:
    """Global pose of ``local`` (7,) given in the frame with global pose ``frame`` (7,)."""
    return np.concatenate([frame[:3] + quat.rotate(frame[3:], local[:3]),
                           quat.multiply(frame[3:], local[3:])])


def min_jerk(s):
    """Minimum-jerk profile 10 s^3 - 15 s^4 + 6 s^5 on [0, 1] (clipped)."""
    s = np.clip(s, 0.0, 1.0)
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def partner_motion(t, duration, p0, p1, yaw0, yaw1):
    """Partner hand poses (n, 7) along a minimum-jerk move from (p0, yaw0) to (p1, yaw1)."""
    s = min_jerk(np.asarray(t) / duration)[:, None]
    pos = np.asarray(p0) + s * (np.asarray(p1) - np.asarray(p0))
    yaw = yaw0 + s[:, 0] * (yaw1 - yaw0)
    return np.hstack([pos, np.array([yaw_quat(a) for a in yaw])])


def handover_demo(duration: float = 2.0, rate_hz: float = 100.0):
    """
    Return a handover demonstration: partner hand moving and turning, robot hand meeting it.

    Returns
    -------
    t : ndarray (n,)
    leader : ndarray (n, 7)
        Partner hand from (0.9, 0.4, 1.0), yaw 0 to (0.6, 0.0, 1.1), yaw 30 degrees.
    follower : ndarray (n, 7)
        Robot hand from (0.1, -0.1, 0.9), yaw 0, along a minimum-jerk path to the handover pose
        (the partner hand's end pose composed with :data:`HANDOVER_OFFSET`).

    """
    n = int(round(duration * rate_hz)) + 1
    t = np.arange(n) / rate_hz
    leader = partner_motion(t, duration, (0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30))
    end = compose(leader[-1], HANDOVER_OFFSET)
    end_yaw = 2 * np.arctan2(end[5], end[6])
    s = min_jerk(t / duration)[:, None]
    start = np.array([0.1, -0.1, 0.9])
    pos = start + s * (end[:3] - start)
    yaw = s[:, 0] * end_yaw
    follower = np.hstack([pos, np.array([yaw_quat(a) for a in yaw])])
    return t, leader, follower


def write_handover_bag(path, duration: float = 2.0, rate_hz: float = 100.0):
    """Write :func:`handover_demo` as /partner/pose and /robot/pose into a new bag ``path``."""
    from ccdmp_ros.io.bags import write_pose_bag

    t, leader, follower = handover_demo(duration, rate_hz)
    write_pose_bag(path, {"/partner/pose": (t, leader, "world"),
                          "/robot/pose": (t, follower, "world")})
    return path


def angle_between(q1, q2) -> float:
    """Rotation angle (rad) between two unit quaternions."""
    d = abs(float(np.dot(q1, q2)))
    return 2.0 * np.arccos(min(1.0, d))


BOMB_LEVELS = 9  # 9 ** 9 = 387 million strings from 570 bytes


def bomb_text(target: str = "levels") -> str:
    """Return a billion-laughs model file: ``target`` is an alias that expands to 9 ** 9 strings."""
    lines = ["format: ccdmp_ros/model", "a0: &a0 [x, x, x, x, x, x, x, x, x]"]
    for i in range(1, BOMB_LEVELS):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    lines.append("version: 1" if target != "version" else f"version: *a{BOMB_LEVELS - 1}")
    if target != "version":
        lines.append(f"{target}: *a{BOMB_LEVELS - 1}")
    return "\n".join(lines) + "\n"
