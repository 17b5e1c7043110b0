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
Two hosts: the tracker on host A, the ``ccdmp`` node on host B, the link between them cut for 1 s.

Runs ``benchmarks/reliability/two_hosts.py`` (two network namespaces joined by a veth pair, DDS
discovery SUBNET inside them only) with a short schedule: steady, the link down for 1 s, steady.
The goal stream on B must pause (the leader goes stale there), resume by itself once the link is
back, never step over the goal limits, never present a goal computed from a leader older than
the staleness timeout, and the namespaces must be gone afterwards, also when the run is
terminated half-way. Needs root and ``ip netns``; skipped elsewhere.
"""

import json
import os
import shutil
import signal
import subprocess
import sys
import time

import pytest

from helpers.domains import ros_env

ROOT = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
SCRIPT = os.path.join(ROOT, "benchmarks", "reliability", "two_hosts.py")
#: The ccdmp node's default goal limits and config/handover.yaml's staleness timeout.
MAX_LINEAR_SPEED, MAX_ANGULAR_SPEED, STALE_S = 2.0, 8.0, 0.3
#: Fast DDS's default period of participant announcements (s): the longest a lost peer waits to be heard again.
DDS_ANNOUNCEMENT_PERIOD_S = 3.0


def _why_not() -> str | None:
    if os.geteuid() != 0:
        return "needs root (ip netns)"
    if shutil.which("ip") is None or subprocess.run(["ip", "netns", "list"], capture_output=True).returncode != 0:
        return "no working `ip netns` here"
    return None


pytestmark = [pytest.mark.dds, pytest.mark.slow,
              pytest.mark.skipif(_why_not() is not None, reason=_why_not() or "")]


def _ours(pid: int) -> list:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True).stdout
    return [line.split()[0] for line in out.splitlines() if line.strip().split()[0].endswith(f"-{pid}")]


def test_link_cut_pauses_and_recovers_within_the_limits(tmp_path, ros_domain):
    out = tmp_path / "figures.json"
    p = subprocess.Popen([sys.executable, SCRIPT, "--phases", "steady:1.5,cut:1,steady:2.5", "--json", str(out)],
                         env=ros_env(ros_domain), stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    text, _ = p.communicate(timeout=90)
    assert p.returncode in (0, 1), text[-3000:]  # 2: the run could not be made
    assert not _ours(p.pid), "namespaces left behind"
    fig = json.loads(out.read_text())
    steady, cut, after = fig["phases"]
    assert cut["leader"]["arrival_gap"] > 900, "the cut did not cut the leader stream"
    # on B the node paused: no goals for most of the cut, and it said so
    assert cut["goal"]["arrival_gap"] > 500, cut["goal"]
    assert any(s.startswith("paused") for s in cut["states"] + after["states"]), cut["states"]
    # and resumed by itself, following the leader again within a second of the link's return
    r = cut["recovery"]
    # Two parts. The network's: a fresh leader pose at B after the link's return, which is DDS's resumption
    # (measured 0.1-1.03 s; Fast DDS's default participant announcement period, 3 s, bounds a
    # rediscovery, and these runs stay within it). The package's: from that pose to goals following it.
    assert r["fresh_s"] < DDS_ANNOUNCEMENT_PERIOD_S, r
    assert r["following_s"] < 0.5, r
    assert after["goal"]["rate"] > 0.8 * 200 * (1 - (r["fresh_s"] + r["following_s"]) / 2.5), after["goal"]
    assert after["states"][-1] == "reached"  # stepping again, at the local goal it reached before the cut
    for ph in fig["phases"]:
        s = ph["steps"]
        assert s["over"] == 0 and s["nonfinite"] == 0, (ph["kind"], s)
        assert s["linear"] <= MAX_LINEAR_SPEED * 0.1 and s["angular"] <= MAX_ANGULAR_SPEED * 0.1, s
        # after the pause the goal moves on from where it stopped, from rest: no jump to the moved leader
        assert s["after_pause"] <= MAX_LINEAR_SPEED * 2 / 200 * 1.01, s
        # the goals computed from the last leader sample before the cut stop within the timeout
        assert ph["stale_goals"] == 0 and ph["max_age_ms"] < (STALE_S + 0.05) * 1e3, (ph["kind"], ph["max_age_ms"])
    assert p.returncode == 0, text[-3000:]


@pytest.mark.shares_cores  # the clean-up after SIGTERM, no timing
def test_namespaces_removed_when_terminated(tmp_path, ros_domain):
    p = subprocess.Popen([sys.executable, SCRIPT, "--phases", "steady:30"], env=ros_env(ros_domain),
                         stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    deadline = time.monotonic() + 30
    while len(_ours(p.pid)) < 2 and time.monotonic() < deadline and p.poll() is None:
        time.sleep(0.1)
    assert len(_ours(p.pid)) == 2, "the namespaces were never made"
    time.sleep(1.0)  # the nodes are starting in them
    p.send_signal(signal.SIGTERM)
    text, _ = p.communicate(timeout=30)
    assert p.returncode != 0
    assert not _ours(p.pid), "namespaces left behind after SIGTERM: " + text[-2000:]
