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
Two hosts on one machine: two network namespaces joined by a veth pair, always removed afterwards.

:class:`TwoHosts` (a context manager) makes the namespaces ``ccdmp-a-TAG`` and ``ccdmp-b-TAG``,
a veth pair between them (``10.77.0.1/24`` on host A, ``.2`` on host B) and brings loopback and
the veth up in each. Processes are started in a namespace with :meth:`TwoHosts.prefix`
(``ip netns exec NS``); only their environment gets ``ROS_AUTOMATIC_DISCOVERY_RANGE=SUBNET``
(:func:`subnet_env`), never this machine's own namespace. Fast DDS discovers over the veth by
multicast (veth interfaces have MULTICAST on; no route for 224.0.0.0/4 is needed, Fast DDS sends
on each interface).

Faults: :meth:`~TwoHosts.cut` / :meth:`~TwoHosts.restore` (``ip link set VETH down`` / ``up``),
:meth:`~TwoHosts.congest` / :meth:`~TwoHosts.uncongest` (a ``tbf`` qdisc on host A's end: the
kernel here has no netem, no classifiers and no iptables).

The namespaces are removed on leaving the ``with`` block, on an exception, on SIGINT and on
SIGTERM (turned into an exception while the block runs), and at interpreter exit as a last resort:
the processes left in them are killed first (those this script started there), then the
namespaces deleted, which deletes the veth pair with them.
"""

from __future__ import annotations

import atexit
import json
import os
import shutil
import signal
import subprocess
import time

ADDRESS = {"a": "10.77.0.1", "b": "10.77.0.2"}
PREFIX_LEN = 24


def unavailable() -> str | None:
    """Why two hosts cannot be made here (not root, no ``ip``, no netns support), or None."""
    if os.geteuid() != 0:
        return "making network namespaces needs root"
    if shutil.which("ip") is None:
        return "no `ip` command (iproute2)"
    r = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True)
    if r.returncode != 0:
        return f"`ip netns` does not work here: {r.stderr.strip().splitlines()[-1:]}"
    return None


def subnet_env(env: dict) -> dict:
    """``env`` with DDS discovery on the subnet (for processes inside the namespaces only)."""
    out = dict(env)
    out["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "SUBNET"
    out.pop("ROS_LOCALHOST_ONLY", None)
    out.pop("ROS_STATIC_PEERS", None)
    return out


def _ip(*args, check: bool = True) -> subprocess.CompletedProcess:
    r = subprocess.run(["ip", *args], capture_output=True, text=True)
    if check and r.returncode != 0:
        raise RuntimeError(f"ip {' '.join(args)}: {r.stderr.strip()}")
    return r


def namespaces() -> list[str]:
    """Return the network namespaces of this machine (``ip netns list``)."""
    return [line.split()[0] for line in _ip("netns", "list", check=False).stdout.splitlines() if line.strip()]


class Interrupted(RuntimeError):
    """SIGTERM while two hosts exist: leave the block through the clean-up."""


class TwoHosts:
    """
    Hosts ``a`` and ``b`` (see the module docstring).

    Parameters
    ----------
    tag : str, optional
        Suffix of the names (default: this process's id), so that runs side by side do not collide.

    Attributes
    ----------
    ns : dict
        ``{"a": name, "b": name}`` of the namespaces.
    veth : dict
        ``{"a": name, "b": name}`` of the veth ends.

    """

    def __init__(self, tag: str | None = None):
        tag = tag or str(os.getpid())
        self.ns = {h: f"ccdmp-{h}-{tag}" for h in "ab"}
        self.veth = {h: f"cv{h}{tag}"[:15] for h in "ab"}
        self._old_term = None
        self._made = False

    # ------------------------------------------------------------------ set-up and clean-up
    def __enter__(self) -> TwoHosts:
        atexit.register(self.remove)
        self._old_term = signal.signal(signal.SIGTERM, self._on_term)
        try:
            self._make()
        except BaseException:  # noqa: B902 - whatever stops the set-up, nothing is left behind
            self.remove()
            raise
        return self

    def __exit__(self, *exc) -> None:
        self.remove()
        if self._old_term is not None:
            signal.signal(signal.SIGTERM, self._old_term)

    def _on_term(self, *_args) -> None:
        raise Interrupted("terminated (SIGTERM)")

    def _make(self) -> None:
        self._made = True
        for h in "ab":
            _ip("netns", "add", self.ns[h])
        _ip("link", "add", self.veth["a"], "type", "veth", "peer", "name", self.veth["b"])
        for h in "ab":
            _ip("link", "set", self.veth[h], "netns", self.ns[h])
            _ip("-n", self.ns[h], "addr", "add", f"{ADDRESS[h]}/{PREFIX_LEN}", "dev", self.veth[h])
            _ip("-n", self.ns[h], "link", "set", "lo", "up")
            _ip("-n", self.ns[h], "link", "set", self.veth[h], "multicast", "on", "up")

    def remove(self) -> None:
        """Kill what runs in the namespaces and delete them (idempotent)."""
        if not self._made:
            return
        for h in "ab":
            for pid in _ip("netns", "pids", self.ns[h], check=False).stdout.split():
                try:
                    os.kill(int(pid), signal.SIGKILL)
                except (OSError, ValueError):
                    pass
        deadline = time.monotonic() + 5.0
        while time.monotonic() < deadline and any(_ip("netns", "pids", self.ns[h], check=False).stdout.split()
                                                  for h in "ab"):
            time.sleep(0.05)
        for h in "ab":
            _ip("netns", "del", self.ns[h], check=False)
        self._made = False

    # ------------------------------------------------------------------ use
    def prefix(self, host: str) -> list:
        """Command prefix that runs a command on ``host`` (``a`` or ``b``)."""
        return ["ip", "netns", "exec", self.ns[host]]

    def cut(self) -> None:
        """Take the link down (host A's end; both ends lose carrier)."""
        _ip("-n", self.ns["a"], "link", "set", self.veth["a"], "down")

    def restore(self) -> None:
        """Bring the link up again."""
        _ip("-n", self.ns["a"], "link", "set", self.veth["a"], "up")

    def congest(self, rate: str, burst: str, latency: str) -> None:
        """Put a ``tbf`` qdisc on host A's end (A -> B traffic): ``tc qdisc add ... root tbf rate ...``."""
        r = subprocess.run(["tc", "-n", self.ns["a"], "qdisc", "add", "dev", self.veth["a"], "root", "tbf",
                            "rate", rate, "burst", burst, "latency", latency], capture_output=True, text=True)
        if r.returncode != 0:
            raise RuntimeError(f"tc qdisc add tbf: {r.stderr.strip()}")

    def uncongest(self) -> None:
        """Remove the qdisc (what it still holds is dropped)."""
        subprocess.run(["tc", "-n", self.ns["a"], "qdisc", "del", "dev", self.veth["a"], "root"],
                       capture_output=True, text=True)

    def tx_bytes(self, host: str = "a") -> int:
        """Bytes sent so far on ``host``'s veth end."""
        r = _ip("-n", self.ns[host], "-s", "-j", "link", "show", "dev", self.veth[host])
        return int(json.loads(r.stdout)[0]["stats64"]["tx"]["bytes"])
