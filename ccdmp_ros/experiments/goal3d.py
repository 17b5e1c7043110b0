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
Experiment 3, the paper's Fig. 2: a goal changed in 3-D.

The demonstration (generated) is a point-to-point motion (mostly along x, a little along y and
z, so that every axis has a scale) with a bump of 8 cm perpendicular to it, upwards. New goals
lie elsewhere in 3-D. Three ways to generalise it:

* **per-axis** scaling ``S = diag((g' - y0') / (g - y0))`` (the classic DMP: an axis the
  demonstration did not move along keeps ``S = 1``, a goal of the other sign mirrors);
* the **frame-independent** scaling of the core (``"rotation"``: the minimal rotation of the
  demonstrated start->goal vector onto the new one, times the ratio of lengths);
* the paper's **start-as-leader** construction: a CCDMP whose leader is a still frame at the
  start, turned so that its orientation and the follower's local goal form the polar
  coordinates of the new goal (learned with ``learn_ccdmp``; the follower's local goal moved
  with ``PosePrimitive.set_goal_position``).

Measured: the shape error in chord coordinates (:func:`~ccdmp_ros.experiments.metrics.shape_error`,
0 for the demonstration moved, turned and scaled) and the final distance to the new goal.
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.learning import learn_ccdmp, smoothing_window
from ccdmp_ros.core.trajectory import derivatives
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, equal_3d, mm, num, pyplot, row, save

NAME = "goal3d"
TITLE = "A goal changed in 3-D"
PAPER = "Fig. 2"
FIGURE = "goal3d.png"

DEMO_S = 2.0
START = np.array([0.40, -0.20, 0.90])
DEMO_GOAL = START + np.array([0.30, 0.10, 0.06])
BUMP_M = 0.08
NEW_GOALS = {"up and sideways": START + np.array([0.15, 0.20, 0.15]),
             "behind": START + np.array([-0.25, 0.05, 0.05]),
             "straight up": START + np.array([0.0, 0.0, 0.30])}
METHODS = ("per_axis", "rotation", "start_leader")
LABELS = {"per_axis": "per-axis DMP", "rotation": "frame-independent DMP",
          "start_leader": "start as leader (CCDMP)"}


def demonstration():
    """Generate the demonstration ``(t, poses)``: a bump upwards, perpendicular to the chord."""
    u = (DEMO_GOAL - START) / np.linalg.norm(DEMO_GOAL - START)
    up = np.array([0.0, 0.0, 1.0]) - u[2] * u
    up /= np.linalg.norm(up)

    def path(t):
        s = demos.min_jerk(t / DEMO_S)
        p = START + s[:, None] * (DEMO_GOAL - START) + np.outer(BUMP_M * np.sin(np.pi * s), up)
        return demos.poses(p)
    return demos.sampled(DEMO_S, path, 3)


def _dmp(t, y, scaling):
    dy, ddy = derivatives(y, float(t[1] - t[0]), smoothing_window(len(t)), hold_ends=True)
    return DiscreteDMP.fit(t, y, dy, ddy, n_basis=30, scaling=scaling)


def start_leader_rollout(model, t, start, goal):
    """Return the paper's construction: the leader at ``start``, turned onto the new direction."""
    fol = model.levels[-1].primitive
    a = fol.primitive.demo_goal[:3] - fol.primitive.demo_start[:3]
    b = goal - start
    R = quat.rotation_between(a, b)
    q = quat_from_matrix(R)
    leader = np.r_[start, q]
    fol.set_goal_position(np.linalg.norm(b) / np.linalg.norm(a) * fol.primitive.demo_goal[:3])
    try:
        y, _, _ = model.rollout(t, leader_poses=np.tile(leader, (t.size, 1)),
                                follower_start=np.r_[start, q])
    finally:
        fol.set_goal_position(fol.primitive.demo_goal[:3])
    return y[:, :3]


def quat_from_matrix(R):
    """Return the unit quaternion (x, y, z, w) of a rotation matrix (3, 3) (the rotation vector's exp)."""
    angle = np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0))
    if angle < 1e-12:
        return np.array([0.0, 0.0, 0.0, 1.0])
    if np.pi - angle < 1e-6:
        # a half turn: the axis is the eigenvector of eigenvalue 1
        w, v = np.linalg.eigh((R + R.T) / 2.0)
        return quat.exp(np.pi * v[:, -1])
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]]) / (2.0 * np.sin(angle))
    return quat.exp(angle * axis)


def compute():
    """Per new goal and method: shape error (fraction of the chord) and final distance (m)."""
    t_raw, poses = demonstration()
    leader = (t_raw, demos.noisy(demos.poses(np.tile(START, (t_raw.size, 1))), demos.rng(30)))
    model, report = learn_ccdmp("discrete-discrete", (t_raw, poses), leader=leader, n_basis=30)
    t = model.demonstration["t"]
    demo = model.demonstration["follower"][:, :3]
    dmps = {"per_axis": _dmp(t, demo, "per-axis"), "rotation": _dmp(t, demo, "rotation")}
    t_run = np.linspace(0.0, 1.5 * DEMO_S, int(1.5 * (len(t) - 1)) + 1)
    end = len(t)  # the demonstrated duration: the shape is compared over it
    rows, series = [], {}
    for name, goal in NEW_GOALS.items():
        paths = {}
        for key, d in dmps.items():
            d.reset(0.0, START)
            d.set_goal(goal)
            paths[key], _ = d.rollout(t_run)
        paths["start_leader"] = start_leader_rollout(model, t_run, START, goal)
        row = {"goal": name}
        for m in METHODS:
            row[m] = {"shape_error": metrics.shape_error(paths[m][:end], demo),
                      "final_distance_m": float(np.linalg.norm(paths[m][-1] - goal))}
        row["leader_vs_rotation_max_m"] = float(np.max(metrics.distances(paths["start_leader"], paths["rotation"])))
        rows.append(row)
        series[name] = {"paths": paths, "goal": goal}
    return {"report": report, "rows": rows, "series": series, "demo": demo, "t": t_run}


