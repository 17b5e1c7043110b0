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
Two hosts: the partner and ``leader_tracker`` on host A, the ``ccdmp`` node on host B; cut and congest the link.

Needs root (``ip netns``). Host A and host B are two network namespaces joined by a veth pair
(:mod:`netns`, removed afterwards whatever happens); DDS discovery is ``SUBNET`` inside them only.
On A: the partner (``agents.py partner``, 200 Hz, a slow circle) and ``leader_tracker``; on B: the
``ccdmp`` node and a recorder of the goal stream, of the tracked leader as it arrives on B and of
``/ccdmp/state``. Both nodes run with ``config/handover.yaml`` (200 Hz, staleness 0.3 s, the
default goal limits 2 m/s and 8 rad/s) and a handover model learned at start.

Phases (``--phases``, default ``steady:5,cut:3,steady:5,congest:5,steady:5,congest-deep:5,steady:5``):
``steady``; ``cut`` (``ip link set VETH down``, up at the phase's end); ``congest`` (a ``tbf`` qdisc
on A's end, ``--congest``: a third of the rate the leader stream needs, a queue of under 0.1 s:
most samples are lost, the others arrive nearly in time) and ``congest-deep`` (``--congest-deep``: a
twelfth, a queue of 1.5 s: samples arrive late rather than not at all), removed at the phase's end.

Figures per phase: goal rate, largest gap between goals (arrival and stamps), leader rate on B
(at the recorder), largest goal step (m, rad) and steps over the limits, the oldest leader sample
behind a goal and the goals computed from a sample older than the staleness timeout (stale goals
presented as fresh), the ``~/state`` texts seen, and after each fault the time to recover: link
restored -> first fresh leader pose on B -> first goal -> goals following a fresh sample again.
Which sample a goal was computed from is read from the goal itself (``rel_common.trace_goals``:
the partner's path is known, so the leader a goal implies gives its measurement time; one clock for
all namespaces): it is what the node used, whatever the recorder's own reader got (under
congestion the two readers on B do not get the same samples). Goals that imply no point of the
path, and those catching up after a pause (until one follows a fresh sample, 0.5 s at most: the
goal moves on from where it stopped, so at first it still implies the old sample), are counted as
in transit, not as stale.

Exits 1 if a safety property fails: a goal over the limits or not finite, a stale goal presented
as fresh, no recovery within ``--max-recovery-s``, a process that ended, or namespaces left
behind; exits 2 if the run could not be made (or a cut did not cut). ``--json FILE`` writes the
figures (test/system/test_two_hosts.py reads them).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time

import netns
import numpy as np
from rel_common import (agent_cmd, Checks, fmt, goal_in_leader_frame, goal_steps, learn_handover_model, load_record,
                        markdown_table, MAX_ANGULAR_SPEED, MAX_LINEAR_SPEED, node_cmd, PAUSE_GAP_S, Proc, ros_env,
                        STALE_TIMEOUT_S, stream_figures, trace_goals, wait_for)

DEFAULT_PHASES = "steady:5,cut:3,steady:5,congest:5,steady:5,congest-deep:5,steady:5"
#: s: how long each process is given to exit on SIGINT when the run was interrupted (then SIGKILL).
INTERRUPTED_STOP_S = 3.0
FAULTS = ("cut", "congest", "congest-deep")
WARM_S = 3.0  # the discrete handover motion (2 s) ends before the first phase
#: A leader sample is fresh on B when it arrives within this of its measurement.
FRESH_S = 0.05
#: A goal presented with its leader older than the staleness timeout by more than this is stale.
STALE_MARGIN_S = 0.05
#: A goal follows a leader sample when the leader it implies is this close to the partner's path (m).
TRACE_M = 0.005
#: Goals follow the leader again after a fault once they follow a sample this young (s).
FOLLOWING_AGE_S = 0.1
#: Longest a goal is taken to be catching up after a pause (s).
CATCH_UP_S = 0.5


