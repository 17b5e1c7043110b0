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
Experiment 9: the canonical clock on time or driven by the partner, with a partner slower or faster than shown.

Two models, each learned from one generated demonstration at the demonstrated pace. *Stirring*
(periodic-periodic, the paper's bimanual example): the partner draws an ellipse with a wobble at
1 Hz, the robot a larger one a quarter cycle ahead; the partner then stirs elsewhere at 0.7 and 1.3
times the frequency. *Handover* (discrete-discrete): the partner's hand moves 50 cm and turns 30
degrees in 2 s on a minimum-jerk profile, the robot's hand meets it; the partner then moves from
elsewhere, to elsewhere, at 0.7 and 1.3 times the pace (2.86 s and 1.54 s). Every partner pose
carries 2 mm of noise. Each is run with ``clock_source`` time and partner, stepped as the node
does (the estimators of :mod:`ccdmp_ros.core.partner_phase` and :mod:`ccdmp_ros.core.partner_progress`).
Measured: the follower's phase against the partner's true phase over time (stirring), and when the
robot's hand reaches its local goal (within 5 mm, in the partner's frame) against when the
partner's hand reaches its own (within 5 mm), in % of the partner's motion time (handover).
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.poses import compose, to_frame
from ccdmp_ros.experiments import demos
from ccdmp_ros.experiments.report import claim, figure, num, row, save

NAME = "partner_clock"
TITLE = "A clock synchronised to the partner: slower and faster partners"
PAPER = "Sec. III-C (one canonical system), beyond the paper"
FIGURE = "partner_clock.png"

RATE_HZ = 100.0
PACES = (0.7, 1.3)
NOISE_M = 0.002
PHASE_TOL = 0.05
ARRIVAL_TOL = 0.10
ARRIVED_M = 0.005
HANDOVER_OFFSET = np.array([0.12, 0.0, 0.02, 0.0, 0.0, 1.0, 0.0])
DEMO_S = 2.0


def ellipse(phi, center=(0.5, 0.0, 1.0), radius=0.05):
    """Return poses (n, 7) of the stirring pattern at phases ``phi`` (cycles)."""
    c = np.asarray(center, dtype=float)
    w = 2 * np.pi * np.asarray(phi, dtype=float)
    return np.column_stack([c[0] + radius * np.cos(w), c[1] + 0.6 * radius * np.sin(w) + 0.02 * np.sin(2 * w),
                            np.full(w.size, c[2]), np.zeros((w.size, 3)), np.ones(w.size)])


def hand(t, duration, p0, p1, yaw0, yaw1):
    """Return the partner's hand poses (n, 7) on a minimum-jerk move of ``duration`` s."""
    s = demos.min_jerk(np.asarray(t) / duration)
    return demos.poses(demos.min_jerk_path(t, p0, p1, duration), demos.yaw_quat(yaw0 + s * (yaw1 - yaw0)))


def noisy(poses, seed):
    """Return ``poses`` with :data:`NOISE_M` of position noise (the orientation as it is)."""
    return demos.noisy(poses, np.random.default_rng(seed), NOISE_M, 0.0)


def learn_models():
    """Return the stirring and the handover models."""
    t = np.arange(0, 6.0, 1 / RATE_HZ)
    stirring, _ = learn_ccdmp("periodic-periodic", (t, ellipse(t + 0.25, (0.5, 0.3, 1.0), 0.08)),
                              leader=(t, ellipse(t)), n_basis=30)
    t = np.arange(0, DEMO_S + 1e-9, 1 / RATE_HZ)
    lead = hand(t, DEMO_S, (0.9, 0.4, 1.0), (0.6, 0.0, 1.1), 0.0, np.radians(30))
    goal = compose(lead[-1], HANDOVER_OFFSET)
    s = demos.min_jerk(t / DEMO_S)[:, None]
    start = np.array([0.1, -0.1, 0.9])
    follower = demos.poses(start + s * (goal[:3] - start), demos.yaw_quat(s[:, 0] * 2 * np.arctan2(goal[5], goal[6])))
    handover, _ = learn_ccdmp("discrete-discrete", (t, follower), leader=(t, lead), n_basis=30)
    return stirring, handover


