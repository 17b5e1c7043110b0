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
Experiment 11: real human-human handovers, learned from motion capture and tested on held-out partners.

Two public recordings. **KTH** (Handovers@RPL, Khanna et al., MIT licence, installed with the
package): one baton handover, OptiTrack at 120 Hz, read as exported (``x,y,z,q0,q1,q2,q3``, no time
column, repeated frames). The leader is the baton, the follower the taker's right hand. There is
one demonstration, so its held-out partners are the recorded scene itself, replayed at 0.7, 1.0,
1.3 and 1.6 times its pace, moved 0.4 m and turned 40 degrees about the vertical (the taker's hand
moves with it: the truth of each partner). **Dynamic handovers** (Kim et al., ICRA 2025; no
licence stated, so never installed: given with ``--data DIR``, the folder of its
``motion_normal_*.pkl``): 900 handovers at 30 Hz in which the receiver walks up to a giver; the
leader is the object (OptiTrack position and quaternion), the follower the receiver's right hand (ZED
body-34 keypoint 15, position only; tracking jumps above 10 m/s dropped, gaps up to 0.2 s filled). A
seeded sample is split into demonstrations and held-out partners.

Each model is run with a held-out partner's leader observed and the follower starting where that
partner's receiver started. Measured: the follower's distance from the real receiver's hand at the
*handover moment* (where the receiver's hand comes closest to the object), and the path RMSE up to
it. Against: replaying the demonstrated hand path from the new start; a minimum-jerk line from the
start to the object's position at the handover moment, *told where and when* it happens (the bar);
the moving-goal DMP of Eq. 10. CCDMP variants: the defaults (the leader's full pose, the follower's
local motion to where it rests), the choices for a handed object (the leader's position only, the
local motion to where the hand comes closest to the object), its heading variant, each with the
time clock and the partner clock; learned from 1, 5 and 20 demonstrations. Also: the share of the
sample's demonstrations that learn into runnable models at the defaults (saved, loaded and rolled
out).
"""
from pathlib import Path
import sys
import tempfile

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.baseline import MovingGoalDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_frame import LeaderFrame
from ccdmp_ros.core.learning import closest_approach, learn_ccdmp_demonstrations
from ccdmp_ros.core.trajectory import resample_poses
from ccdmp_ros.experiments import demos
from ccdmp_ros.experiments.report import claim, figure, mm, num, row, save

NAME = "real_handovers"
TITLE = "Real human handovers: learned from motion capture, tested on held-out partners"
PAPER = "Sec. IV-A (handover), on public recordings"
FIGURE = "real_handovers.png"
#: ``run`` takes the dynamic dataset's folder (``ccdmp experiments --data DIR``).
TAKES_DATA = True

KTH_PACES = (0.7, 1.0, 1.3, 1.6)
KTH_SHIFT_M = np.array([0.4, -0.2, 0.0])
KTH_TURN_DEG = 40.0
#: The dynamic dataset: its rate, the receiver's right hand keypoint, the sample's size and seed.
DYNAMIC_RATE_HZ = 30.0
RIGHT_HAND = 15
SAMPLE = 160
SEED = 7
#: Demonstrations a model learns from, and how many models of each size are drawn.
DEMO_COUNTS = (1, 5, 20)
DRAWS = {1: 8, 5: 4, 20: 2}
#: Fastest a tracked hand may move between frames (m/s): faster is a tracking jump (the import's default; the
#: receivers' hands peak at about 3 m/s).
HAND_MAX_SPEED = 10.0
#: Longest tracking gap filled (s): 6 frames at 30 Hz (the body tracker loses the hand for a few frames).
MAX_GAP_S = 0.2
#: CCDMP variants: name -> (leader attachment, follower end, clock).
VARIANTS = {
    "defaults": ("pose", "rest", "time"),
    "defaults, partner clock": ("pose", "rest", "partner"),
    "position, closest": ("position", "closest", "time"),
    "position, closest, partner clock": ("position", "closest", "partner"),
    "heading, closest": ("heading", "closest", "time"),
}
#: The choices for a handed object, the variant the claims judge (and its method name in the results).
HANDED_VARIANT = "position, closest, partner clock"
HANDED_OBJECT = f"CCDMP {HANDED_VARIANT}"
#: Partners' pace relative to the model's (its follower duration over the partner's handover time), in bins.
PACE_BINS = {"slower": (0.7, 0.9), "alike": (0.9, 1.1), "faster": (1.1, 1.6)}
#: Goal speed limits (m/s) whose cost on real receivers is measured: the node's default and the handover config's.
SPEED_LIMITS = (2.0, 4.0)
#: How much better than the bar "clearly below it" is.
CLEARLY = 0.9


# --------------------------------------------------------------------------- recordings
def kth_recording():
    """Return the KTH handover: times (n,), baton poses (n, 7), taker's right hand (n, 7), and the import reports."""
    from ccdmp_ros.data import kth_handover_path
    from ccdmp_ros.io.recordings import ImportOptions, read_recording

    opts = ImportOptions(columns="-,x,y,z,q0,q1,q2,q3", rate_hz=120.0, clean=True)
    baton = read_recording(kth_handover_path("baton_pose_saved.csv"), opts)
    hand = read_recording(kth_handover_path("taker_RHand_pose_saved.csv"), opts)
    t0, t1 = max(baton.t[0], hand.t[0]), min(baton.t[-1], hand.t[-1])
    keep_b = (baton.t >= t0 - 1e-9) & (baton.t <= t1 + 1e-9)
    keep_h = (hand.t >= t0 - 1e-9) & (hand.t <= t1 + 1e-9)
    return baton.t[keep_b] - t0, baton.poses[keep_b], hand.poses[keep_h], {"baton": baton.report,
                                                                           "taker_hand": hand.report}


