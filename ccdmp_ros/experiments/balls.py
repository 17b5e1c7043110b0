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
Experiment 7, the paper's Figs. 1 and 9: one model wipes balls of three sizes.

Generated data, two pieces, as in the paper:

* the **path on the ball** ("manually designed and learned"): from the top of a ball of 10 cm
  radius, a 100-degree arc of a great circle towards the robot, the frame's z axis along the
  sphere's outward normal; learned with ``PosePrimitive.fit`` (the leader);
* the **pattern** ("extracted from a wash-back movement"): a planar wiping demonstration (a
  2.5 cm circle at 1.5 Hz along a path), decomposed and learned with
  ``learn_ccdmp("discrete-periodic", ...)``; its periodic primitive is the follower.

``CCDMP([Level(path), Level(pattern)])`` is then run three times with *only the leader's goal*
moved (``set_leader_goal``) to the start plus 1, 2 and 3 times the demonstrated start->goal
vector: the path scales about its start, onto balls of 1, 2 and 3 times the radius that share
the top point. Measured: the pattern's distance from each sphere's surface (a flat pattern of
radius r touching a sphere of radius R stands off by up to about r^2 / 2R, computed from the
measured pattern), the pattern centre's distance, and the normal error.
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.poses import to_frame
from ccdmp_ros.core.trajectory import resample_poses
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, equal_3d, mm, num, pyplot, row, save

NAME = "balls"
TITLE = "Balls of three sizes, one model"
PAPER = "Figs. 1, 9"
FIGURE = "balls.png"

RADIUS_M = 0.10
TOP = np.array([0.60, 0.00, 1.00])
ARC_DEG = 100.0
PATH_S = 6.0
PATTERN_HZ = 1.5
PATTERN_M = 0.025
SIZES = (1, 2, 3)


def ball_path(t, radius=RADIUS_M):
    """Poses (n, 7) along the arc: position on the sphere, z axis along its outward normal."""
    theta = np.radians(ARC_DEG) * demos.min_jerk(np.asarray(t) / PATH_S)
    centre = TOP - np.array([0.0, 0.0, radius])
    p = centre + radius * np.stack([-np.sin(theta), 0 * theta, np.cos(theta)], axis=1)
    return np.hstack([p, quat.exp(np.outer(-theta, [0.0, 1.0, 0.0]))])


def wash_demo(t, duration=8.0):
    """Return the planar wiping movement (n, 7) the pattern is extracted from (level, z = 0.9)."""
    s = demos.min_jerk(np.asarray(t) / duration)
    w = 2 * np.pi * PATTERN_HZ * np.asarray(t)
    p = np.stack([0.3 * s + PATTERN_M * np.cos(w), 0.05 * np.sin(np.pi * s) + PATTERN_M * np.sin(w),
                  0.9 + 0 * s], axis=1)
    return demos.poses(p)


def learn():
    """Return the two-level model: the path on the ball (leader) and the extracted pattern (follower)."""
    t_raw, raw = demos.sampled(PATH_S, ball_path, 70)
    t = np.linspace(0.0, t_raw[-1], t_raw.size)
    path = PosePrimitive.fit("discrete", t, resample_poses(t_raw, raw, t), 30, smoothing_window=9)
    wash, report = learn_ccdmp("discrete-periodic", demos.sampled(8.0, wash_demo, 71), n_basis=30)
    return CCDMP([Level(path), Level(wash.levels[-1].primitive)]), report


def measure(t, follower, leader, k):
    """Distances from the k-times ball's surface and the normal error, for one run."""
    centre = TOP - np.array([0.0, 0.0, k * RADIUS_M])
    local = to_frame(leader, follower)[:, :2]
    r = float(np.max(np.linalg.norm(local - local.mean(axis=0), axis=1)))
    return {"size": k, "radius_m": k * RADIUS_M,
            "pattern_max_distance_m": float(np.max(metrics.sphere_distance(follower, centre, k * RADIUS_M))),
            "flat_pattern_bound_m": r * r / (2 * k * RADIUS_M),
            "centre_max_distance_m": float(np.max(metrics.sphere_distance(leader, centre, k * RADIUS_M))),
            "normal_max_error_deg": float(np.max(metrics.normal_error_deg(leader, centre)))}


def compute():
    """Per ball size: the measures above, and the series for the figure."""
    model, report = learn()
    t = np.linspace(0.0, PATH_S, int(PATH_S * 100) + 1)
    lead = model.levels[0].primitive.primitive
    start, goal = lead.demo_start[:3].copy(), lead.demo_goal[:3].copy()
    rows, series = [], {}
    for k in SIZES:
        model.set_leader_goal(start + k * (goal - start))
        try:
            follower, leader, _ = model.rollout(t)
        finally:
            model.set_leader_goal(goal)
        rows.append(measure(t, follower, leader, k))
        series[k] = {"follower": follower, "leader": leader}
    return {"report": report, "rows": rows, "series": series, "t": t}


