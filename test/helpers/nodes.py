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
Node processes and the tests' side of DDS: the harness (a RosSession), node subprocesses, pose streams.

Every helper keeps DDS on localhost (``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``), on the domain the
test was given (:mod:`helpers.domains`), and logs into a temporary ``ROS_LOG_DIR``.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import subprocess
import sys
import tempfile
import threading
import time

from geometry_msgs.msg import PoseStamped
import numpy as np
from rcl_interfaces.msg import SetParametersResult
from std_srvs.srv import Trigger

from ccdmp_ros.ros.qos import STREAM_PUB_QOS
from ccdmp_ros.ros.session import RosSession
from helpers.domains import check_held, ros_env
from msg_adapters import pose_to_pose_stamped

os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
os.environ.setdefault("ROS_LOG_DIR", tempfile.mkdtemp(prefix="ccdmp-test-log-"))

REPO = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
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
        check_held(domain_id)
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


class ParamTarget:
    """A node ``/param_target`` with validated parameters and a Trigger service ``report``, spun in a thread."""

    def __init__(self):
        self.session = RosSession("param_target")
        node = self.session.node
        node.declare_parameter("gain", 1.0)
        node.declare_parameter("label", "none")
        node.declare_parameter("enabled", False)
        node.declare_parameter("topics", ["/x"])
        node.declare_parameter("weights", [1.0, 2.0])
        node.declare_parameter("count", 3)

        def validate(params):
            for p in params:
                if p.name == "gain" and p.value < 0:
                    return SetParametersResult(successful=False, reason="gain must be >= 0, got %g" % p.value)
            return SetParametersResult(successful=True)

        node.add_on_set_parameters_callback(validate)

        def report(request, response):
            gain = node.get_parameter("gain").value
            response.success = gain < 10
            response.message = json.dumps({
                "gain": gain,
                "label": node.get_parameter("label").value,
                "enabled": node.get_parameter("enabled").value,
                "topics": list(node.get_parameter("topics").value),
                "weights": list(node.get_parameter("weights").value),
                "count": node.get_parameter("count").value,
            })
            return response

        node.create_service(Trigger, "/param_target/report", report)
        self.session.start_thread(step=0.01)

    def close(self):
        self.session.close()