def dynamic_files(data):
    """Return the sample's ``motion_normal_*.pkl`` files of ``data`` (seeded), or [] without data."""
    if not data:
        return []
    folder = Path(data)
    files = sorted(folder.glob("motion_normal_*.pkl"), key=lambda p: int(p.stem.rsplit("_", 1)[-1]))
    if not files:
        raise CCDMPError(f"--data {data}: no motion_normal_*.pkl files (the dynamic handover dataset's "
                         "data/whole_motions folder)")
    rng = np.random.default_rng(SEED)
    pick = rng.choice(len(files), size=min(SAMPLE, len(files)), replace=False)
    return [files[i] for i in sorted(pick)]


def dynamic_motion(path):
    """Return one dynamic handover: times, object poses (n, 7), receiver's right hand (n, 7, position only)."""
    from ccdmp_ros.io.recordings import clean_samples, ImportOptions
    from ccdmp_ros.io.safe_pickle import load_numpy_pickle

    d = load_numpy_pickle(path)
    try:
        obj_p = np.asarray(d["pose_object"], dtype=float)
        obj_q = np.asarray(d["quat_object"], dtype=float)[:, [1, 2, 3, 0]]  # w first in the file
        hand_p = np.asarray(d["pose_receiver"], dtype=float)[:, RIGHT_HAND]
    except (KeyError, IndexError, TypeError, ValueError) as exc:
        raise CCDMPError(f"{path}: not a dynamic handover motion ({exc})") from exc
    t = np.arange(obj_p.shape[0]) / DYNAMIC_RATE_HZ
    opts = ImportOptions(max_speed_m_s=HAND_MAX_SPEED, max_gap_s=MAX_GAP_S)
    hand = clean_samples(t, np.hstack([hand_p, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))]), opts,
                         where=f"{path.name} hand", position_only=True)
    obj = clean_samples(t, np.hstack([obj_p, obj_q]), ImportOptions(max_gap_s=MAX_GAP_S), where=f"{path.name} object")
    t0, t1 = max(hand.t[0], obj.t[0]), min(hand.t[-1], obj.t[-1])
    kh = (hand.t >= t0 - 1e-9) & (hand.t <= t1 + 1e-9)
    ko = (obj.t >= t0 - 1e-9) & (obj.t <= t1 + 1e-9)
    return hand.t[kh] - t0, obj.poses[ko], hand.poses[kh]


def handover_moment(t, leader, follower):
    """Return the sample where the follower's hand comes closest to the leader (averaged over 0.1 s)."""
    return closest_approach(t, follower[:, :3] - leader[:, :3])


