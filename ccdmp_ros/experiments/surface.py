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
Experiment 5, the paper's Fig. 7 and the chain surface -> path -> pattern (Sec. IV-B).

Generated demonstration: a 40 x 30 cm rectangle (the surface, the leader) moves 30 cm and turns
(60 degrees about its normal, 30 degrees of tilt) while a circle of 4 cm at 0.8 Hz is wiped on
it. ``learn_ccdmp("discrete-periodic", follower, leader)`` learns the surface's motion and the
pattern in the surface's frame.

* **Fig. 7**: the model runs against a *new* surface motion (observed poses: another path, the
  other way round, a different tilt). The pattern is measured in the surface's frame against
  the demonstrated one: RMSE (time-aligned), radius, height above the surface.
* **Chain**: ``CCDMP([Level(surface), Level(path), Level(pattern)])`` with the learned surface
  motion, a path across the rectangle learned in the surface's frame (generated, 8 s) and the
  learned pattern. The follower is measured in the surface's frame against the same chain with
  the surface held still (the learned path and pattern alone: exact up to rounding) and against
  the demonstrated path and pattern (the fit), and in the path's frame against the pattern.
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import CCDMP, Level
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.poses import compose, to_frame
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, equal_3d, mm, pyplot, row, save

NAME = "surface"
TITLE = "A moving, turning surface and the three-level chain"
PAPER = "Fig. 7"
FIGURE = "surface.png"

DEMO_S = 8.0
FREQUENCY_HZ = 0.8
RADIUS_M = 0.04
CENTRE = np.array([0.05, 0.0, 0.0])
HALF_SIZE = np.array([0.20, 0.15])


def surface_motion(t, p0, p1, yaw, tilt, duration=DEMO_S):
    """
    Return surface poses (n, 7) moving, turning and tilting on a minimum-jerk profile.

    Min-jerk from ``p0`` to ``p1``, turning by ``yaw`` about its normal and tilting by ``tilt`` about its x axis (rad).
    """
    s = demos.min_jerk(np.asarray(t) / duration)
    q = quat.multiply(demos.yaw_quat(yaw * s), quat.exp(np.outer(tilt * s, [1.0, 0.0, 0.0])))
    return np.hstack([demos.min_jerk_path(t, p0, p1, duration), q])


def demo_surface(t):
    return surface_motion(t, np.array([0.50, 0.00, 0.80]), np.array([0.70, 0.20, 0.90]),
                          np.radians(60.0), np.radians(30.0))


def new_surface(t):
    """Return the run's surface motion, not in the demonstration."""
    return surface_motion(t, np.array([0.60, 0.25, 0.85]), np.array([0.45, -0.10, 1.00]),
                          np.radians(-45.0), np.radians(-40.0))


def pattern(t):
    """Return the demonstrated circle (n, 7) in the surface's frame (z = 0: on the surface)."""
    w = 2 * np.pi * FREQUENCY_HZ * np.asarray(t)
    p = CENTRE + RADIUS_M * np.stack([np.cos(w), np.sin(w), 0 * w], axis=1)
    return demos.poses(p)


def path_on_surface(t):
    """Return a path across the rectangle (n, 7) in the surface's frame, with a slight S."""
    s = demos.min_jerk(np.asarray(t) / DEMO_S)
    p = np.stack([-0.12 + 0.24 * s, -0.08 + 0.16 * s + 0.03 * np.sin(2 * np.pi * s), 0 * s], axis=1)
    return demos.poses(p)


def demonstration():
    """Generate ``(t, surface poses)``, ``(t, hand poses)`` (uneven stamps, noise)."""
    g = demos.rng(5)
    t = demos.uneven_times(DEMO_S, g)
    surface = demo_surface(t)
    return (t, demos.noisy(surface, g)), (t, demos.noisy(compose(surface, pattern(t)), g))


def pattern_measures(t, frame, follower):
    """Return the pattern seen from ``frame`` (n, 7) against the demonstrated circle."""
    local = to_frame(frame, follower)[:, :3]
    ref = pattern(t)[:, :3]
    radius = np.linalg.norm(local[:, :2] - local[:, :2].mean(axis=0), axis=1)
    return {"rmse_to_demo_m": metrics.rmse(local, ref), "radius_m": float(radius.mean()),
            "max_height_m": float(np.max(np.abs(local[:, 2]))),
            "on_rectangle": bool(np.all(np.abs(local[:, :2]) <= HALF_SIZE))}