def parse_phases(text: str) -> list:
    """``"steady:5,cut:3"`` -> ``[("steady", 5.0), ("cut", 3.0)]`` (ValueError naming a bad one)."""
    out = []
    for part in text.split(","):
        kind, _, seconds = part.partition(":")
        if kind not in ("steady", *FAULTS) or not seconds or not float(seconds) > 0:
            raise ValueError(f"bad phase {part!r}: KIND:SECONDS with KIND one of steady, {', '.join(FAULTS)}")
        out.append((kind, float(seconds)))
    return out


def start_processes(hosts, work: str, model: str, ccdmp_params: dict) -> dict:
    """Partner and tracker on A, ccdmp and recorder on B (SUBNET discovery in their environment only)."""
    env = netns.subnet_env(ros_env())
    a, b = hosts.prefix("a"), hosts.prefix("b")
    ccdmp = node_cmd("ccdmp_node", model_path=model, follower_state_topic="''", **ccdmp_params)
    return {
        "partner": Proc("partner", agent_cmd("partner", "--schedule", "200"), env, work, a),
        "tracker": Proc("tracker", node_cmd("leader_tracker"), env, work, a),
        "ccdmp": Proc("ccdmp", ccdmp, env, work, b),
        "recorder": Proc("recorder", agent_cmd("recorder", "--out", os.path.join(work, "rec.npz")), env, work, b),
    }


def run_phases(hosts, phases, args, procs) -> list:
    """Apply the phases; return ``(kind, t0, t1, bytes sent by A)`` with t0, t1 in monotonic ns."""
    out = []
    for kind, seconds in phases:
        t0, tx0 = time.monotonic_ns(), hosts.tx_bytes("a")
        if kind == "cut":
            hosts.cut()
        elif kind in ("congest", "congest-deep"):
            hosts.congest(*_tbf(args, kind))
        try:
            time.sleep(seconds)
        finally:
            if kind == "cut":
                hosts.restore()
            elif kind != "steady":
                hosts.uncongest()
        out.append((kind, t0, time.monotonic_ns(), hosts.tx_bytes("a") - tx0))
        print(f"two_hosts: {kind} {seconds:g} s done", flush=True)
    return out


def _tbf(args, kind: str) -> list:
    """``[rate, burst, latency]`` of a congestion phase."""
    return (args.congest if kind == "congest" else args.congest_deep).split(",")


def queue_s(rate: str, burst: str, latency: str) -> float:
    """How long a packet can wait in a full tbf queue (s): its limit (rate * latency + burst) over its rate."""
    units = {"kbit": 1e3 / 8, "mbit": 1e6 / 8, "kb": 1024, "mb": 1024**2, "b": 1, "ms": 1e-3, "s": 1.0,
             "us": 1e-6, "bit": 1 / 8}

    def value(text):
        for u in sorted(units, key=len, reverse=True):
            if text.endswith(u):
                return float(text[:-len(u)]) * units[u]
        return float(text)

    r = value(rate)
    return (r * value(latency) + value(burst)) / r


def run(args) -> tuple[bool, dict]:
    """Make the hosts, run the phases, analyse; ``(every safety property held, figures)``."""
    phases = parse_phases(args.phases)
    work = tempfile.mkdtemp(prefix="ccdmp-two-hosts-")
    model = learn_handover_model(work)
    with netns.TwoHosts() as hosts:
        names = dict(hosts.ns)
        procs = start_processes(hosts, work, model, dict(p.split(":=", 1) for p in args.ccdmp_param))
        stop_s = INTERRUPTED_STOP_S  # unless the phases ran to their end: a process still starting may not hear SIGINT
        try:
            wait_for(lambda: procs["recorder"].last_count()[0] > 0, 60, "the first goals on host B", procs.values())
            time.sleep(WARM_S)
            done = run_phases(hosts, phases, args, procs)
            time.sleep(0.3)
            alive = {n: p.alive() for n, p in procs.items()}
            stop_s = None
        finally:
            for p in procs.values():
                if stop_s is None:
                    p.stop()
                else:
                    p.stop(timeout=stop_s)
    left = [n for n in names.values() if n in netns.namespaces()]
    wall_minus_mono = time.time_ns() - time.monotonic_ns()
    rec = load_record(os.path.join(work, "rec.npz"))
    return analyse(args, rec, done, alive, left, wall_minus_mono, procs, work)