# --------------------------------------------------------------------------- partners and predictions
def kth_partners(t, leader, follower):
    """Return the KTH scene replayed at each pace, moved and turned: (pace, t, leader, follower) per partner."""
    turn = demos.yaw_quat(np.radians(KTH_TURN_DEG))
    center = leader[0, :3]
    out = []
    for pace in KTH_PACES:
        tp = np.arange(0.0, t[-1] / pace, 1.0 / 120.0)
        lp, fp = (resample_poses(t / pace, x, tp) for x in (leader, follower))
        moved = []
        for x in (lp, fp):
            y = x.copy()
            y[:, :3] = center + KTH_SHIFT_M + quat.rotate(np.tile(turn, (len(y), 1)), x[:, :3] - center)
            y[:, 3:] = quat.make_continuous(quat.multiply(np.tile(turn, (len(y), 1)), x[:, 3:]))
            moved.append(y)
        out.append((pace, tp, moved[0], moved[1]))
    return out


def predict(model, clock, t, leader, start):
    """Return the follower's poses (n, 7) of ``model`` run with the observed ``leader`` from ``start``."""
    model.set_clock_source(clock)
    try:
        f, _, _ = model.rollout(t, leader_poses=leader, follower_start=start)
    finally:
        model.set_clock_source("time")
    return f


def baselines(demo, partner):
    """Return the baselines' follower positions (n, 3) on ``partner``: replay, minimum-jerk told where/when, Eq. 10."""
    td, ld, fd = demo
    t, leader, follower = partner
    k = handover_moment(t, leader, follower)
    replay = np.empty((t.size, 3))
    idx = np.minimum(np.searchsorted(td, t), td.size - 1)
    replay[:] = fd[idx, :3] - fd[0, :3] + follower[0, :3]
    line = demos.min_jerk_path(t, follower[0, :3], leader[k, :3], max(float(t[k]), 1e-3))
    eq10 = MovingGoalDMP.fit(td, fd[:, :3], ld).rollout(t, leader, start=follower[0, :3])
    return {"replay": replay, "min-jerk told where and when": line, "Eq. 10 DMP": eq10}


def scores(t, leader, truth, predicted):
    """Return (error at the handover moment, path RMSE up to it) of predicted positions (n, 3) in metres."""
    k = handover_moment(t, leader, truth)
    err = float(np.linalg.norm(predicted[k, :3] - truth[k, :3]))
    rmse = float(np.sqrt(np.mean(np.sum((predicted[:k + 1, :3] - truth[:k + 1, :3]) ** 2, axis=1))))
    return err, rmse


def learn(pairs, variant, position_only=False):
    """Return the CCDMP of ``variant`` learned from ``pairs`` [(t, leader, follower)], or None if refused."""
    attachment, end, _ = VARIANTS[variant]
    try:
        model, _ = learn_ccdmp_demonstrations("discrete-discrete", [((t, f), (t, ld)) for t, ld, f in pairs],
                                              leader_frame=LeaderFrame(attachment), follower_end=end,
                                              position_only=position_only)
    except CCDMPError:
        return None
    return model


def runnable_at_defaults(t, leader, follower, folder, position_only=False):
    """
    Return ``(saved, loaded_and_ran)`` for ``ccdmp learn``'s job at its defaults on one demonstration.

    ``saved`` is False when learn refused (nothing written); a saved model is loaded back and rolled out.
    """
    from ccdmp_ros.io.jobs import learn_to_file
    from ccdmp_ros.io.model_file import load_model

    out = Path(folder) / "model.yaml"
    try:
        learn_to_file("discrete-discrete", (t, follower), (t, leader), output=str(out), position_only=position_only)
    except CCDMPError:
        return False, False
    try:
        model = load_model(out)
        model.rollout(t, leader_poses=leader, follower_start=follower[0])
    except CCDMPError:
        return True, False
    return True, True