def step_through(model, clock, t, partner):
    """Step ``model`` on ``clock`` over the partner's poses; return the follower's poses and clock progress."""
    model.set_clock_source(clock)
    model.reset(float(t[0]), leader_pose=partner[0])
    out, progress = np.empty((t.size, 7)), np.empty(t.size)
    for k in range(t.size):
        pose, _ = model.step(float(t[k]), partner[k])
        out[k] = pose
        progress[k] = model.clock.progress[-1]
    return out, progress


def stirring_runs(model):
    """Phase error over time per pace and clock."""
    t = np.arange(0, 14.0, 1 / RATE_HZ)
    runs = []
    for pace in PACES:
        phi = 0.3 + pace * t
        partner = noisy(ellipse(phi, (0.2, -0.4, 0.9)), seed=int(pace * 10))
        for clock in ("time", "partner"):
            _, progress = step_through(model, clock, t, partner)
            err = (progress - phi + 0.5) % 1.0 - 0.5
            after = (phi - phi[0]) >= 3.0 + pace  # three cycles after the estimator's first period
            runs.append({"pace": pace, "clock": clock, "t": t, "error": err,
                         "max_error_after": float(np.abs(err[after]).max()), "final_error": float(err[-1])})
    return runs


def arrival_time(t, distance):
    """Return the first time ``distance`` is within :data:`ARRIVED_M` for good (NaN: never)."""
    inside = distance <= ARRIVED_M
    bad = np.flatnonzero(~inside)
    k = 0 if bad.size == 0 else bad[-1] + 1
    return float(t[k]) if k < t.size else float("nan")


def handover_runs(model):
    """Arrival of the robot's hand at its local goal against the partner's, per pace and clock."""
    runs = []
    local_goal = to_frame(model.demonstration["leader"][-1], model.demonstration["follower"][-1])
    for pace in PACES:
        duration = DEMO_S / pace
        t = np.arange(0, duration + 3.0, 1 / RATE_HZ)
        p0, p1 = np.array([0.8, 0.5, 1.05]), np.array([0.55, 0.1, 1.0])
        clean = hand(t, duration, p0, p1, np.radians(-10), np.radians(20))
        partner = noisy(clean, seed=int(pace * 100))
        partner_at = arrival_time(t, np.linalg.norm(clean[:, :3] - p1, axis=1))
        for clock in ("time", "partner"):
            follower, _ = step_through(model, clock, t, partner)
            local = to_frame(partner, follower)  # in the frame it follows: the CCDMP's own local state
            robot_at = arrival_time(t, np.linalg.norm(local[:, :3] - local_goal[:3], axis=1))
            runs.append({"pace": pace, "clock": clock, "partner_at_s": partner_at, "robot_at_s": robot_at,
                         "offset_pct": 100.0 * (robot_at - partner_at) / duration, "t": t,
                         "distance": np.linalg.norm(local[:, :3] - local_goal[:3], axis=1)})
    return runs


def compute():
    """Both experiments' runs."""
    stirring, handover = learn_models()
    return {"stirring": stirring_runs(stirring), "handover": handover_runs(handover)}


def claims(r):
    """Return the requirements of issue 9 judged on the runs."""
    st = {(x["pace"], x["clock"]): x for x in r["stirring"]}
    ho = {(x["pace"], x["clock"]): x for x in r["handover"]}
    return [
        claim(f"partner clock: the follower is within {PHASE_TOL} cycles of a partner at 0.7x and 1.3x the "
              "frequency three cycles after acquiring it",
              all(st[(p, "partner")]["max_error_after"] < PHASE_TOL for p in PACES),
              **{f"max_error_{p}x": st[(p, "partner")]["max_error_after"] for p in PACES}),
        claim("time clock: the same partners drift out of phase (more than a quarter cycle)",
              all(st[(p, "time")]["max_error_after"] > 0.25 for p in PACES),
              **{f"max_error_{p}x": st[(p, "time")]["max_error_after"] for p in PACES}),
        claim(f"partner clock: the robot's hand reaches its local goal within {ARRIVAL_TOL:.0%} of the partner's "
              "motion time of the partner's arrival, at 0.7x and 1.3x the pace",
              all(abs(ho[(p, "partner")]["offset_pct"]) < 100 * ARRIVAL_TOL for p in PACES),
              **{f"offset_pct_{p}x": ho[(p, "partner")]["offset_pct"] for p in PACES}),
        claim("time clock: it arrives at the demonstrated time instead, off by more than that",
              all(abs(ho[(p, "time")]["offset_pct"]) > 100 * ARRIVAL_TOL for p in PACES),
              **{f"offset_pct_{p}x": ho[(p, "time")]["offset_pct"] for p in PACES}),
    ]