def catching_up(goal_stamp, trace, gap_s: float = PAUSE_GAP_S) -> np.ndarray:
    """
    Mark the goals that catch up after a pause (a stamp gap over ``gap_s``: a pause can be short).

    The goal moves on from rest where it stopped, so its first goals still imply the leader sample
    it stopped at: they are in transit, not stale goals, until the first goal that follows a fresh
    sample again, and for at most :data:`CATCH_UP_S`.
    """
    out = np.zeros(goal_stamp.size, dtype=bool)
    fresh = (trace[1] < TRACE_M) & (trace[0] < FOLLOWING_AGE_S)
    for k in np.nonzero(np.diff(goal_stamp) > gap_s * 1e9)[0] + 1:
        end = int(np.searchsorted(goal_stamp, goal_stamp[k] + int(CATCH_UP_S * 1e9)))
        hit = np.nonzero(fresh[k:end])[0]
        out[k:k + hit[0] if hit.size else end] = True
    return out


def _phase_figures(rec, kind, t0, t1, sent, trace, stale_s) -> dict:
    goal = stream_figures(rec["goal_arrival"], rec["goal_stamp"], t0, t1)
    lead = stream_figures(rec["leader_arrival"], rec["leader_stamp"], t0, t1)
    i0 = max(0, int(np.searchsorted(rec["goal_arrival"], t0)) - 1)  # with the step into the phase
    i1 = int(np.searchsorted(rec["goal_arrival"], t1))
    steps = goal_steps(rec["goal_stamp"][i0:i1], rec["goal_pose"][i0:i1], stale_s)
    age, resid, moving = trace[0][i0 + 1:i1], trace[1][i0 + 1:i1], trace[2][i0 + 1:i1]
    transit = (resid >= TRACE_M) | moving
    a = age[~transit]
    stale = int(np.sum(a > stale_s + STALE_MARGIN_S))
    states = _states(rec, t0, t1)
    return {"kind": kind, "t0": t0, "t1": t1, "goal": goal, "leader": lead, "steps": steps,
            "max_age_ms": float(np.nanmax(a) * 1e3) if a.size else float("nan"), "stale_goals": stale,
            "in_transit": int(np.sum(transit)), "states": states,
            "link_kbit_s": sent * 8e-3 / ((t1 - t0) * 1e-9)}


def _states(rec, t0, t1) -> list:
    arr, text = rec["state_arrival"], rec["state_text"]
    before = np.nonzero(arr < t0)[0]
    idx = ([before[-1]] if before.size else []) + list(np.nonzero((arr >= t0) & (arr < t1))[0])
    out = []
    for i in idx:
        if not out or out[-1] != str(text[i]):
            out.append(str(text[i]))
    return out


def _recovery(rec, t_end, wall_minus_mono, trace) -> dict:
    """Link restored at ``t_end`` -> first fresh leader on B -> first goal -> goals following again (s)."""
    la, ls = rec["leader_arrival"], rec["leader_stamp"]
    fresh = np.nonzero((la >= t_end) & ((la + wall_minus_mono - ls) * 1e-9 < FRESH_S))[0]
    out = {"fresh_s": float("nan"), "first_goal_s": float("nan"), "following_s": float("nan")}
    if not fresh.size:
        return out
    t_fresh = la[fresh[0]]
    out["fresh_s"] = (t_fresh - t_end) * 1e-9
    ga = rec["goal_arrival"]
    after = np.nonzero(ga >= t_fresh)[0]
    if not after.size:
        return out
    out["first_goal_s"] = (ga[after[0]] - t_fresh) * 1e-9
    ok = (trace[1][after] < TRACE_M) & (trace[0][after] < FOLLOWING_AGE_S)
    if ok.any():
        out["following_s"] = (ga[after[np.argmax(ok)]] - t_fresh) * 1e-9
    return out