# --------------------------------------------------------------------------- the two recordings
def kth_results():
    """Learn the KTH handover at each variant; run it on its replayed partners; the baselines on the same."""
    t, leader, follower, reports = kth_recording()
    with tempfile.TemporaryDirectory() as tmp:
        saved, ran = runnable_at_defaults(t, leader, follower, tmp)
    partners = kth_partners(t, leader, follower)
    rows = []
    for variant, (_, _, clock) in VARIANTS.items():
        model = learn([(t, leader, follower)], variant)
        for pace, tp, lp, fp in partners:
            if model is None:
                rows.append({"method": f"CCDMP {variant}", "pace": pace, "error_m": float("nan"),
                             "path_rmse_m": float("nan")})
                continue
            err, rmse = scores(tp, lp, fp, predict(model, clock, tp, lp, fp[0]))
            rows.append({"method": f"CCDMP {variant}", "pace": pace, "error_m": err, "path_rmse_m": rmse})
    for pace, tp, lp, fp in partners:
        for name, path in baselines((t, leader, follower), (tp, lp, fp)).items():
            err, rmse = scores(tp, lp, fp, path)
            rows.append({"method": name, "pace": pace, "error_m": err, "path_rmse_m": rmse})
    k = handover_moment(t, leader, follower)
    speed = np.linalg.norm(np.diff(follower[:, :3], axis=0), axis=1) * 120.0
    return {"runnable_at_defaults": bool(saved and ran), "saved": bool(saved), "rows": rows, "reports": reports,
            "handover_s": float(t[k]), "duration_s": float(t[-1]), "hand_peak_speed_m_s": float(speed.max()),
            "t": t, "leader": leader, "follower": follower}


