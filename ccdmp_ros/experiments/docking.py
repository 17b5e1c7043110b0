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
Experiment 2, the paper's Fig. 5: docking at a hand turned by 0-180 degrees.

The demonstration (generated): the partner's hand is still; the robot's hand comes from the
side and below and makes its final approach along the palm's normal to the handover pose
(:data:`ccdmp_ros.demo.HANDOVER_OFFSET`, 8 cm in front of the palm). In the runs the hand is at
the same place but turned about the vertical by 0-180 degrees, and the robot starts where it
really is: at its demonstrated global start (the hand's turn does not move the robot).

Measured per angle (:mod:`ccdmp_ros.experiments.metrics`): the approach direction in the hand's
frame against the demonstrated one, and the final pose error, for the CCDMP (the follower's
default scaling ``"approach"``), for contrast the same CCDMP with ``follower_scaling="rotation"``
(which draws the straight path of experiment 1 instead), and both DMPs of experiment 1 (their
goal: the turned hand composed with the demonstrated offset; they have no orientation, so only
their position error is given).
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.poses import compose, to_frame
from ccdmp_ros.demo.scenario import HANDOVER_OFFSET
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.handover import CCDMPS, COLOURS, fit_baselines, LABELS, learn_variants, METHODS
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "docking"
TITLE = "Docking at a turned hand"
PAPER = "Fig. 5"
FIGURE = "docking.png"

DEMO_S = 2.0
RUN_S = 3.0
DT = 0.01
HAND = np.array([0.80, 0.05, 1.00])
HAND_YAW = np.pi
#: The robot's demonstrated start relative to the handover pose, in the hand's frame (m).
APPROACH = np.array([0.30, 0.35, -0.15])
ANGLES_DEG = (0, 30, 60, 90, 120, 150, 180)


def local_demo_path(s):
    """
    Return the demonstrated path (n, 3) in the hand's frame.

    The sideways and vertical offsets die out as ``e^3`` (``e = 1 - min_jerk``), the offset along the palm's normal as
    ``e``, so the last part comes in along the normal.
    """
    e = 1.0 - demos.min_jerk(s)
    return HANDOVER_OFFSET[:3] + np.stack([APPROACH[0] * e, APPROACH[1] * e**3, APPROACH[2] * e**3], axis=1)


def hand_pose(angle_deg=0.0):
    """Return the hand's pose (7,) turned by ``angle_deg`` about the vertical from the demonstrated one."""
    return np.r_[HAND, demos.yaw_quat(HAND_YAW + np.radians(angle_deg))]


def demonstration():
    """Generate the demonstration: ``(t, hand poses)``, ``(t, robot poses)`` (uneven, noisy)."""
    hand = hand_pose()

    def robot(t):
        local = demos.poses(local_demo_path(t / DEMO_S), HANDOVER_OFFSET[3:])
        return compose(hand, local)

    g = demos.rng(2)
    t = demos.uneven_times(DEMO_S, g)
    return (t, demos.noisy(np.tile(hand, (len(t), 1)), g)), (t, demos.noisy(robot(t), g))


def _local(hand, path):
    return to_frame(np.tile(hand, (len(path), 1)), demos.poses(path))[:, :3]


def compute():
    """Per angle and method: approach angle, final position error (and CCDMP orientation error)."""
    models, report = learn_variants(demonstration())
    model = models["ccdmp"]
    baselines = fit_baselines(model)
    d = model.demonstration
    demo_local = to_frame(d["leader"], d["follower"])[:, :3]
    goal_local = HANDOVER_OFFSET[:3]
    demo_dist = float(np.linalg.norm(demo_local[0] - goal_local))
    demo_dir = metrics.approach_direction(demo_local, goal_local, demo_dist)
    start = d["follower"][0].copy()  # the robot's real start: where it was in the demonstration
    t = np.arange(int(round(RUN_S / DT)) + 1) * DT
    rows, series = [], {}
    for angle in ANGLES_DEG:
        hand = hand_pose(angle)
        hands = np.tile(hand, (t.size, 1))
        target = compose(hand, HANDOVER_OFFSET)
        poses = {k: m.rollout(t, leader_poses=hands, follower_start=start)[0] for k, m in models.items()}
        paths = {**{k: p[:, :3] for k, p in poses.items()},
                 **{k: b.rollout(t, hands, start=start[:3]) for k, b in baselines.items()}}
        row = {"angle_deg": angle}
        for m in METHODS:
            local = _local(hand, paths[m])
            row[m] = {"approach_angle_deg": metrics.angle_deg(
                          metrics.approach_direction(local, goal_local, demo_dist), demo_dir),
                      "final_position_error_m": float(np.linalg.norm(paths[m][-1] - target[:3]))}
        for k, p in poses.items():
            row[k]["final_orientation_error_deg"] = float(metrics.quat_angle_deg(p[-1, 3:], target[3:]))
        rows.append(row)
        series[angle] = {"paths": paths, "hand": hand, "target": target}
    scaling = {k: m.levels[-1].primitive.primitive.scaling_mode for k, m in models.items()}
    return {"report": report, "rows": rows, "series": series, "t": t, "follower_scaling": scaling,
            "demo_local": demo_local, "demo_direction": demo_dir}


APPROACH_DEG = 20.0
UP_TO_DEG = 90.0
REACH_M = 3e-3
ORIENTATION_DEG = 1.0


def _angle_or(x, m, missing):
    """Return method ``m``'s approach angle in row ``x``; ``missing`` where it never came close."""
    a = x[m]["approach_angle_deg"]
    return missing if a is None else a


def _by_angle(rows, method, key):
    """``{turn: rows' value of key for method}``."""
    return {x["angle_deg"]: x[method][key] for x in rows}


def claims(r):
    """Fig. 5's statement (the follower docks from the palm's side), judged on the numbers."""
    rows = r["rows"]
    small = [x for x in rows if x["angle_deg"] <= UP_TO_DEG]
    wide = [x for x in rows if x["angle_deg"] >= 60]
    return [
        claim(f"CCDMP (the default approach scaling) approaches within {APPROACH_DEG:g} deg of the demonstrated "
              f"direction (hand frame) for turns up to {UP_TO_DEG:g} deg, the robot at its real start",
              all(_angle_or(x, "ccdmp", np.inf) <= APPROACH_DEG for x in small),
              approach_deg=_by_angle(rows, "ccdmp", "approach_angle_deg")),
        claim(f"both DMPs approach more than {APPROACH_DEG:g} deg off for turns of 60 deg and more (they do not "
              "see the hand's turn)",
              all(_angle_or(x, m, 180.0) > APPROACH_DEG for x in wide for m in ("eq10", "original")),
              eq10_deg=_by_angle(rows, "eq10", "approach_angle_deg"),
              original_deg=_by_angle(rows, "original", "approach_angle_deg")),
        claim(f"CCDMP ends within {mm(REACH_M, 0)} mm of the handover position at every turn",
              all(x["ccdmp"]["final_position_error_m"] < REACH_M for x in rows),
              final_m=_by_angle(rows, "ccdmp", "final_position_error_m")),
        claim(f"CCDMP ends within {ORIENTATION_DEG:g} deg of the handover orientation at every turn",
              all(x["ccdmp"]["final_orientation_error_deg"] < ORIENTATION_DEG for x in rows),
              final_deg=_by_angle(rows, "ccdmp", "final_orientation_error_deg")),
    ]


def _hand_glyph(ax, hand, colour):
    """Return the hand as an open bracket: its mouth (the palm's normal, local x) drawn open."""
    c = np.array([[0.05, 0.05, 0.0], [-0.03, 0.05, 0.0], [-0.03, -0.05, 0.0], [0.05, -0.05, 0.0]])
    p = hand[:3] + quat.rotate(np.tile(hand[3:], (4, 1)), c)
    ax.plot(p[:, 0], p[:, 1], color=colour, lw=2)


def plot(r, path):
    """
    Plot top views per method and the approach angle against the turn.

    The top views show the paths for every turn, the hand drawn open towards its palm side.
    """
    import matplotlib.cm as cm

    fig, axes = figure(2, 3, (15, 9.5))
    colours = cm.viridis(np.linspace(0.0, 0.9, len(ANGLES_DEG)))
    for ax, m in zip(axes.ravel()[:4], METHODS):
        for colour, angle in zip(colours, ANGLES_DEG):
            s = r["series"][angle]
            ax.plot(s["paths"][m][:, 0], s["paths"][m][:, 1], color=colour, lw=1.5, label=f"{angle} deg")
            _hand_glyph(ax, s["hand"], colour)
            ax.plot(*s["target"][:2], "o", color=colour, ms=4)
        scaling = f" ({r['follower_scaling'][m]} scaling)" if m == "ccdmp" else ""
        ax.set_title(f"{LABELS[m]}{scaling}: robot paths for hand turns 0-180 deg", fontsize=9)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    grid = axes[1, 1].get_gridspec()
    for a in axes[1, 1:]:
        a.remove()
    ax = fig.add_subplot(grid[1, 1:])
    for m, style in zip(METHODS, ("o-", "D-.", "s--", "^:")):
        ax.plot(ANGLES_DEG, [x[m]["approach_angle_deg"] for x in r["rows"]], style, color=COLOURS[m],
                label=LABELS[m])
    ax.axhline(APPROACH_DEG, color="0.5", lw=1, ls="--", label=f"claim: within {APPROACH_DEG:g} deg ...")
    ax.axvline(UP_TO_DEG, color="0.5", lw=1, ls=":", label=f"... for turns up to {UP_TO_DEG:g} deg")
    ax.set_xticks(ANGLES_DEG)
    ax.set_xlabel("hand turned by [deg]")
    ax.set_ylabel("approach angle in the hand's frame [deg]")
    ax.set_title("approach direction against the demonstrated", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Docking (Fig. 5): the hand turned about the vertical, the robot at its real start", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute, draw ``docking.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    rows = [[x["angle_deg"]] + [num(x[m]["approach_angle_deg"], 1) for m in METHODS]
            + [mm(x[m]["final_position_error_m"]) for m in METHODS]
            + [num(x[m]["final_orientation_error_deg"]) for m in CCDMPS] for x in r["rows"]]
    cols = (["turn [deg]"] + [f"approach {LABELS[m]} [deg]" for m in METHODS]
            + [f"final position {LABELS[m]} [mm]" for m in METHODS]
            + [f"final orientation {LABELS[m]} [deg]" for m in CCDMPS])
    at = {x["angle_deg"]: x for x in r["rows"]}

    def angles(a):
        return " / ".join(num(at[a][m]["approach_angle_deg"], 1) for m in METHODS)

    headline = (f"approach angle in the hand's frame, CCDMP / CCDMP rotation scaling / Eq. 10 / original [deg]: "
                f"at a 90 deg turn {angles(90)}, at 180 deg {angles(180)} (CCDMP: follower scaling "
                f"{r['follower_scaling']['ccdmp']}, the default); CCDMP's final orientation within "
                f"{num(max(x['ccdmp']['final_orientation_error_deg'] for x in r['rows']))} deg")
    return row(sys.modules[__name__], headline, claims(r), cols, rows,
               {"rows": r["rows"], "learn": r["report"], "follower_scaling": r["follower_scaling"]})