def analyse(args, rec, done, alive, left, wall_minus_mono, procs, work) -> tuple[bool, dict]:
    """Figures per phase and recovery, the checks; print them; ``(ok, figures)``."""
    local = goal_in_leader_frame(rec)
    first = next(d for d in done if d[0] == "steady")
    m = (rec["goal_arrival"] >= first[1]) & (rec["goal_arrival"] < first[2])
    local_ref = np.nanmedian(local[m], axis=0)
    local_ref[3:] /= np.linalg.norm(local_ref[3:])
    origin = next(float(line.split()[1]) for _t, line in procs["partner"].lines if line.startswith("origin"))
    trace = trace_goals(rec["goal_stamp"], rec["goal_pose"], local_ref, origin)
    trace = (*trace, catching_up(rec["goal_stamp"], trace))
    figs = [_phase_figures(rec, kind, t0, t1, sent, trace, args.stale_s) for kind, t0, t1, sent in done]
    for f in figs:
        if f["kind"] == "cut" and f["leader"]["arrival_gap"] < 0.5e3 * (f["t1"] - f["t0"]) * 1e-9:
            raise RuntimeError(f"the cut did not cut the leader stream (largest gap on host B "
                               f"{f['leader']['arrival_gap']:.0f} ms): the hosts are not separated (logs: {work})")
    for f in figs:
        f["recovery"] = _recovery(rec, f["t1"], wall_minus_mono, trace) if f["kind"] in FAULTS else None
    checks = _checks(args, figs, alive, left, procs)
    print_tables(args, figs, checks, work)
    return checks.ok(), {"phases": figs, "alive": alive, "namespaces_left": left, "checks": checks.rows}


def _checks(args, figs, alive, left, procs) -> Checks:
    checks = Checks()
    for k, f in enumerate(figs, 1):
        name = f"{k} {f['kind']}"
        s = f["steps"]
        checks.add(f"goals within the limits ({name})", s["over"] == 0 and s["nonfinite"] == 0,
                   f"{s['over']} steps over, {s['nonfinite']} non-finite; largest {s['linear'] * 1e3:.2f} mm, "
                   f"{s['angular']:.4f} rad")
        checks.add(f"no stale goal presented as fresh ({name})", f["stale_goals"] == 0,
                   f"{f['stale_goals']} goals with their leader over {args.stale_s + STALE_MARGIN_S:g} s old; "
                   f"oldest {fmt(f['max_age_ms'])} ms")
        r = f["recovery"]
        if r is not None:
            ok = np.isfinite(r["following_s"]) and r["fresh_s"] + r["following_s"] <= args.max_recovery_s
            checks.add(f"recovers by itself ({name})", ok,
                       f"fresh leader {fmt(r['fresh_s'], 2)} s after the fault, goals following "
                       f"{fmt(r['following_s'], 2)} s later (at most {args.max_recovery_s:g} s in all)")
    for n, ok in alive.items():
        checks.add(f"{n} alive to the end", ok, "running" if ok else f"ended (log: {procs[n].log_path})")
    checks.add("namespaces removed", not left, "none left" if not left else ", ".join(left))
    return checks