def chain(model, t):
    """Return the three-level chain and its measures (see the module docstring)."""
    tp, pp = demos.sampled(DEMO_S, path_on_surface, 50)
    learned = learn_ccdmp("discrete-discrete", (tp, pp), leader=(tp, demos.poses(np.zeros((tp.size, 3)))))[0]
    path = learned.levels[-1].primitive
    surface, pat = model.levels[0].primitive, model.levels[-1].primitive
    three = CCDMP([Level(surface), Level(path), Level(pat)])
    follower, lead, levels = three.rollout(t)
    still = CCDMP([Level(None, observed=True, demo_duration=DEMO_S), Level(path), Level(pat)])
    alone, _, _ = still.rollout(t, leader_poses=demos.poses(np.zeros((t.size, 3))))
    seen = to_frame(lead, follower)[:, :3]
    demo_seen = compose(path_on_surface(t), pattern(t))[:, :3]
    return {"vs_learned_max_m": float(np.max(metrics.distances(seen, alone))),
            "vs_demo_rmse_m": metrics.rmse(seen, demo_seen),
            "max_height_m": float(np.max(np.abs(seen[:, 2]))),
            "in_path_frame": pattern_measures(t, levels[1], follower),
            "series": {"follower": follower, "surface": lead, "path": levels[1]}}


def compute():
    """Fig. 7 (new surface motion) and the chain; the numbers and the series for the figure."""
    surface_demo, hand_demo = demonstration()
    model, report = learn_ccdmp("discrete-periodic", hand_demo, leader=surface_demo, n_basis=30)
    t = model.demonstration["t"]
    moving = new_surface(t)
    follower, _, _ = model.rollout(t, leader_poses=moving)
    fig7 = pattern_measures(t, moving, follower)
    three = chain(model, t)
    return {"report": report, "fig7": fig7, "chain": {k: v for k, v in three.items() if k != "series"},
            "series": {"t": t, "surface": moving, "follower": follower, "chain": three["series"]},
            "radius_m": RADIUS_M}


PATTERN_M = 1e-3
RADIUS_TOL = 0.02
HEIGHT_M = 1e-3
EXACT_M = 1e-9
CHAIN_M = 2e-3


def claims(r):
    """Fig. 7 and the chain, judged on the numbers."""
    f, c = r["fig7"], r["chain"]
    return [
        claim(f"Fig. 7, a new surface motion: the pattern seen from the surface is within {mm(PATTERN_M, 0)} mm RMSE "
              f"of the demonstrated one, its radius within {100 * RADIUS_TOL:g} %, at most {mm(HEIGHT_M, 0)} mm off "
              "the surface and on the rectangle",
              f["rmse_to_demo_m"] < PATTERN_M and abs(f["radius_m"] / r["radius_m"] - 1) <= RADIUS_TOL
              and f["max_height_m"] < HEIGHT_M and f["on_rectangle"], **f),
        claim(f"chain surface -> path -> pattern: seen from the moving surface the follower is the learned path and "
              f"pattern (within {EXACT_M:g} m of the chain run with the surface still)",
              c["vs_learned_max_m"] < EXACT_M, vs_learned_max_m=c["vs_learned_max_m"]),
        claim(f"chain: within {mm(CHAIN_M, 0)} mm RMSE of the demonstrated path and pattern, at most "
              f"{mm(HEIGHT_M, 0)} mm off the surface; in the path's frame the pattern as in Fig. 7",
              c["vs_demo_rmse_m"] < CHAIN_M and c["max_height_m"] < HEIGHT_M
              and c["in_path_frame"]["rmse_to_demo_m"] < PATTERN_M,
              vs_demo_rmse_m=c["vs_demo_rmse_m"], max_height_m=c["max_height_m"]),
    ]


