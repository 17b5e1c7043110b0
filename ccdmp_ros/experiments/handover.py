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
Experiment 1, the paper's Fig. 4: a handover in five situations, CCDMP against two DMPs.

One generated demonstration (the partner's hand still, the robot's hand on a minimum-jerk path
to the handover pose in front of the palm, :data:`ccdmp_ros.demo.HANDOVER_OFFSET`) teaches
four models:

* the CCDMP (``learn_ccdmp("discrete-discrete", ...)``: the follower's primitive in the hand's
  frame) with the follower's default scaling ``"approach"``,
* the same CCDMP with ``follower_scaling="rotation"`` ("CCDMP, rotation scaling"),
* the moving-goal DMP of Eq. 10 (:meth:`~ccdmp_ros.core.baseline.MovingGoalDMP.fit`),
* the paper's *original* DMP (:class:`~ccdmp_ros.core.baseline.OriginalDMP`: force scaled by
  ``(g - y0)``, the goal simply moved, no goal-velocity term).

Both DMPs get the same information as the CCDMP: their goal is the hand's current pose composed
with the demonstrated handover offset. They are fitted from the CCDMP's own resampled
demonstration with the same derivative treatment as the core's discrete primitives (rest held
at both ends, the same smoothing window), so that the comparison measures the formulations,
not the fits.

The paper's criteria: (1) reach the goal, (2) stay close to the desired path, a minimum-jerk
path from the new start to the goal (:func:`~ccdmp_ros.experiments.metrics.desired_handover_path`).

The cases (3.5 s each): (1) the hand still at a new place; (2) the hand moving there on its own
minimum-jerk timing (1.5 s from t = 0.3 s, while the robot's takes 2 s); (3) as 2, to another
place, the robot starting elsewhere; (4) partner and robot exchange sides (the partner turned
round to face the robot) while the hand moves; (5) a fast partner, 0.4 m/s sideways and swaying
5 cm at 0.5 Hz, never stopping; (5b) the same without the sway, because a goal moving at
constant velocity is exactly what Eq. 10's goal-velocity term tracks.

No single follower scaling serves both the docking side (Fig. 5) and the paper's criterion 2
from a start in a direction the demonstration did not come from, so both are run:

* ``"rotation"`` maps the demonstrated start->goal vector onto the new one for the whole
  motion. With a straight demonstration and a still goal that draws the desired path exactly,
  as both DMPs do (case 1 is then a tie by construction of the criterion, not "closer"), but
  the robot arrives from wherever it started, not from the demonstrated side of the palm.
* ``"approach"`` (the default) fades that rotation out over the first 30 % of the motion: the
  robot sets off towards the goal and arrives along the demonstrated direction in the hand's
  frame. From a start in another direction (cases 1 and 3) that turn is a detour from the
  straight desired path, so its RMSE is larger there: the result line and the claims say where
  it ties or loses, with the numbers.

Also measured, for the two CCDMPs: the approach angle in the hand's frame (the definition of
Fig. 5, :func:`~ccdmp_ros.experiments.metrics.approach_direction`), which is what the
``"approach"`` scaling keeps.
"""
from pathlib import Path
import sys

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.baseline import MovingGoalDMP, OriginalDMP
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.poses import compose, to_frame
from ccdmp_ros.demo.scenario import HANDOVER_OFFSET
from ccdmp_ros.experiments import demos, metrics
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "handover"
TITLE = "Handover in five situations"
PAPER = "Fig. 4"
FIGURE = "handover.png"

DEMO_S = 2.0
RUN_S = 3.5
DT = 0.01
HAND = np.array([0.80, 0.05, 1.00])
HAND_YAW = np.pi               # palm normal (the hand's x axis) towards the robot, -x
ROBOT_START = np.array([0.30, -0.25, 0.80])
ROBOT_START_YAW = -0.5
METHODS = ("ccdmp", "ccdmp_rotation", "eq10", "original")
#: The CCDMP variants and their follower scalings ("ccdmp": the default).
CCDMPS = {"ccdmp": "approach", "ccdmp_rotation": "rotation"}
BASELINES = ("eq10", "original")
LABELS = {"ccdmp": "CCDMP", "ccdmp_rotation": "CCDMP, rotation scaling", "eq10": "Eq. 10 DMP",
          "original": "original DMP"}


def demonstration():
    """Generate the demonstration: ``(t, hand poses)``, ``(t, robot poses)`` (uneven, noisy)."""
    hand_q = demos.yaw_quat(HAND_YAW)
    goal = compose(np.r_[HAND, hand_q], HANDOVER_OFFSET)

    def hand(t):
        return demos.poses(np.tile(HAND, (len(t), 1)), hand_q)

    def robot(t):
        s = demos.min_jerk(t / DEMO_S)
        q = quat.slerp(s, np.array([0.0, 1.0]), np.vstack([demos.yaw_quat(ROBOT_START_YAW), goal[3:]]))
        return np.hstack([demos.min_jerk_path(t, ROBOT_START, goal[:3], DEMO_S), q])

    g = demos.rng(1)
    t = demos.uneven_times(DEMO_S, g)
    return (t, demos.noisy(hand(t), g)), (t, demos.noisy(robot(t), g))


def fit_baselines(model, n_basis=30):
    """Return the Eq. 10 and original DMPs from the CCDMP's resampled demonstration (see the docstring)."""
    d = model.demonstration
    t, y, lead = d["t"], d["follower"][:, :3], d["leader"]
    return {"eq10": MovingGoalDMP.fit(t, y, lead, n_basis=n_basis),
            "original": OriginalDMP.fit(t, y, lead, n_basis=n_basis)}


