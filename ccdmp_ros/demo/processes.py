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
The node processes of the demo (and of the nodes experiment): environment, start, watch, stop.

Each node runs as ``sys.executable -m ccdmp_ros.nodes.<module> --ros-args -p ...`` with its output
in a log file; stopping sends SIGINT, then SIGTERM, then SIGKILL, with timeouts.
"""
from __future__ import annotations

import contextlib
import os
from pathlib import Path
import signal
import subprocess
import sys
import tempfile

from ccdmp_ros.core.errors import CCDMPError

#: ROS_DOMAIN_ID used when the caller did not set one.
DEFAULT_DOMAIN_ID = 17


def setup_env() -> dict:
    """
    Set the ROS environment in ``os.environ`` (inherited by the children); return it.

    ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, the caller's ``ROS_DOMAIN_ID`` or
    :data:`DEFAULT_DOMAIN_ID`, ``ROS_LOG_DIR`` a temporary folder when unset.
    """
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


def node_command(module: str, params: dict) -> list:
    """Return the command line of node ``ccdmp_ros.nodes.<module>`` with parameters ``params``."""
    cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args"]
    for k, v in params.items():
        cmd += ["-p", _param_arg(k, v)]
    return cmd


class Child:
    """A node subprocess whose output goes to the log file ``log_dir/<name>.log``."""

    def __init__(self, name: str, module: str, params: dict, env: dict, log_dir: Path):
        self._start(name, node_command(module, params), env, log_dir)

    @classmethod
    def command(cls, name: str, cmd: list, env: dict, log_dir: Path) -> Child:
        """Any command ``cmd`` as a child process, watched and stopped like a node."""
        child = cls.__new__(cls)
        child._start(name, cmd, env, log_dir)
        return child

    def _start(self, name, cmd, env, log_dir):
        self.name = name
        self.log_path = Path(log_dir) / f"{name}.log"
        self._log = open(self.log_path, "wb")
        try:
            self.proc = subprocess.Popen(cmd, env=env, stdout=self._log, stderr=subprocess.STDOUT,
                                         stdin=subprocess.DEVNULL)
        except OSError as exc:
            self._log.close()
            raise CCDMPError(f"cannot start {name}: {exc}") from exc

    def last_line(self) -> str:
        try:
            lines = [ln.strip() for ln in self.log_path.read_text(errors="replace").splitlines()
                     if ln.strip()]
        except OSError:
            return ""
        return lines[-1] if lines else ""

    def check_alive(self) -> None:
        """Raise a :class:`CCDMPError` with the reason (status, signal, last log line) if it exited."""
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


def start_nodes(specs, env: dict, log_dir: Path) -> list:
    """
    Return a :class:`Child` per ``(name, module, params)`` of ``specs``.

    If one cannot start, those already started are stopped before the error propagates.
    """
    children = []
    try:
        for name, module, params in specs:
            children.append(Child(name, module, params, env, log_dir))
    except BaseException:  # noqa: B902 - re-raised after the cleanup
        stop_all(children)
        raise
    return children


def check_all(children) -> None:
    """:meth:`Child.check_alive` for each child: the first that exited raises."""
    for c in children:
        c.check_alive()


def stop_all(children) -> dict:
    """Stop every child; ``{name: exit status}``."""
    return {c.name: c.stop() for c in children}


def check_clean_exit(status: dict) -> None:
    """Raise a :class:`CCDMPError` naming the children whose exit status (``stop_all``) was not 0."""
    bad = {k: v for k, v in status.items() if v != 0}
    if bad:
        raise CCDMPError("nodes did not exit cleanly: " + ", ".join(f"{k} status {v}" for k, v in bad.items()))
