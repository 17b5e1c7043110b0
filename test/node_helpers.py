"""Test helpers for the node tests: isolated rclpy contexts, node subprocesses, service calls.

Every helper keeps DDS on localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), on the
test's own ``ROS_DOMAIN_ID`` and logs into a temporary ``ROS_LOG_DIR``.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import threading
import time

import rclpy
from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.srv import GetParameters, SetParameters
from rclpy.context import Context
from rclpy.executors import SingleThreadedExecutor
from rclpy.parameter import Parameter
from std_srvs.srv import Trigger

from ros_env import ros_env  # noqa: F401  (helper-1: localhost-only subprocess environment)

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="ccdmp-test-log-"))

REPO = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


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
    """Start ``python -m ccdmp_ros.nodes.<module> --ros-args -p ...`` as a subprocess.

    stdout and stderr go to a temporary file (read with :func:`process_output`).
    """
    cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args"]
    if params_file:
        cmd += ["--params-file", params_file]
    for k, v in (params or {}).items():
        cmd += ["-p", _param_arg(k, v)]
    log = tempfile.NamedTemporaryFile(prefix=f"{module}-", suffix=".log", delete=False)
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


class RosHarness:
    """An isolated rclpy context on one domain with a probe node spun in a thread.

    Parameters
    ----------
    domain_id : int
        ROS_DOMAIN_ID of this context.

    Attributes
    ----------
    context : rclpy.context.Context
    node : rclpy.node.Node
        Probe node ``test_probe`` for publishers, subscriptions and clients.
    executor : SingleThreadedExecutor
    """

    def __init__(self, domain_id: int, spin: bool = True):
        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.domain_id = domain_id
        self.executor = SingleThreadedExecutor(context=self.context)
        self.node = rclpy.create_node("test_probe", context=self.context)
        self.executor.add_node(self.node)
        self._nodes = [self.node]
        self._clients = {}
        self._stop = threading.Event()
        self._thread = None
        #: An exception that ended the spin thread (a callback raised), or None.
        self.error = None
        if spin:
            self._thread = threading.Thread(target=self._spin, daemon=True)
            self._thread.start()

    def _spin(self):
        try:
            while self.context.ok() and not self._stop.is_set():
                self.executor.spin_once(timeout_sec=0.05)
        except Exception as exc:  # noqa: BLE001 - reported by close() unless shutting down
            if not self._stop.is_set():
                import traceback

                self.error = exc
                traceback.print_exc()

    def add_node(self, node):
        """Spin ``node`` too (it must use this harness's context)."""
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def close(self):
        """Stop spinning, destroy all nodes, shut the context down."""
        self._stop.set()
        self.executor.shutdown()
        if self._thread is not None:
            self._thread.join(timeout=5)
        for n in self._nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            n.destroy_node()
        rclpy.try_shutdown(context=self.context)
        if self.error is not None:
            raise AssertionError(f"a callback raised in the spin thread: {self.error!r}")

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # ---------------------------------------------------------------- helpers
    def wait_for(self, predicate, timeout: float = 10.0, period: float = 0.01) -> bool:
        """Poll ``predicate()`` until it is true or ``timeout`` s passed; return its last value."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.error is not None:
                raise AssertionError(f"a callback raised in the spin thread: {self.error!r}")
            if predicate():
                return True
            time.sleep(period)
        return bool(predicate())

    def wait_for_service(self, name: str, srv_type=Trigger, timeout: float = 15.0):
        """A client of ``name``, after the service is available (AssertionError if it is not).

        Clients are kept and reused: each new client is a new discovery, and a request sent
        just after the service appears can be lost while its endpoints finish matching, so a new
        client also waits a moment after the service appears.
        """
        key = (name, srv_type)
        client = self._clients.get(key)
        if client is None:
            client = self.node.create_client(srv_type, name)
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} did not appear"
            time.sleep(0.2)
            self._clients[key] = client
        else:
            assert client.wait_for_service(timeout_sec=timeout), f"service {name} did not appear"
        return client

    def trigger(self, name: str, timeout: float = 60.0):
        """Call the std_srvs/Trigger service ``name``; return the response."""
        client = self.wait_for_service(name)
        future = client.call_async(Trigger.Request())
        assert self.wait_for(future.done, timeout), f"{name} did not answer in {timeout} s"
        return future.result()

    def _call_idempotent(self, client, request, timeout: float, what: str):
        """Call, sending the request again every 2 s until answered: a service can be seen
        before its request reader has matched this client, and such a request is lost."""
        deadline = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            if self.wait_for(future.done, min(2.0, max(0.0, deadline - time.monotonic()))):
                return future.result()
            client.remove_pending_request(future)
            assert time.monotonic() < deadline, f"{what} did not answer in {timeout} s"

    def set_params(self, node_name: str, values: dict, timeout: float = 15.0):
        """Set parameters of a remote node through its parameter service; return results."""
        client = self.wait_for_service(f"/{node_name}/set_parameters", SetParameters, timeout)
        req = SetParameters.Request()
        req.parameters = [
            ParameterMsg(name=k, value=Parameter(k, value=v).get_parameter_value())
            for k, v in values.items()
        ]
        result = self._call_idempotent(client, req, timeout, "set_parameters")
        return result.results

    def get_params(self, node_name: str, names, timeout: float = 15.0):
        """Get parameter values of a remote node (python values)."""
        client = self.wait_for_service(f"/{node_name}/get_parameters", GetParameters, timeout)
        result = self._call_idempotent(client, GetParameters.Request(names=list(names)), timeout,
                                       "get_parameters")
        return [Parameter.from_parameter_msg(ParameterMsg(name=n, value=v)).value
                for n, v in zip(names, result.values)]


# --------------------------------------------------------------------------- demonstrations
import numpy as np  # noqa: E402

from ccdmp_ros.core import quaternion as quat  # noqa: E402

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
    """A handover demonstration: partner hand moving and turning, robot hand meeting it.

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