def plot(r, path):
    """Return two panels: phase error over time (stirring), distance to the local goal over time (handover)."""
    fig, axes = figure(1, 2, (12, 4.2))
    styles = {"time": "--", "partner": "-"}
    colors = {0.7: "tab:blue", 1.3: "tab:red"}
    for x in r["stirring"]:
        axes[0].plot(x["t"], x["error"], styles[x["clock"]], color=colors[x["pace"]], lw=1,
                     label=f"{x['pace']}x, {x['clock']} clock")
    axes[0].axhspan(-PHASE_TOL, PHASE_TOL, color="0.85")
    axes[0].set_xlabel("t [s]")
    axes[0].set_ylabel("follower - partner phase [cycles]")
    axes[0].set_title("stirring: phase against a slower and a faster partner", fontsize=9)
    axes[0].legend(fontsize=7, loc="lower left")
    for x in r["handover"]:
        axes[1].plot(x["t"], 1e3 * x["distance"], styles[x["clock"]], color=colors[x["pace"]], lw=1,
                     label=f"{x['pace']}x, {x['clock']} clock")
        axes[1].axvline(x["partner_at_s"], color=colors[x["pace"]], lw=0.6, alpha=0.5)
    axes[1].set_yscale("log")
    axes[1].set_xlabel("t [s] (thin lines: the partner arrives)")
    axes[1].set_ylabel("robot hand to its local goal [mm]")
    axes[1].set_title("handover: arrival with a slower and a faster partner", fontsize=9)
    axes[1].legend(fontsize=7)
    for ax in axes:
        ax.grid(alpha=0.3)
    save(fig, path)


def table(r):
    """Return the result table's columns and rows."""
    rows = [["stirring", f"{x['pace']}x", x["clock"], num(x["max_error_after"], 3), num(x["final_error"], 3), "-"]
            for x in r["stirring"]]
    rows += [["handover", f"{x['pace']}x", x["clock"], "-", "-", num(x["offset_pct"], 1)] for x in r["handover"]]
    cols = ["task", "partner pace", "clock", "max phase error after 3 cycles [cycles]", "final phase error [cycles]",
            "robot arrival - partner arrival [% of its motion time]"]
    return cols, rows


def headline(r):
    """Return the one-line result: phase errors and arrival offsets, partner clock against time clock."""
    st = {(x["pace"], x["clock"]): x["max_error_after"] for x in r["stirring"]}
    ho = {(x["pace"], x["clock"]): x["offset_pct"] for x in r["handover"]}

    def both(d, clock, digits):
        return " / ".join(num(d[(p, clock)], digits) for p in PACES)

    return (f"partner clock: phase error {both(st, 'partner', 3)} cycles (time clock {both(st, 'time', 2)}); "
            f"arrival {both(ho, 'partner', 1)} % (time clock {both(ho, 'time', 1)} %)")


def run(out_dir):
    """Compute, draw ``partner_clock.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    cols, rows = table(r)
    numbers = {"stirring": [{k: v for k, v in x.items() if k not in ("t", "error")} for x in r["stirring"]],
               "handover": [{k: v for k, v in x.items() if k not in ("t", "distance")} for x in r["handover"]]}
    return row(sys.modules[__name__], headline(r), claims(r), cols, rows, numbers)