def dynamic_results(data):
    """Return the dynamic sample's learnability at the defaults, then its held-out partners per variant and count."""
    files = dynamic_files(data)
    if not files:
        return None
    motions, unreadable = [], []
    for p in files:
        try:
            motions.append(dynamic_motion(p))
        except CCDMPError as exc:
            unreadable.append(str(exc).splitlines()[0])
    saved, ran = _learnability(motions)
    pool, held_out = motions[: len(motions) // 2], motions[len(motions) // 2:]
    peaks = [float(np.percentile(np.linalg.norm(np.diff(f[:, :3], axis=0), axis=1) * DYNAMIC_RATE_HZ, 99))
             for _, _, f in motions]
    results = _variant_results(pool, held_out) + _baseline_results(pool, held_out)
    return {"motions": len(motions), "unreadable": unreadable, "learned_at_defaults": saved,
            "runnable_at_defaults": ran, "held_out": len(held_out), "results": results,
            "limits": limit_cost(pool, held_out),
            "hand_p99_speed_m_s": float(np.median(peaks)), "hand_p99_speed_max_m_s": float(np.max(peaks))}


def _learnability(motions):
    """Return how many of ``motions`` learn at the defaults into a saved model, and how many of those load and run."""
    saved = ran = 0
    with tempfile.TemporaryDirectory() as tmp:
        for t, leader, follower in motions:
            s, r = runnable_at_defaults(t, leader, follower, tmp, position_only=True)
            saved += s
            ran += r
    return saved, ran


def _variant_results(pool, held_out):
    """
    Return every CCDMP variant's summary per demonstration count on the held-out partners.

    Every variant learns from the same draws of demonstrations, so that the variants differ only in
    their choices. Each run's *pace* is the model's follower duration over the partner's handover
    time (above 1: a faster partner than the demonstrations').
    """
    rng = np.random.default_rng(SEED + 1)
    draws = {n: [rng.choice(len(pool), size=min(n, len(pool)), replace=False) for _ in range(DRAWS[n])]
             for n in DEMO_COUNTS}
    results = []
    for variant, (_, _, clock) in VARIANTS.items():
        for n in DEMO_COUNTS:
            errs, rmses, paces, refused = [], [], [], 0
            for pick in draws[n]:
                model = learn([pool[i] for i in pick], variant, position_only=True)
                if model is None:
                    refused += 1
                    continue
                for t, leader, follower in held_out:
                    e, r = scores(t, leader, follower, predict(model, clock, t, leader, follower[0]))
                    errs.append(e)
                    rmses.append(r)
                    moment = float(t[handover_moment(t, leader, follower)])
                    paces.append(model.levels[1].duration / max(moment, 1e-3))
            results.append(_summary(f"CCDMP {variant}", n, errs, rmses, refused=refused, paces=paces))
    return results


def _baseline_results(pool, held_out):
    """Return the baselines' summaries: each learned from one of the first demonstrations, on the held-out partners."""
    base = {}
    for k in range(DRAWS[1]):
        demo = pool[k % len(pool)]
        for t, leader, follower in held_out:
            for name, path in baselines(demo, (t, leader, follower)).items():
                e, r = scores(t, leader, follower, path)
                base.setdefault(name, ([], []))
                base[name][0].append(e)
                base[name][1].append(r)
    return [_summary(name, 1, errs, rmses) for name, (errs, rmses) in base.items()]


def limit_cost(pool, held_out, rate_hz=100.0):
    """
    Return what the node's speed limit costs real receivers: the goal's lag behind the CCDMP, per limit.

    One model (:data:`HANDED_OBJECT`, five demonstrations) runs on every held-out partner resampled to
    ``rate_hz`` (the node's rate); its poses go through the node's :class:`~ccdmp_ros.core.limits.GoalLimiter`
    at each of :data:`SPEED_LIMITS` (with the defaults' 8 rad/s and 250 m/s^2). Returned per limit: the
    95th percentile and the largest distance of the goal from the CCDMP's pose, and the share of ticks limited.
    """
    from ccdmp_ros.core.limits import GoalLimiter

    variant = HANDED_VARIANT
    model = learn(pool[:5], variant, position_only=True)
    _, _, clock = VARIANTS[variant]
    lags = {v: [] for v in SPEED_LIMITS}
    limited = dict.fromkeys(SPEED_LIMITS, 0)
    ticks = 0
    for t, leader, follower in held_out:
        tt = np.arange(0.0, t[-1], 1.0 / rate_hz)
        lead = resample_poses(t, leader, tt)
        path = predict(model, clock, tt, lead, follower[0])
        twist = np.zeros((tt.size, 6))
        twist[:, :3] = np.gradient(path[:, :3], tt, axis=0)
        ticks += tt.size
        for v in SPEED_LIMITS:
            lim = GoalLimiter(v, 8.0, 250.0)
            for k in range(tt.size):
                goal, _ = lim.step(path[k], twist[k], 1.0 / rate_hz)
                lags[v].append(float(np.linalg.norm(goal[:3] - path[k, :3])))
                limited[v] += lim.limited
    return {str(v): {"p95_lag_m": float(np.percentile(lags[v], 95)), "max_lag_m": float(np.max(lags[v])),
                     "limited_share": limited[v] / max(ticks, 1)} for v in SPEED_LIMITS}


def _summary(method, n, errs, rmses, refused=0, paces=None):
    e, r = np.asarray(errs, dtype=float), np.asarray(rmses, dtype=float)
    nan = float("nan")
    out = {"method": method, "demonstrations": n, "runs": int(e.size), "refused_models": refused,
           "median_error_m": float(np.median(e)) if e.size else nan,
           "p90_error_m": float(np.percentile(e, 90)) if e.size else nan,
           "median_path_rmse_m": float(np.median(r)) if r.size else nan,
           "p90_path_rmse_m": float(np.percentile(r, 90)) if r.size else nan}
    if paces is not None:
        c = np.asarray(paces, dtype=float)
        for name, (lo, hi) in PACE_BINS.items():
            inside = (c >= lo) & (c < hi)
            out[f"median_error_{name}_m"] = float(np.median(e[inside])) if inside.any() else nan
            out[f"runs_{name}"] = int(inside.sum())
    return out


def compute(data=None):
    """Both recordings' results (the dynamic one None without ``data``)."""
    return {"kth": kth_results(), "dynamic": dynamic_results(data)}


# --------------------------------------------------------------------------- claims, figure, table
def _kth(r, method):
    return [x for x in r["kth"]["rows"] if x["method"] == method]


def _dyn(r, method, n):
    for x in r["dynamic"]["results"]:
        if x["method"] == method and x["demonstrations"] == n:
            return x
    return None


def claims(r):
    """Return the requirements of issue 16 judged on the results."""
    out = _kth_claims(r)
    if r["dynamic"] is not None:
        out += _dynamic_claims(r)
    return out


def _kth_claims(r):
    k = r["kth"]
    ccdmp = np.nanmedian([x["error_m"] for x in _kth(r, "CCDMP defaults")])
    partner = np.nanmedian([x["error_m"] for x in _kth(r, "CCDMP defaults, partner clock")])
    replay = np.nanmedian([x["error_m"] for x in _kth(r, "replay")])
    eq10 = np.nanmedian([x["error_m"] for x in _kth(r, "Eq. 10 DMP")])
    return [
        claim("KTH: the recording, read as exported, learns at the defaults into a model that loads and runs",
              k["runnable_at_defaults"], saved=k["saved"]),
        claim("KTH: at the defaults the CCDMP meets the moved, turned and re-timed partners closer than "
              "replaying the demonstration and than the Eq. 10 DMP (median error at the handover moment)",
              ccdmp < replay and ccdmp < eq10, ccdmp_m=ccdmp, replay_m=replay, eq10_m=eq10),
        claim("KTH: the partner clock is no worse there than the time clock (median error at the handover "
              "moment, within 2 %)", partner <= 1.02 * ccdmp, partner_m=partner, time_m=ccdmp),
    ]


def _dynamic_claims(r):
    d = r["dynamic"]
    # over the whole sample: a recording the import refuses (one line, naming the row) is not runnable either
    share = d["runnable_at_defaults"] / max(d["motions"] + len(d["unreadable"]), 1)
    bar = _dyn(r, "min-jerk told where and when", 1)["median_error_m"]
    one = _dyn(r, HANDED_OBJECT, 1)["median_error_m"]
    several = {n: _dyn(r, HANDED_OBJECT, n)["median_error_m"] for n in DEMO_COUNTS[1:]}
    worse = [n for n in DEMO_COUNTS
             if _worse(_dyn(r, "CCDMP position, closest, partner clock", n), _dyn(r, "CCDMP position, closest", n))]
    return [
        claim("dynamic set: at least 95 % of the sample's demonstrations learn at the defaults into models that "
              "load and run, and no saved model is refused by the loader",
              share >= 0.95 and d["learned_at_defaults"] == d["runnable_at_defaults"],
              share=share, saved=d["learned_at_defaults"], runnable=d["runnable_at_defaults"]),
        claim(f"dynamic set: learned from one demonstration ({HANDED_VARIANT}), the CCDMP's median error at the "
              "handover moment is at most about the minimum-jerk line told where and when (within 10 %)",
              one <= 1.1 * bar, ccdmp_m=one, bar_m=bar),
        claim(f"dynamic set: learned from {' and '.join(str(n) for n in several)} demonstrations, clearly below it "
              f"(at most {CLEARLY:.0%} of it)", all(v <= CLEARLY * bar for v in several.values()),
              ccdmp_m=several, bar_m=bar),
        claim("dynamic set: the partner clock is no worse than the time clock (median and p90, within 2 %)",
              not worse, worse_at=worse),
        _pace_claim(r),
    ]


def _pace_claim(r):
    """
    Judge the partner clock against the time clock per pace bin.

    No worse in any bin (within 2 %), and below it for faster partners, where a time clock arrives late;
    a slower partner is met alike by both at the handover moment (a follower that arrives early waits
    on the object).
    """
    values, ok = {}, True
    for n in DEMO_COUNTS:
        part, timed = _dyn(r, HANDED_OBJECT, n), _dyn(r, "CCDMP position, closest", n)
        for name in PACE_BINS:
            a, b = part[f"median_error_{name}_m"], timed[f"median_error_{name}_m"]
            values[f"{n}_{name}"] = [a, b]
            if np.isfinite(a) and np.isfinite(b):
                ok &= a <= b * (1.0 if name == "faster" else 1.02)
    return claim("dynamic set: per partner pace (0.7-0.9, 0.9-1.1, 1.1-1.6 of the model's), the partner clock's "
                 "median error is no worse than the time clock's (within 2 %) and below it for faster partners",
                 ok, partner_vs_time_m=values)


def _worse(a, b):
    """Whether summary ``a`` is worse than ``b`` by more than 2 % in its median or p90 error."""
    return a["median_error_m"] > b["median_error_m"] * 1.02 or a["p90_error_m"] > b["p90_error_m"] * 1.02


def plot(r, path):
    """Draw the KTH scene (baton, taker's hand, a moved partner's prediction) and the dynamic set's errors."""
    fig, axes = figure(1, 2, (12, 4.4))
    k = r["kth"]
    ax = axes[0]
    ax.plot(k["leader"][:, 0], k["leader"][:, 1], color="tab:orange", label="baton (leader)")
    ax.plot(k["follower"][:, 0], k["follower"][:, 1], color="tab:blue", label="taker's right hand (follower)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("KTH handover, seen from above (120 Hz OptiTrack)", fontsize=9)
    ax.legend(fontsize=7)
    ax = axes[1]
    d = r["dynamic"]
    if d is None:
        ax.text(0.5, 0.5, "dynamic handover dataset not given\n(ccdmp experiments --only real_handovers --data DIR)",
                ha="center", va="center", fontsize=9, transform=ax.transAxes)
        ax.set_axis_off()
    else:
        methods = [x for x in d["results"] if x["demonstrations"] in DEMO_COUNTS]
        labels = [f"{x['method']} ({x['demonstrations']})" for x in methods]
        ax.barh(range(len(methods)), [1e3 * x["median_error_m"] for x in methods], color="tab:blue",
                label="median")
        ax.scatter([1e3 * x["p90_error_m"] for x in methods], range(len(methods)), color="k", s=8, label="p90")
        ax.set_yticks(range(len(methods)))
        ax.set_yticklabels(labels, fontsize=6)
        ax.set_xlabel("error at the handover moment [mm]")
        ax.set_title(f"dynamic handovers: {d['held_out']} held-out partners", fontsize=9)
        ax.legend(fontsize=7)
    for a in axes:
        a.grid(alpha=0.3)
    save(fig, path)


def table(r):
    """Return the result table's columns and rows."""
    rows = []
    kth = {}
    for x in r["kth"]["rows"]:
        kth.setdefault(x["method"], []).append(x)
    for method, xs in kth.items():
        rows.append(["KTH (1 demonstration, 4 replayed partners)", method, 1,
                     mm(np.nanmedian([x["error_m"] for x in xs]), 0), mm(np.nanmax([x["error_m"] for x in xs]), 0),
                     mm(np.nanmedian([x["path_rmse_m"] for x in xs]), 0), "-"])
    if r["dynamic"] is not None:
        for x in r["dynamic"]["results"]:
            rows.append([f"dynamic ({r['dynamic']['held_out']} held-out partners)", x["method"], x["demonstrations"],
                         mm(x["median_error_m"], 0), mm(x["p90_error_m"], 0), mm(x["median_path_rmse_m"], 0),
                         x["refused_models"]])
    cols = ["recording", "method", "demonstrations", "median error at the handover moment [mm]",
            "p90 (KTH: largest) [mm]", "median path RMSE [mm]", "models refused"]
    return cols, rows


def headline(r):
    """Return the one-line result."""
    k = r["kth"]
    ccdmp = np.nanmedian([x["error_m"] for x in _kth(r, "CCDMP defaults")])
    bar = np.nanmedian([x["error_m"] for x in _kth(r, "min-jerk told where and when")])
    text = (f"KTH: {'runnable' if k['runnable_at_defaults'] else 'NOT runnable'} at the defaults; CCDMP "
            f"{mm(ccdmp, 0)} mm at the handover moment on replayed partners (min-jerk told where and when "
            f"{mm(bar, 0)} mm)")
    d = r["dynamic"]
    if d is None:
        return text + "; dynamic set not given"
    best = {n: _dyn(r, HANDED_OBJECT, n)["median_error_m"] for n in DEMO_COUNTS}
    return (text + f"; dynamic set: {d['runnable_at_defaults']}/{d['motions'] + len(d['unreadable'])} runnable at the "
            "defaults, CCDMP "
            + " / ".join(f"{mm(best[n], 0)}" for n in DEMO_COUNTS)
            + f" mm from {' / '.join(str(n) for n in DEMO_COUNTS)} demonstrations ({HANDED_VARIANT}) against "
            f"{mm(_dyn(r, 'min-jerk told where and when', 1)['median_error_m'], 0)} mm (min-jerk told where and "
            f"when), {num(d['hand_p99_speed_m_s'], 1)} m/s median p99 hand speed")


def run(out_dir, data=None):
    """Compute, draw ``real_handovers.png``, return the result row."""
    r = compute(data)
    plot(r, Path(out_dir) / FIGURE)
    cols, rows = table(r)
    kth = {k: v for k, v in r["kth"].items() if k not in ("t", "leader", "follower")}
    return row(sys.modules[__name__], headline(r), claims(r), cols, rows, {"kth": kth, "dynamic": r["dynamic"]})
