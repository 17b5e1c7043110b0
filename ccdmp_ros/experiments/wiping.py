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
Experiment 4, the paper's Fig. 6: one wiping CCDMP under five settings.

One generated wiping demonstration (a figure-eight of 3 cm at 1.1 Hz drawn along a 40 cm
minimum-jerk path with a sideways arc, 12 s) is decomposed and learned as a discrete-periodic
CCDMP (``learn_ccdmp("discrete-periodic", follower)``, no leader given). The model is then run
over the demonstrated duration: as learned, with a new leader goal, with triple amplitude, and
with temporal factor ratios 0.5 and 3. The pattern is measured in the leader's frame from the
generated trajectories: its cycle count (:func:`~ccdmp_ros.experiments.metrics.cycle_count`)
and its amplitude (RMS radius), each against the reproduction's.
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "wiping"
TITLE = "Wiping: goal, amplitude and temporal factor ratio"
PAPER = "Fig. 6"
FIGURE = "wiping.png"

DEMO_S = 12.0
FREQUENCY_HZ = 1.1
RADIUS_M = 0.03
NEW_GOAL = np.array([0.30, 0.25, 0.50])
SETTINGS = (("reproduction", {}), ("new goal", {"goal": NEW_GOAL}), ("amplitude x3", {"amplitude": 3.0}),
            ("TFR 0.5", {"tfr": 0.5}), ("TFR 3", {"tfr": 3.0}))


def wiping_path(t, duration=DEMO_S, frequency=FREQUENCY_HZ):
    """Return the generated wiping motion (n, 7): figure-eight on a minimum-jerk path, level at z = 0.5."""
    s = demos.min_jerk(t / duration)
    w = 2 * np.pi * frequency * t
    p = np.stack([0.4 * s + RADIUS_M * np.cos(w), 0.1 * np.sin(np.pi * s) + RADIUS_M * np.sin(2 * w),
                  0.5 + 0 * t], axis=1)
    return demos.poses(p)


def demonstration():
    """Generate the demonstration ``(t, poses)`` (uneven stamps, noise)."""
    return demos.sampled(DEMO_S, wiping_path, 4)


def run_setting(model, t, opts):
    """Follower and leader (n, 7) over ``t`` with one setting applied, then the defaults back."""
    demo_goal = model.demonstration["leader"][-1, :3]
    model.set_temporal_factor_ratio(opts.get("tfr", 1.0), float(t[0]))
    model.set_amplitude_scale(opts.get("amplitude", 1.0))
    if "goal" in opts:
        model.set_leader_goal(opts["goal"])
    try:
        follower, leader, _ = model.rollout(t)
    finally:
        model.set_leader_goal(demo_goal)
        model.set_temporal_factor_ratio(1.0, float(t[0]))
        model.set_amplitude_scale(1.0)
    return follower, leader


def compute():
    """Per setting: cycles, amplitude, their ratios to the reproduction, final leader distance."""
    model, report = learn_ccdmp("discrete-periodic", demonstration(), n_basis=30)
    d = model.demonstration
    t = d["t"]
    rows, series = [], {}
    base = None
    for name, opts in SETTINGS:
        follower, leader = run_setting(model, t, opts)
        local = to_frame(leader, follower)[:, :3]
        row = {"setting": name, "cycles": metrics.cycle_count(t, local[:, 0]),
               "amplitude_m": metrics.amplitude(local[:, :2])}
        if base is None:
            base = row
            row["rmse_to_demo_m"] = metrics.rmse(follower, d["follower"])
        row["cycle_ratio"] = row["cycles"] / base["cycles"]
        row["amplitude_ratio"] = row["amplitude_m"] / base["amplitude_m"]
        goal = opts.get("goal", d["leader"][-1, :3])
        row["leader_final_distance_m"] = float(np.linalg.norm(leader[-1, :3] - goal))
        rows.append(row)
        series[name] = {"follower": follower, "leader": leader}
    demo_cycles = metrics.cycle_count(t, to_frame(d["leader"], d["follower"])[:, 0])
    return {"report": report, "rows": rows, "series": series, "demo": d,
            "true_cycles": FREQUENCY_HZ * DEMO_S, "demo_cycles": demo_cycles}


RATIO_TOL = 0.02
REPRO_M = 2e-3
REACH_M = 1e-3


