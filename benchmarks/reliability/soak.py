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
Soak: ``leader_tracker`` + ``ccdmp`` at 1 kHz for ``--duration`` seconds (default 600), start against end.

The real nodes with ``config/handover.yaml`` and ``rate_hz`` 1000 (both), a handover model learned
at start, a partner moving on a circle at 1 kHz and a recorder of the tracker's output and the
goal stream (``agents.py``). The first and the last window (a minute, or a quarter of a shorter
run) are compared: goal rate, period p50/p99/max at the recorder, the stamps' period p99/max (the
node's own timing), the age of the leader sample behind each goal (partner measurement -> goal
stamp, one clock), the resident memory (RSS, /proc) and CPU of both nodes, and the goal's pose in
the leader's frame (constant once the handover motion has ended: its change is the stream's drift).

Exits 1 if a safety property fails: a node ended, the goal stream stopped (a gap over the
staleness timeout), a goal stepped over the goal limits or was not finite, a node's memory grew by
more than ``--max-growth-mb`` from the first window to the last, the goal drifted in the leader's
frame by more than ``--max-drift-mm``, or the leader's age behind the goals grew by more than
``--max-age-growth-ms`` (a queue building up). Rates and jitter are reported, not failed. Run:
``make reliability`` (``--duration 60`` in ``make reliability-quick``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

import numpy as np
from rel_common import (agent_cmd, Checks, fmt, goal_in_leader_frame, goal_steps, in_window, leader_age_at,
                        learn_handover_model, load_record, markdown_table, node_cmd, offset_drift, Proc, ros_env,
                        Sampler, STALE_TIMEOUT_S, stream_figures, wait_for)

RATE_HZ = 1000.0
WARM_S = 5.0  # the discrete motion (2 s) ends before the first window


def run(args) -> bool:
    """Run the soak, print the tables; True if every safety property held."""
    work = tempfile.mkdtemp(prefix="ccdmp-soak-")
    model = learn_handover_model(work)
    env = ros_env()
    rate = f"{RATE_HZ:.1f}"
    procs = {
        "tracker": Proc("tracker", node_cmd("leader_tracker", rate_hz=rate), env, work),
        "ccdmp": Proc("ccdmp", node_cmd("ccdmp_node", model_path=model, follower_state_topic="''", rate_hz=rate),
                      env, work),
        "recorder": Proc("recorder", agent_cmd("recorder", "--out", os.path.join(work, "rec.npz")), env, work),
    }
    procs["partner"] = Proc("partner", agent_cmd("partner", "--schedule", f"{RATE_HZ:g}"), env, work)
    sampler = Sampler([procs["tracker"], procs["ccdmp"]])
    try:
        wait_for(lambda: procs["recorder"].last_count()[0] > 0, 60, "the first goals", procs.values())
        start = time.monotonic_ns() + int(WARM_S * 1e9)
        end = start + int(args.duration * 1e9)
        next_note = time.monotonic() + 60
        while time.monotonic_ns() < end and all(p.alive() for p in procs.values()):
            time.sleep(0.5)
            if time.monotonic() >= next_note:
                print(f"soak: {(time.monotonic_ns() - start) * 1e-9:.0f} of {args.duration:g} s, "
                      f"{procs['recorder'].last_count()[0]} goals", flush=True)
                next_note += 60
        time.sleep(0.5)
        alive = {n: p.alive() for n, p in procs.items()}
    finally:
        sampler.stop()
        for p in procs.values():
            p.stop()
    rec = load_record(os.path.join(work, "rec.npz"))
    return report(args, rec, procs, sampler, alive, (start, end), work)


def _window_row(name, rec, sampler, age, t0, t1) -> tuple[list, dict]:
    goal = stream_figures(rec["goal_arrival"], rec["goal_stamp"], t0, t1)
    m = in_window(rec["goal_arrival"], t0, t1)
    stamps = np.diff(rec["goal_stamp"][m]) / 1e6
    a = age[m] * 1e3
    tr, cc = sampler.window("tracker", t0, t1), sampler.window("ccdmp", t0, t1)
    fig = {"goal": goal, "age50": float(np.nanpercentile(a, 50)), "tracker": tr, "ccdmp": cc, "mask": m}
    row = [name, fmt(goal["rate"]), fmt(goal["p50"], 3), fmt(goal["p99"], 3), fmt(goal["max"], 2),
           fmt(np.percentile(stamps, 99), 3), fmt(stamps.max(), 2), fmt(fig["age50"], 2),
           fmt(np.nanpercentile(a, 99), 2), f"{fmt(tr['rss0'])} -> {fmt(tr['rss1'])}",
           f"{fmt(cc['rss0'])} -> {fmt(cc['rss1'])}", f"{fmt(tr['cpu'], 0)} + {fmt(cc['cpu'], 0)}"]
    return row, fig


def report(args, rec, procs, sampler, alive, span, work) -> bool:
    """Print the figures and the checks; True if every safety property held."""
    start, end = span
    win = int(min(60.0, args.duration / 4.0) * 1e9)
    age = leader_age_at(rec["goal_arrival"], rec["goal_stamp"], rec["leader_arrival"], rec["leader_stamp"])
    rows, figs = [], []
    for name, t0, t1 in (("first", start, start + win), ("last", end - win, end)):
        row, fig = _window_row(f"{name} {win * 1e-9:g} s", rec, sampler, age, t0, t1)
        rows.append(row)
        figs.append(fig)
    checks = Checks()
    whole = stream_figures(rec["goal_arrival"], rec["goal_stamp"], start, end)
    # the node's stamps (its publish times): the recorder's own stalls on a loaded machine do not count
    checks.add("goal stream never stopped", whole["stamp_gap"] < STALE_TIMEOUT_S * 1e3,
               f"largest gap between goal stamps {fmt(whole['stamp_gap'])} ms over {args.duration:g} s "
               f"(staleness timeout {STALE_TIMEOUT_S * 1e3:g} ms; at the recorder {fmt(whole['arrival_gap'])} ms)")
    m = in_window(rec["goal_arrival"], start, end)
    steps = goal_steps(rec["goal_stamp"][m], rec["goal_pose"][m])
    checks.add("goals within the goal limits", steps["over"] == 0,
               f"{steps['over']} of {steps['n']} steps over; largest {steps['linear'] * 1e3:.3f} mm, "
               f"{steps['angular']:.5f} rad")
    checks.add("goals finite", steps["nonfinite"] == 0, f"{steps['nonfinite']} non-finite")
    for node in ("tracker", "ccdmp"):
        a, b = figs[0][node], figs[1][node]
        growth = b["rss1"] - a["rss0"]
        checks.add(f"{node} memory does not grow", growth <= args.max_growth_mb,
                   f"RSS {fmt(a['rss0'])} -> {fmt(b['rss1'])} MB ({growth:+.1f}; at most +{args.max_growth_mb:g})")
    dp, dq = offset_drift(goal_in_leader_frame(rec), figs[0]["mask"], figs[1]["mask"])
    checks.add("goal does not drift in the leader's frame", dp * 1e3 <= args.max_drift_mm,
               f"{dp * 1e3:.3f} mm, {dq:.5f} rad first -> last window (at most {args.max_drift_mm:g} mm)")
    dage = figs[1]["age50"] - figs[0]["age50"]
    checks.add("leader age behind the goals does not grow", dage <= args.max_age_growth_ms,
               f"p50 {figs[0]['age50']:.2f} -> {figs[1]['age50']:.2f} ms ({dage:+.2f}; at most "
               f"+{args.max_age_growth_ms:g})")
    for n, ok in alive.items():
        checks.add(f"{n} alive to the end", ok, "running" if ok else f"ended (log: {procs[n].log_path})")
    header = ["window", "goals (Hz)", "period p50 (ms)", "period p99 (ms)", "period max (ms)",
              "stamp period p99 (ms)", "stamp period max (ms)", "leader age p50 (ms)", "leader age p99 (ms)",
              "tracker RSS (MB)", "ccdmp RSS (MB)", "CPU tracker + ccdmp (%)"]
    print(f"\n## Soak: leader_tracker + ccdmp at {RATE_HZ:g} Hz for {args.duration:g} s (config/handover.yaml)\n")
    print(markdown_table(header, rows))
    print()
    print(checks.table())
    print(f"\n{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d %H:%M')}; "
          f"{whole['n']} goals in {args.duration:g} s ({fmt(whole['rate'])} Hz); logs: {work}")
    return checks.ok()


def main() -> None:
    """Parse the arguments and run."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--duration", type=float, default=600.0, help="length of the soak (s)")
    parser.add_argument("--max-growth-mb", type=float, default=10.0,
                        help="largest RSS growth of a node, first window to last, that passes (MB)")
    parser.add_argument("--max-drift-mm", type=float, default=1.0,
                        help="largest drift of the goal in the leader's frame that passes (mm)")
    parser.add_argument("--max-age-growth-ms", type=float, default=5.0,
                        help="largest growth of the leader's median age behind the goals that passes (ms)")
    args = parser.parse_args()
    if not args.duration >= 8.0:
        print("soak: --duration must be at least 8 s", file=sys.stderr)
        sys.exit(2)
    try:
        ok = run(args)
    except RuntimeError as exc:
        print(f"soak: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