def learn(**options):
    """
    Return the CCDMP and both DMPs from one demonstration: ``(ccdmp, report, baselines)``.

    ``options`` go to ``learn_ccdmp`` (e.g. ``follower_scaling="rotation"``).
    """
    hand, robot = demonstration()
    model, report = learn_ccdmp("discrete-discrete", robot, leader=hand, n_basis=30, **options)
    return model, report, fit_baselines(model)


def learn_variants(demo=None, n_basis=30):
    """
    Both CCDMPs of :data:`CCDMPS` from one demonstration (``(leader, follower)``, default :func:`demonstration`).

    ``({key: model}, report of the default one)``.
    """
    hand, robot = demonstration() if demo is None else demo
    models, report = {}, None
    for key, scaling in CCDMPS.items():
        models[key], rep = learn_ccdmp("discrete-discrete", robot, leader=hand, n_basis=n_basis,
                                       follower_scaling=scaling)
        report = rep if report is None else report
    return models, report


def _hand_path(t, a, b, t0=0.3, duration=1.5, yaw=HAND_YAW):
    """Return the partner's hand moving from ``a`` to ``b`` on its own minimum-jerk timing."""
    return demos.poses(demos.min_jerk_path(t, a, b, duration, t0), demos.yaw_quat(yaw))


def cases(t):
    """Return the paper's five situations (and a sixth, see the text): (key, label, robot start, hand)."""
    new = np.array([0.70, 0.30, 1.12])
    q = demos.yaw_quat(HAND_YAW)
    fast = HAND + np.outer(t, [0.0, 0.4, 0.0])
    sway = np.outer(0.05 * np.sin(np.pi * t), [0.0, 0.0, 1.0])
    return [
        ("static", "1 new static goal", ROBOT_START, demos.poses(np.tile(new, (len(t), 1)), q)),
        ("moving", "2 moving goal", ROBOT_START, _hand_path(t, HAND, new)),
        ("new_start", "3 new start, moving goal", np.array([0.40, 0.15, 0.70]),
         _hand_path(t, HAND, np.array([0.75, -0.20, 1.05]))),
        ("exchanged", "4 exchanged positions", np.array([0.95, 0.25, 0.85]),
         _hand_path(t, np.array([0.45, -0.05, 1.00]), np.array([0.45, 0.10, 1.05]), yaw=0.0)),
        ("fast", "5 fast partner (0.4 m/s, swaying)", ROBOT_START, demos.poses(fast + sway, q)),
        ("fast_steady", "5b fast partner, constant velocity", ROBOT_START, demos.poses(fast, q)),
    ]


def run_case(models, baselines, t, start, hand):
    """Follower positions of the four methods (``models``: the CCDMPs by key), the goals and the desired path."""
    paths = {}
    for key, model in models.items():
        q0 = model.demonstration["follower"][0, 3:]
        cc, _, _ = model.rollout(t, leader_poses=hand, follower_start=np.r_[start, q0])
        paths[key] = cc[:, :3]
    for key, b in baselines.items():
        paths[key] = b.rollout(t, hand, start=start)
    goals = baselines["eq10"].goals(hand)
    duration = next(iter(models.values())).levels[-1].duration
    desired = metrics.desired_handover_path(t, start, goals, duration)
    return paths, goals, desired


def demonstrated_approach(model):
    """``(local goal, demonstrated start-goal distance, approach direction)`` in the hand's frame."""
    d = model.demonstration
    local = to_frame(d["leader"], d["follower"])[:, :3]
    goal = HANDOVER_OFFSET[:3]
    dist = float(np.linalg.norm(local[0] - goal))
    return goal, dist, metrics.approach_direction(local, goal, dist)


