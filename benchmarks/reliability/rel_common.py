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
What the reliability scripts share: the processes, their memory and CPU, the stream figures, the checks.

* :class:`Proc`: a node or agent subprocess (optionally behind a prefix such as ``ip netns exec NS
  env ...``), its resident memory and CPU time from ``/proc``, its output lines, a clean stop.
* :func:`node_cmd` / :func:`agent_cmd`: the real node executables (``python -m
  ccdmp_ros.nodes.<node> --ros-args --params-file config/handover.yaml -p ...``) and the agents.
* :func:`stream_figures`, :func:`goal_steps`, :func:`leader_age_at`: figures of a recorded stream.
* :class:`Checks`: the safety properties of a run; a script exits 1 when one fails (never on speed).
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import threading
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(os.path.dirname(HERE))
CONFIG = os.path.join(REPO, "config", "handover.yaml")
AGENTS = os.path.join(HERE, "agents.py")
#: The goal limits of the ccdmp node's defaults (config/handover.yaml leaves them): m/s, rad/s.
MAX_LINEAR_SPEED = 2.0
MAX_ANGULAR_SPEED = 8.0
#: The stated bound (README): a goal step at most the speed limit times this many nominal periods (stated here,
#: not imported: the check must not take its bound from the code it checks).
MAX_TICK_PERIODS = 2.0
#: A stamp gap longer than this is a pause of the goal stream (s).
PAUSE_GAP_S = 0.1
#: Staleness timeout of config/handover.yaml (both nodes).
STALE_TIMEOUT_S = 0.3