SHAPE_OK = 0.01       # shape error below 1 % of the chord: the demonstration's shape kept
SHAPE_BAD = 0.05      # above 5 %: visibly another shape
AGREE_M = 3e-3
REACH_M = 1e-3


def claims(r):
    """Fig. 2's statement, judged on the numbers."""
    rows = r["rows"]
    shape = {m: {x["goal"]: x[m]["shape_error"] for x in rows} for m in METHODS}
    return [
        claim(f"the start-as-leader construction and the frame-independent scaling keep the shape (error below "
              f"{100 * SHAPE_OK:g} % of the chord) for every new goal",
              all(v < SHAPE_OK for m in ("rotation", "start_leader") for v in shape[m].values()),
              shape_error={m: shape[m] for m in ("rotation", "start_leader")}),
        claim(f"the two agree: paths within {mm(AGREE_M, 0)} mm of each other (the scaling is the construction "
              "in one matrix; they differ by their fits)", all(x["leader_vs_rotation_max_m"] < AGREE_M for x in rows),
              max_m={x["goal"]: x["leader_vs_rotation_max_m"] for x in rows}),
        claim(f"per-axis scaling changes the shape (error above {100 * SHAPE_BAD:g} % of the chord) for at least "
              "two of the three goals", sum(v > SHAPE_BAD for v in shape["per_axis"].values()) >= 2,
              shape_error=shape["per_axis"]),
        claim(f"the frame-independent scaling and the construction end within {mm(REACH_M, 0)} mm of the new goal",
              all(x[m]["final_distance_m"] < REACH_M for x in rows for m in ("rotation", "start_leader")),
              final_m={m: {x["goal"]: x[m]["final_distance_m"] for x in rows} for m in METHODS}),
    ]


def plot(r, path):
    """3-D views: the demonstration and, per new goal, the three generalisations."""
    plt = pyplot()
    fig = plt.figure(figsize=(13.5, 5.6), dpi=90)
    colours = {"per_axis": "tab:blue", "rotation": "tab:green", "start_leader": "tab:red"}
    styles = {"per_axis": "-", "rotation": "-", "start_leader": ":"}
    for i, (name, s) in enumerate(r["series"].items()):
        ax = fig.add_subplot(1, len(r["series"]), i + 1, projection="3d")
        d = r["demo"]
        ax.plot(d[:, 0], d[:, 1], d[:, 2], color="k", lw=1, label="demonstration")
        for m in METHODS:
            p = s["paths"][m]
            ax.plot(p[:, 0], p[:, 1], p[:, 2], styles[m], color=colours[m], lw=2, label=LABELS[m])
        ax.scatter(*s["goal"], color="k", marker="*", s=60)
        equal_3d(ax, d, *s["paths"].values())
        ax.set_box_aspect((1, 1, 1), zoom=0.85)  # room for the z label beside the next panel
        x = next(x for x in r["rows"] if x["goal"] == name)
        ax.set_title(f"goal {name}\nshape error: per-axis {100 * x['per_axis']['shape_error']:.1f} %, "
                     f"frame-indep. {100 * x['rotation']['shape_error']:.2f} %, leader "
                     f"{100 * x['start_leader']['shape_error']:.2f} %", fontsize=8)
        ax.set_xlabel("x [m]", labelpad=8)
        ax.set_ylabel("y [m]", labelpad=8)
        ax.set_zlabel("z [m]", labelpad=8)
        ax.tick_params(labelsize=7)
        if i == 0:
            ax.legend(fontsize=7, loc="upper left")
    fig.suptitle("A goal changed in 3-D (Fig. 2): per-axis scaling, frame-independent scaling, start as leader",
                 fontsize=10)
    fig.tight_layout(rect=(0.0, 0.02, 0.97, 0.93))
    save(fig, path, layout=False)


def run(out_dir):
    """Compute, draw ``goal3d.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    rows = [[x["goal"]] + [num(100 * x[m]["shape_error"]) for m in METHODS]
            + [mm(x[m]["final_distance_m"]) for m in METHODS]
            + [mm(x["leader_vs_rotation_max_m"])] for x in r["rows"]]
    cols = (["new goal"] + [f"shape error {LABELS[m]} [% of chord]" for m in METHODS]
            + [f"final {LABELS[m]} [mm]" for m in METHODS] + ["leader vs frame-indep. max [mm]"])
    worst = max(r["rows"], key=lambda x: x["per_axis"]["shape_error"])
    headline = (f"shape error (% of the chord): per-axis up to {num(100 * worst['per_axis']['shape_error'], 1)}, "
                f"frame-independent {num(100 * max(x['rotation']['shape_error'] for x in r['rows']))}, "
                f"start as leader {num(100 * max(x['start_leader']['shape_error'] for x in r['rows']))}; "
                "construction vs scaling at most "
                f"{mm(max(x['leader_vs_rotation_max_m'] for x in r['rows']), 1)} mm apart")
    return row(sys.modules[__name__], headline, claims(r), cols, rows, {"rows": r["rows"], "learn": r["report"]})