def measure(t, path, goals, desired, hand=None, approach=None):
    """
    Return the paper's two criteria for one run: RMSE to the desired path, reaching the goal.

    With ``hand`` and ``approach`` (:func:`demonstrated_approach`) also the approach angle.
    """
    d = metrics.distances(path, goals)
    out = {"rmse_m": metrics.rmse(path, desired), "final_distance_m": float(d[-1]),
           "time_within_1cm_s": metrics.time_within(t, d)}
    if approach is not None:
        goal, dist, direction = approach
        local = to_frame(hand, demos.poses(path))[:, :3]
        out["approach_angle_deg"] = metrics.angle_deg(metrics.approach_direction(local, goal, dist), direction)
    return out


def compute():
    """All cases: ``{"report", "cases": {key: {"label", method: measures}}, "series"}``."""
    models, report = learn_variants()
    default = models["ccdmp"]
    baselines = fit_baselines(default)
    approach = demonstrated_approach(default)
    t = np.arange(int(round(RUN_S / DT)) + 1) * DT
    out = {"report": report, "cases": {}, "series": {}}
    for key, label, start, hand in cases(t):
        paths, goals, desired = run_case(models, baselines, t, start, hand)
        out["cases"][key] = {"label": label, **{m: measure(t, paths[m], goals, desired, hand, approach)
                                                for m in METHODS}}
        out["series"][key] = {"t": t, "paths": paths, "goals": goals, "desired": desired, "hand": hand}
    out["demo"] = default.demonstration
    out["demo_duration_s"] = default.levels[-1].duration
    out["follower_scaling"] = {k: m.levels[-1].primitive.primitive.scaling_mode for k, m in models.items()}
    return out


TIE_M = 2e-3          # RMSEs closer than this to each other: a tie
BETTER = 0.85         # "closer to the desired path": at most this share of the other's RMSE
REACH_M = 1e-3
TRAIL_M = 5e-3
SIDE_DEG = 10.0       # "arrives along the demonstrated direction" (hand frame)
OFF_DEG = 15.0        # "arrives off the demonstrated side"
FIRST_FOUR = ("static", "moving", "new_start", "exchanged")
MOVING = FIRST_FOUR[1:]
NUMBER = {k: i + 1 for i, k in enumerate(FIRST_FOUR)}
OTHER_DIRECTION = ("static", "new_start")  # new starts in another direction from the hand


def verdict(a, b):
    """
    Return the verdict on RMSE ``a`` against ``b``: ``"closer"``, ``"loses"`` or ``"tie"``.

    ``"closer"``: at most :data:`BETTER` of ``b``; ``"loses"``: ``b`` at most :data:`BETTER` of
    ``a``; else (or within :data:`TIE_M`) ``"tie"``.
    """
    if abs(a - b) < TIE_M:
        return "tie"
    if a <= BETTER * b:
        return "closer"
    return "loses" if b <= BETTER * a else "tie"


def verdicts(cases):
    """``{ccdmp: {baseline: {case: verdict}}}`` for the first four cases."""
    return {m: {b: {k: verdict(cases[k][m]["rmse_m"], cases[k][b]["rmse_m"]) for k in FIRST_FOUR}
                for b in BASELINES} for m in CCDMPS}


def _tie_then_closer(v):
    return v["static"] == "tie" and all(v[k] == "closer" for k in MOVING)


def _tie_text():
    return f"a tie (RMSEs within {mm(TIE_M, 0)} mm: the straight desired path is what any start->goal mapping draws)"


def _path_claims(c, v):
    """Criterion 2 (RMSE to the desired path): both CCDMPs against both DMPs, cases 1-4."""
    better = f"RMSE to the desired path at most {100 * BETTER:.0f} % of"
    rmse = {k: {m: c[k][m]["rmse_m"] for m in METHODS} for k in FIRST_FOUR}
    return [
        claim("Fig. 4: CCDMP (approach scaling, the default) is closer to the desired path than the original DMP "
              f"in the first four cases ({better} the original DMP's)",
              all(x == "closer" for x in v["ccdmp"]["original"].values()),
              verdict=v["ccdmp"]["original"], rmse_m=rmse),
        claim(f"the same for CCDMP, rotation scaling: closer than the original DMP in cases 2-4, case 1 {_tie_text()}",
              _tie_then_closer(v["ccdmp_rotation"]["original"]), verdict=v["ccdmp_rotation"]["original"]),
        claim("beyond the paper: CCDMP (approach scaling) is closer than the Eq. 10 DMP in the moving-goal cases 2-4 "
              f"({better} Eq. 10's)", all(v["ccdmp"]["eq10"][k] == "closer" for k in MOVING),
              verdict=v["ccdmp"]["eq10"]),
        claim("beyond the paper: CCDMP, rotation scaling, is closer than the Eq. 10 DMP in cases 2-4, "
              f"case 1 {_tie_text()}",
              _tie_then_closer(v["ccdmp_rotation"]["eq10"]), verdict=v["ccdmp_rotation"]["eq10"]),
    ]