def ros_env(discovery: str = "LOCALHOST", log_dir: str | None = None) -> dict:
    """Environment of a node: discovery range, ``ROS_DOMAIN_ID`` (default 100), a temporary log folder."""
    env = dict(os.environ)
    env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = discovery
    env.setdefault("ROS_DOMAIN_ID", "100")
    env["ROS_LOG_DIR"] = log_dir or tempfile.mkdtemp(prefix="ccdmp-reliability-log-")
    env.pop("ROS_LOCALHOST_ONLY", None)
    env.pop("ROS_STATIC_PEERS", None)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def learn_handover_model(folder: str) -> str:
    """Learn a handover model from a synthetic minimum-jerk demonstration (as benchmarks/bench_ros.py)."""
    from ccdmp_ros.io import jobs

    t = np.arange(201) / 100.0
    s = np.clip(t / 2.0, 0, 1)
    s = (10 * s**3 - 15 * s**4 + 6 * s**5)[:, None]
    leader = np.hstack([np.array([0.9, 0.4, 1.0]) + s * np.array([-0.3, -0.4, 0.1]),
                        np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    end = leader[-1, :3] + np.array([0.12, 0.0, 0.02])
    follower = np.hstack([np.array([0.1, -0.1, 0.9]) + s * (end - np.array([0.1, -0.1, 0.9])),
                          np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    path = os.path.join(folder, "handover.yaml")
    jobs.learn_to_file("discrete-discrete", follower=(t, follower), leader=(t, leader), output=path)
    return path


def node_cmd(module: str, **params) -> list:
    """
    ``python -m ccdmp_ros.nodes.<module> --ros-args --params-file config/handover.yaml -p k:=v ...``.

    The ccdmp node runs at the node's default :data:`MAX_LINEAR_SPEED` (the handover config ships a
    human receiver's 4 m/s): the limits these scripts check the goal steps against.
    """
    if module == "ccdmp_node":
        params = {"max_linear_speed": MAX_LINEAR_SPEED, **params}
    cmd = [sys.executable, "-m", f"ccdmp_ros.nodes.{module}", "--ros-args", "--params-file", CONFIG]
    for k, v in params.items():
        cmd += ["-p", f"{k}:={v}"]
    return cmd


def agent_cmd(*args) -> list:
    """``python agents.py ARGS`` (see agents.py)."""
    return [sys.executable, AGENTS, *map(str, args)]


class Proc:
    """
    A subprocess with its output lines collected, its ``/proc`` figures and a clean stop.

    Parameters
    ----------
    name : str
    cmd : list of str
    env : dict
    log_dir : str
        Its output goes to ``log_dir/name.log`` as well.
    prefix : list of str
        Put before ``cmd`` (``ip netns exec NS env VAR=...``: both exec, so the pid stays the node's).

    """

    def __init__(self, name: str, cmd: list, env: dict, log_dir: str, prefix: list = ()):
        self.name = name
        self.lines: list[tuple[int, str]] = []
        self.log_path = os.path.join(log_dir, f"{name}.log")
        self._log = open(self.log_path, "w")
        self.popen = subprocess.Popen([*prefix, *cmd], env=env, stdout=subprocess.PIPE,
                                      stderr=subprocess.STDOUT, text=True, cwd=REPO)
        self.pid = self.popen.pid
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()

    def _read(self) -> None:
        for line in self.popen.stdout:
            self.lines.append((time.monotonic_ns(), line.rstrip("\n")))
            self._log.write(line)
            self._log.flush()

    def alive(self) -> bool:
        """Whether it still runs."""
        return self.popen.poll() is None

    def rss_mb(self) -> float:
        """Resident memory (MB, VmRSS of /proc/PID/status); NaN when it has ended."""
        try:
            with open(f"/proc/{self.pid}/status") as f:
                for line in f:
                    if line.startswith("VmRSS:"):
                        return int(line.split()[1]) / 1024.0
        except OSError:
            pass
        return float("nan")

    def cpu_s(self) -> float:
        """User + system CPU time so far (s); NaN when it has ended."""
        try:
            with open(f"/proc/{self.pid}/stat") as f:
                fields = f.read().rsplit(")", 1)[1].split()
        except OSError:
            return float("nan")
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def wait_line(self, startswith: str, timeout: float) -> tuple[int, str] | None:
        """Return the first output line starting with ``startswith`` (waiting up to ``timeout`` s), or None."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for row in list(self.lines):
                if row[1].startswith(startswith):
                    return row
            if not self.alive():
                return None
            time.sleep(0.05)
        return None

    def last_count(self) -> tuple[int, int]:
        """Return the recorder's last ``count GOALS LEADERS`` line as numbers ((0, 0) before the first)."""
        for _t, line in reversed(list(self.lines)):
            if line.startswith("count "):
                g, ld = line.split()[1:3]
                return int(g), int(ld)
        return 0, 0

    def stop(self, timeout: float = 15.0) -> int | None:
        """SIGINT, then SIGKILL after ``timeout`` s; return the exit status."""
        if self.alive():
            self.popen.send_signal(signal.SIGINT)
            try:
                self.popen.wait(timeout=timeout)
            except subprocess.TimeoutExpired:
                self.popen.kill()
                self.popen.wait()
        self._reader.join(timeout=2)
        self._log.close()
        return self.popen.returncode


class Sampler:
    """Samples the RSS (MB) and CPU time (s) of processes once a second in a thread: ``rows[name]``."""

    def __init__(self, procs, period_s: float = 1.0):
        self.procs = procs
        self.rows = {p.name: [] for p in procs}
        self._period = period_s
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._thread.start()

    def _run(self) -> None:
        while not self._stop.is_set():
            t = time.monotonic_ns()
            for p in self.procs:
                self.rows[p.name].append((t, p.rss_mb(), p.cpu_s()))
            self._stop.wait(self._period)

    def stop(self) -> None:
        """End the sampling."""
        self._stop.set()
        self._thread.join()

    def window(self, name: str, t0: int, t1: int) -> dict:
        """RSS at the window's start and end (MB) and CPU in it (% of a core), between monotonic ns t0, t1."""
        rows = [r for r in self.rows[name] if t0 <= r[0] <= t1]
        if len(rows) < 2:
            return {"rss0": float("nan"), "rss1": float("nan"), "cpu": float("nan")}
        (ta, ra, ca), (tb, rb, cb) = rows[0], rows[-1]
        return {"rss0": ra, "rss1": rb, "cpu": 100.0 * (cb - ca) / ((tb - ta) * 1e-9)}


def in_window(arrival, t0: int, t1: int) -> np.ndarray:
    """Boolean mask of the arrivals in [t0, t1)."""
    return (arrival >= t0) & (arrival < t1)


def stream_figures(arrival, stamp, t0: int, t1: int) -> dict:
    """
    Rate and gaps of one stream in the window [t0, t1) (monotonic ns).

    Returns ``n``, ``rate`` (messages / window length, Hz), ``p50``, ``p99``, ``max`` of the
    inter-arrival periods (ms), ``stamp_gap`` (largest gap between consecutive header stamps, ms) and
    ``arrival_gap`` (largest gap, ms, counting from t0 to the first and from the last to t1).
    """
    m = in_window(arrival, t0, t1)
    a, s = arrival[m], stamp[m]
    out = {"n": int(a.size), "rate": a.size / ((t1 - t0) * 1e-9)}
    edges = np.concatenate([[t0], a, [t1]])
    out["arrival_gap"] = float(np.diff(edges).max() / 1e6)
    if a.size >= 3:
        periods = np.diff(a) / 1e6
        out.update(p50=float(np.percentile(periods, 50)), p99=float(np.percentile(periods, 99)),
                   max=float(periods.max()), stamp_gap=float(np.diff(s).max() / 1e6))
    else:
        out.update(p50=float("nan"), p99=float("nan"), max=float("nan"), stamp_gap=float("nan"))
    return out


def goal_steps(stamp, pose, pause_s: float = STALE_TIMEOUT_S) -> dict:
    """
    Measure the goal's steps between consecutive goals: the largest (m, rad), and those over the limits.

    A step's limit is ``max_speed * dt`` with ``dt`` the time between the two goals' stamps up to
    ``MAX_TICK_PERIODS`` typical ticks (its median stamp period): the limiter's own longest tick (after
    a stall of the control loop the goal catches up over the next ticks, it does not jump).
    After a gap longer than ``pause_s`` (the stream paused: its
    leader went stale) the goal moves on from rest where it stopped, so the first step after it may
    be no longer than two of the stream's typical ticks (its median stamp period) at the speed
    limit: a goal that reappears elsewhere after a pause is a jump. ``over`` counts steps more than
    1 % (and 1 um, 1 urad) over their limit, ``after_pause`` is the largest step (m) after a pause,
    ``nonfinite`` counts goals with a NaN or Inf.
    """
    out = {"n": int(stamp.size), "linear": 0.0, "angular": 0.0, "over": 0, "after_pause": 0.0,
           "nonfinite": int((~np.isfinite(pose)).any(axis=1).sum()) if pose.size else 0}
    if stamp.size < 2:
        return out
    gap = np.diff(stamp) * 1e-9
    paused = gap > pause_s
    period = float(np.median(gap))
    dt = np.where(paused, 2.0 * period, np.minimum(gap, MAX_TICK_PERIODS * period))
    lin = np.linalg.norm(np.diff(pose[:, :3], axis=0), axis=1)
    dots = np.abs(np.sum(pose[1:, 3:] * pose[:-1, 3:], axis=1))
    ang = 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))
    over = (lin > MAX_LINEAR_SPEED * dt * 1.01 + 1e-6) | (ang > MAX_ANGULAR_SPEED * dt * 1.01 + 1e-6)
    out.update(linear=float(lin.max()), angular=float(ang.max()), over=int(over.sum()),
               after_pause=float(lin[paused].max()) if paused.any() else 0.0)
    return out


def leader_age_at(goal_arrival, goal_stamp, leader_arrival, leader_stamp) -> np.ndarray:
    """
    Age (s) of the newest leader sample received before each goal arrived, at the goal's stamp.

    The recorder sits beside the ``ccdmp`` node (same host), so the newest leader pose it has when
    a goal arrives is (to within a tick) the newest the node had when it computed that goal; the
    age is the goal's stamp minus that sample's stamp (the partner's measurement time), on the one
    clock all processes of this machine share. NaN before the first leader sample.
    """
    idx = np.searchsorted(leader_arrival, goal_arrival, side="right") - 1
    age = np.full(goal_arrival.size, np.nan)
    ok = idx >= 0
    if leader_stamp.size:
        newest = np.maximum.accumulate(leader_stamp)
        age[ok] = (goal_stamp[ok] - newest[idx[ok]]) * 1e-9
    return age


class Checks:
    """The safety properties of a run: ``add(name, ok, detail)``; :meth:`report` prints them."""

    def __init__(self):
        self.rows: list[tuple[str, bool, str]] = []

    def add(self, name: str, ok: bool, detail: str) -> None:
        """Record one property."""
        self.rows.append((name, bool(ok), detail))

    def ok(self) -> bool:
        """Whether every property held."""
        return all(r[1] for r in self.rows)

    def table(self) -> str:
        """Return the properties as a markdown table."""
        return markdown_table(["safety property", "held", "measured"],
                              [[n, "yes" if ok else "**NO**", d] for n, ok, d in self.rows])


def markdown_table(header, rows) -> str:
    """Return a markdown table of ``header`` and ``rows`` (lists of cells)."""
    lines = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    lines += ["| " + " | ".join(str(c) for c in row) + " |" for row in rows]
    return "\n".join(lines)


def fmt(v, digits: int = 1) -> str:
    """Format a number with ``digits`` decimals, ``-`` for NaN."""
    return "-" if v is None or (isinstance(v, float) and not np.isfinite(v)) else f"{v:.{digits}f}"


def load_record(path: str) -> dict:
    """Return the recorder's arrays (see agents.py)."""
    with np.load(path) as z:
        return {k: z[k] for k in z.files}


def wait_for(pred, timeout: float, what: str, procs=()) -> None:
    """Wait until ``pred()``; RuntimeError naming ``what`` (and any process that ended) after ``timeout`` s."""
    deadline = time.monotonic() + timeout
    while not pred():
        dead = [p.name for p in procs if not p.alive()]
        if dead or time.monotonic() > deadline:
            raise RuntimeError(f"timed out waiting for {what}" + (f" ({', '.join(dead)} ended)" if dead else ""))
        time.sleep(0.1)


def goal_in_leader_frame(rec: dict) -> np.ndarray:
    """
    Each goal (N, 7) expressed in the frame of the newest leader sample received before it.

    Once the handover motion has ended the follower holds its pose in the leader's frame, so this
    is constant up to the sampling of a moving leader: how it moves between the start and the end
    of a run is the goal stream's drift. Rows before the first leader sample are NaN.
    """
    from ccdmp_ros.core.poses import to_frame

    idx = np.searchsorted(rec["leader_arrival"], rec["goal_arrival"], side="right") - 1
    out = np.full((rec["goal_arrival"].size, 7), np.nan)
    ok = idx >= 0
    out[ok] = to_frame(rec["leader_pose"][idx[ok]], rec["goal_pose"][ok])
    return out


def offset_drift(local, mask_a, mask_b) -> tuple[float, float]:
    """
    How far the goal's median pose in the leader's frame moved between two windows: (m, rad).

    The median position of each window, and the angle between the windows' mean quaternions (the
    local orientation stays in one hemisphere: it is near constant).
    """
    a, b = local[mask_a], local[mask_b]
    dp = float(np.linalg.norm(np.nanmedian(a[:, :3], axis=0) - np.nanmedian(b[:, :3], axis=0)))
    qa, qb = np.nanmean(a[:, 3:], axis=0), np.nanmean(b[:, 3:], axis=0)
    qa, qb = qa / np.linalg.norm(qa), qb / np.linalg.norm(qb)
    return dp, float(2.0 * np.arccos(min(1.0, abs(float(qa @ qb)))))


def trace_goals(goal_stamp, goal_pose, local_ref, origin_s: float) -> tuple[np.ndarray, np.ndarray]:
    """
    Trace each goal back to the partner sample it was computed from: ``(age s, residual m)``.

    Once the handover motion has ended the goal is ``compose(leader, local_ref)``; the leader that a
    goal implies is on the partner's known path (``agents.partner_pose``, a circle of period
    ``CIRCLE_PERIOD_S`` from ``origin_s``), whose angle gives the sample's measurement time modulo the
    period, so the age of the information in the goal (goal stamp - measurement, one clock) needs
    nothing but the goal itself: it is what the ``ccdmp`` node used, whatever other readers got.
    ``residual`` is how far the implied leader is from the path at that time (position, m, plus
    the yaw's error times 0.1 m): small when the goal follows a leader sample, large while the goal
    is in transit (catching up after a pause, the motion's start). Ages are in
    [-0.5, period - 0.5) s.
    """
    import agents
    from ccdmp_ros.core import quaternion as quat

    period = agents.CIRCLE_PERIOD_S
    lq = quat.multiply(goal_pose[:, 3:], quat.conjugate(local_ref[3:]))
    lp = goal_pose[:, :3] - quat.rotate(lq, np.broadcast_to(local_ref[:3], (lq.shape[0], 3)))
    angle = np.arctan2(lp[:, 1] - agents.CENTER[1], lp[:, 0] - agents.CENTER[0])
    t_rel = goal_stamp * 1e-9 - origin_s
    age = np.mod(t_rel - angle / (2 * np.pi) * period + 0.5, period) - 0.5
    expected = np.array([agents.partner_pose(t) for t in t_rel - age])
    pos_err = np.linalg.norm(lp - expected[:, :3], axis=1)
    dots = np.abs(np.sum(lq * expected[:, 3:], axis=1))
    yaw_err = 2.0 * np.arccos(np.clip(dots, 0.0, 1.0))
    return age, pos_err + 0.1 * yaw_err