def _rectangles(ax, surface, every):
    corners = np.array([[1, 1, 0], [-1, 1, 0], [-1, -1, 0], [1, -1, 0], [1, 1, 0]]) * np.r_[HALF_SIZE, 0]
    for pose in surface[::every]:
        p = pose[:3] + quat.rotate(np.tile(pose[3:], (5, 1)), corners)
        ax.plot(p[:, 0], p[:, 1], p[:, 2], color="0.6", lw=0.8)


def _axis_labels(ax):
    ax.set_box_aspect((1, 1, 1), zoom=0.85)  # room for the z label beside the next panel
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_zlabel("z [m]")
    ax.tick_params(labelsize=7)


def plot(r, path):
    """Fig. 7 in 3-D, the pattern in the surface's frame, the chain in 3-D."""
    plt = pyplot()
    s = r["series"]
    fig = plt.figure(figsize=(13.5, 5.2), dpi=90)
    ax = fig.add_subplot(1, 3, 1, projection="3d")
    _rectangles(ax, s["surface"], 100)
    ax.plot(*s["follower"][:, :3].T, color="tab:red", lw=0.8, label="follower (global)")
    ax.plot(*s["surface"][:, :3].T, color="tab:blue", lw=2, label="surface origin")
    equal_3d(ax, s["surface"], s["follower"])
    ax.set_title("Fig. 7: a new motion of the surface", fontsize=9)
    _axis_labels(ax)
    ax.legend(fontsize=7)
    ax2 = fig.add_subplot(1, 3, 2)
    local = to_frame(s["surface"], s["follower"])
    ref = pattern(s["t"])
    ax2.plot(ref[:, 0], ref[:, 1], color="k", lw=3, alpha=0.3, label="demonstrated")
    ax2.plot(local[:, 0], local[:, 1], color="tab:red", lw=0.8, label="run, seen from the surface")
    ax2.set_aspect("equal")
    ax2.grid(alpha=0.3)
    ax2.legend(fontsize=7)
    ax2.set_title(f"pattern in the surface's frame: RMSE {mm(r['fig7']['rmse_to_demo_m'], 2)} mm", fontsize=9)
    ax2.set_xlabel("x [m]")
    ax2.set_ylabel("y [m]")
    ax3 = fig.add_subplot(1, 3, 3, projection="3d")
    ch = s["chain"]
    _rectangles(ax3, ch["surface"], 100)
    ax3.plot(*ch["follower"][:, :3].T, color="tab:red", lw=0.8, label="pattern")
    ax3.plot(*ch["path"][:, :3].T, color="tab:green", lw=2, label="path on the surface")
    equal_3d(ax3, ch["surface"], ch["follower"])
    ax3.set_title("chain surface -> path -> pattern", fontsize=9)
    _axis_labels(ax3)
    ax3.legend(fontsize=7)
    fig.suptitle("A moving, turning surface (Fig. 7) and the three-level chain", fontsize=10)
    save(fig, path)


def run(out_dir):
    """Compute, draw ``surface.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    f, c = r["fig7"], r["chain"]
    p = c["in_path_frame"]
    rows = [["Fig. 7, pattern seen from the surface", mm(f["rmse_to_demo_m"], 3), mm(f["radius_m"]),
             mm(f["max_height_m"], 3), "yes" if f["on_rectangle"] else "no", "-"],
            ["chain, pattern seen from the path", mm(p["rmse_to_demo_m"], 3), mm(p["radius_m"]),
             mm(p["max_height_m"], 3), "-", "-"],
            ["chain, path + pattern seen from the surface", mm(c["vs_demo_rmse_m"], 3), "-",
             mm(c["max_height_m"], 3), "-", f"{c['vs_learned_max_m']:.1e}"]]
    cols = ["measured", "RMSE to the demonstrated [mm]", "radius [mm]", "max height off the surface [mm]",
            "on the rectangle", "vs the learned, surface still [m]"]
    headline = (f"pattern seen from the moving surface: RMSE {mm(f['rmse_to_demo_m'], 2)} mm to the demonstrated, "
                f"radius {mm(f['radius_m'], 2)} mm (demonstrated {mm(r['radius_m'], 0)}); chain: "
                f"{mm(c['vs_demo_rmse_m'], 2)} mm")
    return row(sys.modules[__name__], headline, claims(r), cols, rows,
               {"fig7": f, "chain": c, "learn": r["report"]})