def claims(r):
    """Fig. 6's statements, judged on the numbers measured from the trajectories."""
    at = {x["setting"]: x for x in r["rows"]}

    def near(v, want):
        return abs(v / want - 1.0) <= RATIO_TOL

    pct = f"{100 * RATIO_TOL:g} %"
    return [
        claim(f"the reproduction is within {mm(REPRO_M, 0)} mm RMSE of the demonstration and draws its number of "
              f"cycles (within {pct} of the true f T)",
              at["reproduction"]["rmse_to_demo_m"] < REPRO_M and near(at["reproduction"]["cycles"], r["true_cycles"]),
              rmse_m=at["reproduction"]["rmse_to_demo_m"], cycles=at["reproduction"]["cycles"],
              true_cycles=r["true_cycles"]),
        claim(f"temporal factor ratios 0.5 and 3 give 0.5 and 3 times the cycles (within {pct})",
              near(at["TFR 0.5"]["cycle_ratio"], 0.5) and near(at["TFR 3"]["cycle_ratio"], 3.0),
              ratio_05=at["TFR 0.5"]["cycle_ratio"], ratio_3=at["TFR 3"]["cycle_ratio"]),
        claim(f"amplitude x3 triples the pattern (within {pct}) and keeps its cycles",
              near(at["amplitude x3"]["amplitude_ratio"], 3.0) and near(at["amplitude x3"]["cycle_ratio"], 1.0),
              amplitude_ratio=at["amplitude x3"]["amplitude_ratio"]),
        claim(f"a new goal: the leader ends within {mm(REACH_M, 0)} mm of it, the pattern unchanged (cycles and "
              f"amplitude within {pct})",
              at["new goal"]["leader_final_distance_m"] < REACH_M and near(at["new goal"]["amplitude_ratio"], 1.0)
              and near(at["new goal"]["cycle_ratio"], 1.0),
              final_m=at["new goal"]["leader_final_distance_m"]),
    ]


def plot(r, path):
    """Return the paper's six panels (x-y): demonstration with the decomposed leader, five settings."""
    fig, axes = figure(2, 3, (12, 6.5))
    d = r["demo"]
    axes[0, 0].plot(d["follower"][:, 0], d["follower"][:, 1], color="0.2", lw=1)
    axes[0, 0].plot(d["leader"][:, 0], d["leader"][:, 1], "--", color="tab:orange", lw=1.5, label="decomposed leader")
    axes[0, 0].legend(loc="lower right", fontsize=8)
    axes[0, 0].set_title(f"demonstration (generated), {r['report']['frequency_hz']:.3f} Hz detected", fontsize=9)
    for ax, x in zip(axes.ravel()[1:], r["rows"]):
        s = r["series"][x["setting"]]
        ax.plot(s["follower"][:, 0], s["follower"][:, 1], color="tab:blue", lw=1)
        ax.plot(s["leader"][:, 0], s["leader"][:, 1], "--", color="tab:orange", lw=1.5)
        ax.set_title(f"{x['setting']}: {x['cycles']:.2f} cycles, amplitude {mm(x['amplitude_m'], 1)} mm", fontsize=9)
    for ax in axes.ravel():
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("x [m]")
    for ax in axes[:, 0]:
        ax.set_ylabel("y [m]")
    fig.suptitle("Wiping (Fig. 6): one discrete-periodic CCDMP learned from one generated demonstration", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute, draw ``wiping.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    rows = [[x["setting"], num(x["cycles"]), num(x["cycle_ratio"], 3), mm(x["amplitude_m"]),
             num(x["amplitude_ratio"], 3), mm(x["leader_final_distance_m"])] for x in r["rows"]]
    cols = ["setting", "cycles", "cycles / reproduction", "amplitude [mm]", "amplitude / reproduction",
            "leader to its goal at the end [mm]"]
    at = {x["setting"]: x for x in r["rows"]}
    headline = (f"cycles {num(at['reproduction']['cycles'])} (true {num(r['true_cycles'])}); TFR 0.5 / 3: x"
                f"{num(at['TFR 0.5']['cycle_ratio'], 3)} / x{num(at['TFR 3']['cycle_ratio'], 3)}; amplitude x3: x"
                f"{num(at['amplitude x3']['amplitude_ratio'], 3)}")
    return row(sys.modules[__name__], headline, claims(r), cols, rows,
               {"rows": r["rows"], "learn": r["report"], "true_cycles": r["true_cycles"]})