EXTRA_M = 2e-3
CENTRE_M = 1.5e-3
NORMAL_DEG = 2.0


def claims(r):
    """Figs. 1 and 9, judged on the numbers."""
    rows = r["rows"]
    return [
        claim(f"on every ball the pattern stays within the flat-pattern stand-off r^2/2R plus {mm(EXTRA_M, 0)} mm of "
              "the surface (only the leader's goal changed)",
              all(x["pattern_max_distance_m"] <= x["flat_pattern_bound_m"] + EXTRA_M for x in rows),
              distance_m={x["size"]: x["pattern_max_distance_m"] for x in rows},
              bound_m={x["size"]: x["flat_pattern_bound_m"] for x in rows}),
        claim(f"the pattern's centre stays within {mm(CENTRE_M, 1)} mm of every sphere's surface",
              all(x["centre_max_distance_m"] < CENTRE_M for x in rows),
              centre_m={x["size"]: x["centre_max_distance_m"] for x in rows}),
        claim(f"the pattern's plane follows the sphere's normal within {NORMAL_DEG:g} deg on every ball",
              all(x["normal_max_error_deg"] < NORMAL_DEG for x in rows),
              normal_deg={x["size"]: x["normal_max_error_deg"] for x in rows}),
    ]


def plot(r, path):
    """
    Plot a 3-D view of the three balls (a meridian and the equator) with the paths and patterns.

    And the pattern's distance from each surface over time.
    """
    plt = pyplot()
    fig = plt.figure(figsize=(12, 5.4), dpi=90)
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    a = np.linspace(0, 2 * np.pi, 200)
    colours = ("tab:blue", "tab:green", "tab:purple")
    for x, colour in zip(r["rows"], colours):
        k = x["size"]
        c = TOP - np.array([0.0, 0.0, k * RADIUS_M])
        R = k * RADIUS_M
        ax.plot(c[0] + R * np.cos(a), 0 * a, c[2] + R * np.sin(a), color=colour, lw=0.8, alpha=0.5)
        ax.plot(c[0] + R * np.cos(a), c[1] + R * np.sin(a), c[2] + 0 * a, color=colour, lw=0.8, alpha=0.3)
        s = r["series"][k]
        ax.plot(*s["follower"][:, :3].T, color="tab:red", lw=0.6)
        ax.plot(*s["leader"][:, :3].T, color=colour, lw=2, label=f"{k}x ball: path (leader)")
    equal_3d(ax, *(r["series"][k]["leader"] for k in SIZES))
    ax.view_init(elev=20, azim=-60)
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.tick_params(labelsize=7)
    ax.legend(fontsize=7, loc="upper left")
    ax.set_title("one model, only the leader's goal at 1x, 2x, 3x (red: the pattern)", fontsize=9)
    ax = fig.add_subplot(1, 2, 2)
    for x, colour in zip(r["rows"], colours):
        k = x["size"]
        c = TOP - np.array([0.0, 0.0, k * RADIUS_M])
        d = metrics.sphere_distance(r["series"][k]["follower"], c, k * RADIUS_M)
        ax.plot(r["t"], 1e3 * d, color=colour, lw=0.8, label=f"{k}x: max {mm(x['pattern_max_distance_m'])} mm")
        ax.axhline(1e3 * x["flat_pattern_bound_m"], color=colour, ls="--", lw=1)
    ax.set_xlabel("t [s]")
    ax.set_ylabel("pattern's distance from the surface [mm]")
    ax.set_title("distance from each sphere (dashed: a flat pattern's r^2/2R)", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.suptitle("Balls of three sizes (Figs. 1, 9): the pattern carried along the ball's surface", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute, draw ``balls.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    rows = [[f"{x['size']}x", mm(x["radius_m"], 0), mm(x["pattern_max_distance_m"]), mm(x["flat_pattern_bound_m"]),
             mm(x["centre_max_distance_m"]), num(x["normal_max_error_deg"])] for x in r["rows"]]
    cols = ["ball", "radius [mm]", "pattern max distance [mm]", "flat pattern r^2/2R [mm]",
            "centre max distance [mm]", "normal max error [deg]"]
    headline = ("pattern within " + ", ".join(f"{mm(x['pattern_max_distance_m'], 1)}" for x in r["rows"])
                + " mm of the 1x, 2x, 3x spheres; normal within "
                + num(max(x["normal_max_error_deg"] for x in r["rows"]), 1) + " deg")
    return row(sys.modules[__name__], headline, claims(r), cols, rows, {"rows": r["rows"], "learn": r["report"]})
