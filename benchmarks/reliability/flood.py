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
Flood: partner poses at 5 kHz for 10 s into ``leader_tracker``, with a ``ccdmp`` node downstream.

The real nodes run as users start them, with ``config/handover.yaml`` (both at 200 Hz, staleness
0.3 s) and a handover model learned at start; the partner (``agents.py partner``) publishes on
the tracker's first partner topic at 200 Hz, then at ``--rate`` (5 kHz) for ``--duration`` (10 s),
then at 200 Hz again; a recorder (``agents.py recorder``) records the tracker's output and the goal
stream. Printed per phase (before, flood, after): the partner's achieved rate, the tracker's output
rate and largest gap, the goal rate and largest gap, the tracker's memory (RSS from /proc) at the
phase's start and end and both nodes' CPU.

Exits 1 if a safety property fails: a node ended, the tracker's output or the goal stream stopped
(a gap over the staleness timeout), a goal stepped over the goal limits or was not finite, or the
tracker's memory grew by more than ``--max-growth-mb`` during the flood. A lower rate is reported,
not failed. Run: ``make reliability`` (or ``.venv/bin/python benchmarks/reliability/flood.py``).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time

from rel_common import (agent_cmd, Checks, fmt, goal_steps, in_window, learn_handover_model, load_record,
                        markdown_table, node_cmd, Proc, ros_env, Sampler, STALE_TIMEOUT_S, stream_figures,
                        wait_for)

BASE_HZ = 200.0
SIDE_S = 4.0  # before and after the flood
WARM_S = 4.0  # the discrete motion (2 s) ends before the measurement starts


def run(args) -> bool:
    """Run the flood, print the tables; True if every safety property held."""
    work = tempfile.mkdtemp(prefix="ccdmp-flood-")
    model = learn_handover_model(work)
    env = ros_env()
    procs = {
        "tracker": Proc("tracker", node_cmd("leader_tracker"), env, work),
        "ccdmp": Proc("ccdmp", node_cmd("ccdmp_node", model_path=model, follower_state_topic="''"), env, work),
        "recorder": Proc("recorder", agent_cmd("recorder", "--out", os.path.join(work, "rec.npz")), env, work),
    }
    schedule = f"{BASE_HZ:g}:{WARM_S + SIDE_S:g},{args.rate:g}:{args.duration:g},{BASE_HZ:g}:{SIDE_S:g}"
    procs["partner"] = Proc("partner", agent_cmd("partner", "--schedule", schedule), env, work)
    sampler = Sampler([procs["tracker"], procs["ccdmp"]])
    try:
        wait_for(lambda: procs["partner"].wait_line("done 2", 0.1) is not None,
                 WARM_S + 2 * SIDE_S + args.duration + 60, "the partner's schedule", procs.values())
        time.sleep(0.5)
        alive = {n: p.alive() for n, p in procs.items()}
    finally:
        sampler.stop()
        for p in procs.values():
            p.stop()
    rec = load_record(os.path.join(work, "rec.npz"))
    return report(args, rec, procs, sampler, alive, work)


def _phases(partner: Proc) -> list:
    """(name, t0, t1, poses sent) of before / flood / after (monotonic ns)."""
    seg = {int(line.split()[1]): int(line.split()[3]) for _t, line in partner.lines if line.startswith("segment")}
    done = {int(line.split()[1]): (int(line.split()[2]), int(line.split()[3]))
            for _t, line in partner.lines if line.startswith("done")}
    side = int(SIDE_S * 1e9)
    return [("before", seg[1] - side, seg[1], None),
            ("flood", seg[1], done[1][1], done[1][0]),
            ("after", seg[2], done[2][1], done[2][0])]


def report(args, rec, procs, sampler, alive, work) -> bool:
    """Print the figures and the checks; True if every safety property held."""
    checks = Checks()
    rows = []
    flood_mem = None
    for name, t0, t1, sent in _phases(procs["partner"]):
        lead = stream_figures(rec["leader_arrival"], rec["leader_stamp"], t0, t1)
        goal = stream_figures(rec["goal_arrival"], rec["goal_stamp"], t0, t1)
        tr, cc = sampler.window("tracker", t0, t1), sampler.window("ccdmp", t0, t1)
        partner_hz = "-" if sent is None else fmt(sent / ((t1 - t0) * 1e-9))
        rows.append([name, partner_hz, fmt(lead["rate"]), fmt(lead["arrival_gap"]), fmt(goal["rate"]),
                     fmt(goal["arrival_gap"]), f"{fmt(tr['rss0'])} -> {fmt(tr['rss1'])}", fmt(tr["cpu"], 0),
                     fmt(cc["cpu"], 0)])
        for what, fig in (("tracker output", lead), ("goal stream", goal)):
            # the stamps: the goals' are the node's publish times, the tracker's its samples' (5 kHz apart)
            checks.add(f"{what} never stopped ({name})", fig["stamp_gap"] < STALE_TIMEOUT_S * 1e3,
                       f"largest gap between stamps {fmt(fig['stamp_gap'])} ms (staleness timeout "
                       f"{STALE_TIMEOUT_S * 1e3:g} ms; at the recorder {fmt(fig['arrival_gap'])} ms)")
        if name == "flood":
            flood_mem = tr
    m = in_window(rec["goal_arrival"], rec["goal_arrival"][0], rec["goal_arrival"][-1] + 1)
    steps = goal_steps(rec["goal_stamp"][m], rec["goal_pose"][m])
    growth = flood_mem["rss1"] - flood_mem["rss0"]
    checks.add("tracker memory bounded during the flood", growth <= args.max_growth_mb,
               f"RSS {fmt(flood_mem['rss0'])} -> {fmt(flood_mem['rss1'])} MB (+{fmt(growth)}; "
               f"at most +{args.max_growth_mb:g})")
    checks.add("goals within the goal limits", steps["over"] == 0,
               f"{steps['over']} of {steps['n']} steps over; largest {steps['linear'] * 1e3:.2f} mm, "
               f"{steps['angular']:.4f} rad")
    checks.add("goals finite", steps["nonfinite"] == 0, f"{steps['nonfinite']} non-finite")
    for n, ok in alive.items():
        checks.add(f"{n} alive to the end", ok, "running" if ok else f"ended (log: {procs[n].log_path})")
    header = ["phase", "partner (Hz)", "tracker output (Hz)", "tracker largest gap (ms)", "goals (Hz)",
              "goals largest gap (ms)", "tracker RSS (MB)", "tracker CPU (%)", "ccdmp CPU (%)"]
    print(f"\n## Flood: partner at {args.rate:g} Hz for {args.duration:g} s into leader_tracker "
          f"(nodes at {BASE_HZ:g} Hz, config/handover.yaml)\n")
    print(markdown_table(header, rows))
    print()
    print(checks.table())
    print(f"\n{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d %H:%M')}; logs: {work}")
    return checks.ok()


def main() -> None:
    """Parse the arguments and run."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--rate", type=float, default=5000.0, help="partner rate during the flood (Hz)")
    parser.add_argument("--duration", type=float, default=10.0, help="length of the flood (s)")
    parser.add_argument("--max-growth-mb", type=float, default=20.0,
                        help="largest tracker RSS growth during the flood that passes (MB)")
    args = parser.parse_args()
    try:
        ok = run(args)
    except RuntimeError as exc:
        print(f"flood: {exc}", file=sys.stderr)
        sys.exit(2)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