def print_tables(args, figs, checks, work) -> None:
    """Print the phase table, the recovery table and the checks, in markdown."""
    rows, rec_rows = [], []
    for k, f in enumerate(figs, 1):
        g, ld, s = f["goal"], f["leader"], f["steps"]
        rows.append([f"{k} {f['kind']}", f"{(f['t1'] - f['t0']) * 1e-9:.1f}", fmt(f["link_kbit_s"], 0),
                     fmt(ld["rate"]), fmt(g["rate"]), fmt(g["arrival_gap"]), fmt(g["stamp_gap"]),
                     f"{s['linear'] * 1e3:.2f} / {s['angular']:.4f}", f"{s['after_pause'] * 1e3:.2f}",
                     fmt(f["max_age_ms"]), f["stale_goals"],
                     f["in_transit"],
                     "; ".join(f["states"])])
        r = f["recovery"]
        if r is not None:
            rec_rows.append([f"{k} {f['kind']}", fmt(r["fresh_s"] * 1e3, 0), fmt(r["first_goal_s"] * 1e3, 0),
                             fmt(r["following_s"] * 1e3, 0)])
    print(f"\n## Two hosts: partner + leader_tracker on A, ccdmp on B (config/handover.yaml, 200 Hz, "
          f"staleness {args.stale_s:g} s, limits {MAX_LINEAR_SPEED:g} m/s, {MAX_ANGULAR_SPEED:g} rad/s); "
          f"congestion: tbf rate, burst, latency {args.congest} (queue up to {queue_s(*_tbf(args, 'congest')):.2f} s), "
          f"deep {args.congest_deep} (queue up to {queue_s(*_tbf(args, 'congest-deep')):.2f} s)\n")
    print(markdown_table(["phase", "s", "link A->B (kbit/s)", "leader on B (Hz)", "goals (Hz)",
                          "largest gap at the recorder (ms)", "largest stamp gap (ms)", "largest goal step (mm / rad)",
                          "largest step after a pause (mm)",
                          "oldest leader sample behind a goal (ms)", "stale goals", "goals in transit",
                          "~/state"], rows))
    print("\nRecovery after each fault (ms): the link restored -> the first fresh leader pose on B -> the first "
          f"goal after it -> goals following a leader sample under {FOLLOWING_AGE_S * 1e3:g} ms old again\n")
    print(markdown_table(["fault", "fresh leader after (ms)", "first goal after it (ms)",
                          "following after it (ms)"], rec_rows))
    print()
    print(checks.table())
    print(f"\n{os.cpu_count()} cores, load {os.getloadavg()[0]:.2f}, {time.strftime('%Y-%m-%d %H:%M')}; logs: {work}")


def _json_default(v):
    if isinstance(v, (np.integer, np.floating, np.bool_)):
        return v.item()
    raise TypeError(type(v).__name__)


def main() -> None:
    """Parse the arguments and run (exit 2 with one line when two hosts cannot be made here)."""
    parser = argparse.ArgumentParser(description=__doc__.strip().splitlines()[0])
    parser.add_argument("--phases", default=DEFAULT_PHASES, help="KIND:SECONDS,... (steady, cut, congest, "
                        "congest-deep)")
    parser.add_argument("--congest", default="256kbit,2kb,20ms",
                        help="tbf RATE,BURST,LATENCY of congest: a third of what the leader stream to B's two "
                        "readers needs (~780 kbit/s), a short queue")
    parser.add_argument("--congest-deep", default="64kbit,4kb,1s",
                        help="tbf RATE,BURST,LATENCY of congest-deep: a twelfth, a deep queue")
    parser.add_argument("--max-recovery-s", type=float, default=5.0,
                        help="longest time from a fault's end to goals following again that passes (s)")
    parser.add_argument("--ccdmp-param", action="append", default=[], metavar="NAME:=VALUE",
                        help="another parameter of the ccdmp node (repeatable), e.g. stale_timeout_s:=1.0")
    parser.add_argument("--json", help="write the figures to this file")
    args = parser.parse_args()
    why = netns.unavailable()
    if why is not None:
        print(f"two_hosts: not run: {why}", file=sys.stderr)
        sys.exit(2)
    try:
        parse_phases(args.phases)
        if any(":=" not in p for p in args.ccdmp_param):
            raise ValueError("--ccdmp-param takes NAME:=VALUE")
        args.stale_s = float(dict(p.split(":=", 1) for p in args.ccdmp_param).get("stale_timeout_s", STALE_TIMEOUT_S))
        ok, figures = run(args)
    except (RuntimeError, ValueError) as exc:  # netns.Interrupted (SIGTERM) too: the hosts are removed
        print(f"two_hosts: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("two_hosts: interrupted; the hosts are removed", file=sys.stderr)
        sys.exit(130)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(figures, f, default=_json_default, indent=1)
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