def _settles(x, late):
    """Within 1 cm from ``t <= late`` on, and within :data:`REACH_M` at the end."""
    return x["time_within_1cm_s"] is not None and x["time_within_1cm_s"] <= late and x["final_distance_m"] < REACH_M


def _reach_claim(c, late):
    """Criterion 1 for both CCDMPs in every case."""
    cc = {(m, k): c[k][m] for m in CCDMPS for k in c}
    return claim(f"criterion 1: both CCDMPs end within {mm(REACH_M, 0)} mm of the goal and stay within 1 cm from "
                 f"t <= {late:g} s (the demonstrated duration) in every case",
                 all(_settles(x, late) for x in cc.values()),
                 final_m={f"{m} {k}": x["final_distance_m"] for (m, k), x in cc.items()},
                 within_s={f"{m} {k}": x["time_within_1cm_s"] for (m, k), x in cc.items()})


def _fast_claims(c, late):
    """Return the claims on the fast partner: the CCDMPs follow it, the DMPs do not (Eq. 10 at constant speed)."""
    fast, steady = c["fast"], c["fast_steady"]
    return [
        claim(f"Fig. 4, last case: both CCDMPs reach the fast partner early (within 1 cm from t <= {late:g} s of "
              f"{RUN_S:g} s) and follow it (end within {mm(REACH_M, 0)} mm); the original DMP never stays within "
              "1 cm", fast["original"]["time_within_1cm_s"] is None and all(_settles(fast[m], late) for m in CCDMPS),
              within_s={m: fast[m]["time_within_1cm_s"] for m in METHODS},
              final_m={m: fast[m]["final_distance_m"] for m in METHODS}),
        claim(f"fast swaying partner: the Eq. 10 DMP trails it by more than {mm(TRAIL_M, 0)} mm at the end",
              fast["eq10"]["final_distance_m"] > TRAIL_M, eq10_final_m=fast["eq10"]["final_distance_m"]),
        claim(f"fast partner at constant velocity: the Eq. 10 DMP ends within {mm(REACH_M, 0)} mm too (its "
              "goal-velocity term tracks a ramp): CCDMP ties", steady["eq10"]["final_distance_m"] < REACH_M,
              eq10_final_m=steady["eq10"]["final_distance_m"]),
    ]


def _side_claim(c):
    """Return the claim on the trade-off between the two follower scalings: the side the robot arrives from."""
    side = {m: {k: c[k][m]["approach_angle_deg"] for k in c} for m in CCDMPS}
    keeps = all(x is not None and x <= SIDE_DEG for x in side["ccdmp"].values())
    loses = all((side["ccdmp_rotation"][k] or 0.0) > OFF_DEG for k in OTHER_DIRECTION)
    return claim(f"the trade-off: CCDMP arrives within {SIDE_DEG:g} deg of the demonstrated direction in the hand's "
                 f"frame in every case; the rotation scaling arrives more than {OFF_DEG:g} deg off from a start in "
                 "another direction (cases 1 and 3)", keeps and loses, approach_deg=side)


def claims(r):
    """
    Return the paper's statements about Fig.

    4, judged on the numbers (criteria in the text), for both CCDMPs, and the trade-off between them.
    """
    c = r["cases"]
    late = r["demo_duration_s"]
    return [*_path_claims(c, verdicts(c)), _reach_claim(c, late), *_fast_claims(c, late), _side_claim(c)]


COLOURS = {"ccdmp": "tab:red", "ccdmp_rotation": "tab:orange", "eq10": "tab:purple", "original": "tab:blue"}
STYLES = {"ccdmp": ":", "ccdmp_rotation": "--", "eq10": ":", "original": ":"}


def plot(r, path):
    """One panel per case, top view (x-y): goal, desired path, the four methods."""
    fig, axes = figure(2, 3, (13.5, 8.6))
    demo = r["demo"]["follower"]
    short = {"ccdmp": "CCDMP", "ccdmp_rotation": "rotation", "eq10": "Eq. 10", "original": "original"}
    for ax, (key, s) in zip(axes.ravel(), r["series"].items()):
        ax.plot(demo[:, 0], demo[:, 1], color="k", lw=1, label="demonstration")
        ax.plot(s["goals"][:, 0], s["goals"][:, 1], color="tab:green", lw=3, alpha=0.5, label="goal (moving)")
        ax.plot(s["desired"][:, 0], s["desired"][:, 1], color="c", lw=2, label="desired (min-jerk)")
        for m in METHODS:
            ax.plot(s["paths"][m][:, 0], s["paths"][m][:, 1], ls=STYLES[m], lw=2, color=COLOURS[m], label=LABELS[m])
        ax.plot(*s["paths"]["ccdmp"][0, :2], "ko", ms=4)
        c = r["cases"][key]
        ax.set_title(f"{c['label']}\nRMSE [mm]: " + ", ".join(f"{short[m]} {mm(c[m]['rmse_m'], 1)}"
                                                              for m in METHODS), fontsize=8)
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
    axes[0, 0].legend(fontsize=7, loc="lower right")
    fig.suptitle("Handover (Fig. 4), top view: CCDMP (approach scaling, the default), CCDMP with rotation "
                 "scaling, the Eq. 10 and the original DMP; dot: the robot's start", fontsize=10)
    save(fig, path)


def _time(v):
    return "never" if v is None else num(v)


def _phrase(v):
    """Verdicts by case as text: "closer in 2, 4; loses in 1, 3"."""
    parts = []
    for word in ("closer", "tie", "loses"):
        ks = [str(NUMBER[k]) for k in FIRST_FOUR if v[k] == word]
        if ks:
            parts.append(f"{'ties' if word == 'tie' else word} in {', '.join(ks)}")
    return "; ".join(parts)


def _table(c):
    """Columns and rows of the results table: one row per case."""
    rows = [[v["label"]] + [mm(v[m]["rmse_m"]) for m in METHODS] + [mm(v[m]["final_distance_m"]) for m in METHODS]
            + [_time(v[m]["time_within_1cm_s"]) for m in METHODS] + [num(v[m]["approach_angle_deg"], 1) for m in CCDMPS]
            for v in c.values()]
    cols = (["case"] + [f"RMSE {LABELS[m]} [mm]" for m in METHODS] + [f"final {LABELS[m]} [mm]" for m in METHODS]
            + [f"within 1 cm {LABELS[m]} [s]" for m in METHODS]
            + [f"approach angle {LABELS[m]} [deg]" for m in CCDMPS])
    return cols, rows


def headline(c, v):
    """Return the one-paragraph result of the results page."""
    def quad(key):
        return " / ".join(mm(c[key][m]["rmse_m"], 1) for m in METHODS)

    def against(m):
        return f"vs the original DMP: {_phrase(v[m]['original'])}; vs Eq. 10: {_phrase(v[m]['eq10'])}"

    side = {m: max(c[k][m]["approach_angle_deg"] or 180.0 for k in c) for m in CCDMPS}
    fast = c["fast"]
    return (f"RMSE to the desired path, CCDMP / CCDMP rotation scaling / Eq. 10 / original [mm]: 1 static goal "
            f"{quad('static')}, 2 moving goal {quad('moving')}, 3 new start {quad('new_start')}, 4 exchanged "
            f"{quad('exchanged')}. CCDMP (approach scaling, the default) {against('ccdmp')}. CCDMP, rotation "
            f"scaling, {against('ccdmp_rotation')}. Arrival off the demonstrated direction in the hand's frame, "
            f"worst case: CCDMP {num(side['ccdmp'], 1)} deg, rotation scaling {num(side['ccdmp_rotation'], 1)} "
            f"deg. Fast partner: both CCDMPs within 1 cm from "
            f"{_time(max(fast[m]['time_within_1cm_s'] or np.inf for m in CCDMPS))} s and end "
            f"{mm(max(fast[m]['final_distance_m'] for m in CCDMPS), 1)} mm off; Eq. 10 ends "
            f"{mm(fast['eq10']['final_distance_m'], 1)} mm behind, the original DMP "
            f"{mm(fast['original']['final_distance_m'], 0)} mm")


def run(out_dir):
    """Compute, draw ``handover.png``, return the result row."""
    r = compute()
    plot(r, Path(out_dir) / FIGURE)
    c = r["cases"]
    v = verdicts(c)
    cols, rows = _table(c)
    return row(sys.modules[__name__], headline(c, v), claims(r), cols, rows,
               {"cases": c, "verdicts": v, "learn": r["report"], "follower_scaling": r["follower_scaling"]})
