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
Learning a CCDMP from one demonstration (Sec. III-E).

The leader's DMP is learned directly from the leader's trajectory; the follower's local DMP from
the follower's states expressed in the leader's frame. A discrete-periodic demonstration given as
one trajectory is first decomposed (:mod:`ccdmp_ros.core.decomposition`) into a discrete leader and a
periodic follower. Timestamps may be uneven: both trajectories are resampled onto one even grid
(cubic splines for positions, slerp for orientations) before smoothed differentiation.
"""
from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import AmplitudeProfile, CCDMP, Level, MODES, TempoProfile
from ccdmp_ros.core.decomposition import average_period, decompose, dominant_frequency, moving_average
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_frame import FOLLOWER_ENDS, LeaderFrame
from ccdmp_ros.core.pose_dmp import (largest_turn_deg, MAX_TURN_DEG, mean_quaternion, PosePrimitive,
                                     unwrap_rotation_vectors)
from ccdmp_ros.core.poses import angle_between, to_frame
from ccdmp_ros.core.trajectory import check_poses, resample_poses

__all__ = ["learn_ccdmp", "learn_ccdmp_demonstrations", "MAX_DEMONSTRATIONS", "fit_periodic_poses", "smoothing_window",
           "reproduction_errors", "check_reproduction",
           "pose_rmse", "jitter_limit", "rest_onset", "closest_approach", "cut_demonstration", "PoseSamples",
           "MAX_DEFAULT_SMOOTHING_S",
           "MAX_RMSE_M",
           "MAX_RMSE_DEG", "FOLLOWER_ENDS", "REST_RADIUS_M", "REST_MIN_S", "REST_MIN_SHARE", "REST_OUTLIERS",
           "REST_SPEED_M_S", "REST_MAX_RADIUS_M"]

#: A demonstration: sample times (n,) in seconds and global poses (n, 7) ``x y z qx qy qz qw``.
PoseSamples = tuple[ArrayLike, ArrayLike]


#: Longest default Savitzky-Golay window (s): 2 % of a long demonstration would flatten its details.
MAX_DEFAULT_SMOOTHING_S = 0.1
#: A follower is at rest in the leader's frame when it stays within this distance (m) of where it
#: ends (at least; more when its tracking noise there is larger, :func:`rest_onset`) ...
REST_RADIUS_M = 0.001
#: ... for at least this long (s) and :data:`REST_MIN_SHARE` of the clip: shorter holds are the
#: last, slow part of the approach (a minimum-jerk reach spends its last 7 % within 2 cm of 0.8 m).
REST_MIN_S = 0.3
REST_MIN_SHARE = 0.1
#: Share of the rest's samples that may lie outside the radius (tracking jumps, a tremor).
REST_OUTLIERS = 0.1
#: A clip whose follower still moves faster than this at its end (m/s, the slope of its last
#: :data:`REST_MIN_S`) does not end at rest: a noisy hold drifts by a few cm/s, a moving end by 1 m/s ...
REST_SPEED_M_S = 0.15
#: ... and a rest is never wider than this (m).
REST_MAX_RADIUS_M = 0.1
#: A reproduction worse than this is a wrong model, refused rather than saved.
MAX_RMSE_M = 0.05
MAX_RMSE_DEG = 10.0
#: A follower's reproduction may be off by this many times its demonstration's own jitter (:func:`jitter_limit`) ...
JITTER_FACTOR = 3.0
#: ... measured against a moving average over this long (s): below a hand's voluntary motion, above tracking noise;
JITTER_WINDOW_S = 0.2
#: ... and never more than this (m): no tracker jitters more; a larger "jitter" is motion the primitive misses.
MAX_JITTER_LIMIT_M = 0.15


def smoothing_window(n: int, dt: float | None = None, smoothing_s: float | None = None) -> int:
    """
    Savitzky-Golay window (samples, odd, at least 5) for the derivatives of ``n`` samples ``dt`` apart.

    ``smoothing_s`` seconds, by default 2 % of the duration but at most :data:`MAX_DEFAULT_SMOOTHING_S` (a 0.4 s window
    on a 20 s demonstration loses a fifth of a 0.4 s dip; 0.1 s keeps it while still averaging sub-millimetre tracking
    noise).
    """
    if smoothing_s is None:
        w = n // 50
        if dt is not None:
            w = min(w, int(round(MAX_DEFAULT_SMOOTHING_S / dt)))
    else:
        if not (isinstance(smoothing_s, (int, float)) and math.isfinite(smoothing_s) and smoothing_s >= 0):
            raise CCDMPError(f"smoothing window must be a finite number of seconds >= 0, got {smoothing_s!r}")
        w = int(round(smoothing_s / dt))
    w = max(5, w | 1)
    if w >= n:
        raise CCDMPError(f"smoothing window of {w} samples is not shorter than the demonstration ({n} samples)")
    return w


def rest_onset(t: NDArray[np.float64], positions: NDArray[np.float64]) -> tuple[int, NDArray[np.float64]] | None:
    """
    Return the sample where a motion comes to rest for the rest of the clip, or None if it does not.

    Returns ``(k, p_e)``: the rest's first sample and where it rests.

    The positions (n, 3) are first averaged over a centred window of ``REST_MIN_S / 3`` (tracking
    noise averages out, a hold does not move). The rest is where they end: the median ``p_e`` of the
    last :data:`REST_MIN_S` (at least 5 samples). Its radius is ``r = max(REST_RADIUS_M, 3 m_d)``, with
    ``m_d`` the median distance of those last samples from ``p_e`` (the noise left at rest). The rest
    starts at the first sample within ``r`` of ``p_e`` from which on at most :data:`REST_OUTLIERS` of
    the samples lie outside ``r``, and counts only if it lasts :data:`REST_MIN_S` and
    :data:`REST_MIN_SHARE` of the clip (a shorter hold is the slow end of the approach, not a rest).
    A clip still moving at its end (the least-squares speed of its last :data:`REST_MIN_S` above
    :data:`REST_SPEED_M_S`) has no rest; ``r`` is at most :data:`REST_MAX_RADIUS_M`.
    """
    n = t.size
    dt = float(t[1] - t[0])
    m = max(5, int(round(REST_MIN_S / dt)))
    if n < 2 * m:
        return None
    smooth = _averaged(dt, positions)
    tail_t = t[-m:] - t[-m:].mean()
    slope = (tail_t @ (smooth[-m:] - smooth[-m:].mean(axis=0))) / float(tail_t @ tail_t)
    if float(np.linalg.norm(slope)) > REST_SPEED_M_S:
        return None  # the clip ends moving: no rest to find
    end = np.median(smooth[-m:], axis=0)
    d = np.linalg.norm(smooth - end, axis=1)
    r = min(max(REST_RADIUS_M, 3.0 * float(np.median(d[-m:]))), REST_MAX_RADIUS_M)
    outside = d > r
    # share of the samples from k to the end that are outside the radius
    tail_out = np.cumsum(outside[::-1])[::-1] / np.arange(n, 0, -1)
    ok = (~outside) & (tail_out <= REST_OUTLIERS)
    k = int(np.argmax(ok)) if ok.any() else n - 1
    if not ok[k] or t[-1] - t[k] < max(REST_MIN_S, REST_MIN_SHARE * (t[-1] - t[0])):
        return None
    return k, end


def _end_at_rest(local: NDArray[np.float64], k: int, rest: NDArray[np.float64], ends: NDArray[np.float64]
                 ) -> NDArray[np.float64]:
    """
    Return ``local[:k + 1]`` bent onto the rest: its last fifth shifted along a minimum-jerk ramp to end at ``rest``.

    ``rest`` (3,) is where the follower rests, ``ends`` (m, 4) its orientations there (their mean is
    the rest orientation). The sample where the rest starts lies within the rest's radius, so the bend is
    at most that radius; the goal is then where the follower rests, not where the rest began.
    """
    out = local[:k + 1].copy()
    j0 = max(0, k - max(5, (k + 1) // 5))
    x = (np.arange(j0, k + 1) - j0) / max(k - j0, 1)
    w = (x * x * x * (10.0 - 15.0 * x + 6.0 * x * x))[:, None]
    out[j0:, :3] += w * (rest - out[k, :3])
    q_rest = mean_quaternion(quat.make_continuous(ends))
    r = quat.log(quat.multiply(q_rest, quat.conjugate(out[k, 3:])))
    out[j0:, 3:] = quat.multiply(quat.exp(w * r), out[j0:, 3:])
    out[:, 3:] = quat.make_continuous(out[:, 3:])
    return out


def cut_demonstration(samples: PoseSamples, start_s: float | None = None, end_s: float | None = None,
                      what: str = "demonstration") -> PoseSamples:
    """
    Return the samples between ``start_s`` and ``end_s`` seconds after the clip's first sample.

    None keeps that end. Refused when the cut leaves fewer than 2 samples or is not a time in the clip.
    """
    if start_s is None and end_s is None:
        return samples
    t = np.asarray(samples[0], dtype=float)
    lo, hi = _cut_time(what, "start", start_s, 0.0), _cut_time(what, "end", end_s, math.inf)
    rel = t - t[0] if t.size else t
    keep = (rel >= lo - 1e-9) & (rel <= hi + 1e-9)
    if int(keep.sum()) < 2:
        span = float(rel[-1]) if t.size else 0.0
        raise CCDMPError(f"{what}: the cut from {lo:g} s to {hi:g} s keeps {int(keep.sum())} samples of a "
                         f"{span:.3g} s clip (give times inside it)")
    return t[keep], np.asarray(samples[1])[keep]


def _cut_time(what: str, name: str, v, default: float) -> float:
    """Return a cut's time (s from the clip's start), ``default`` for None; refused unless a number >= 0."""
    if v is None:
        return default
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise CCDMPError(f"{what}: cut {name} must be a number of seconds >= 0 from the clip's start, got {v!r}")
    return float(v)


def _frequency_of(t: NDArray[np.float64], poses: NDArray[np.float64]) -> float:
    q = poses[:, 3:]
    r = quat.log(quat.multiply(q, quat.conjugate(mean_quaternion(q))))
    return dominant_frequency(t, np.hstack([poses[:, :3], 0.05 * r]))  # 0.05 m per rad


def fit_periodic_poses(t: NDArray[np.float64], poses: NDArray[np.float64], n_basis: int, frequency: float,
                       phase: NDArray[np.float64] | None = None) -> PosePrimitive:
    """
    Return a periodic pose primitive from a trajectory of several periods (Sec. III-E, IV-B).

    The periods are cut and averaged into one mean cycle (positions, and orientations as rotation
    vectors about their mean), which is differentiated as a periodic signal and fitted at
    ``frequency`` (Hz). The periods are cut at ``frequency (t - t0)`` cycles, or on the measured
    ``phase`` (n,) in cycles when given (:attr:`ccdmp_ros.core.decomposition.Decomposition.phase`), so
    that a demonstration whose tempo drifts does not blur the mean cycle.
    """
    q = quat.make_continuous(poses[:, 3:])
    q_mean = mean_quaternion(q)
    r = quat.log(quat.multiply(q, quat.conjugate(q_mean)))
    # continuous past pi, so a swing of more than half a turn is averaged right
    r = unwrap_rotation_vectors(r, int(np.argmin(np.linalg.norm(r, axis=1))))
    turn = largest_turn_deg(r)
    if turn > MAX_TURN_DEG:
        raise CCDMPError(f"periodic demonstration: the orientation turns by {turn:.0f} degrees from its mean and "
                         "does not come back; a periodic primitive needs a pattern that returns "
                         f"(at most {MAX_TURN_DEG:.0f} degrees from the mean)")
    signal = np.hstack([poses[:, :3], r])
    cycle = average_period(t, signal, frequency, samples=None, phase=phase)
    if cycle.shape[0] < 2 * n_basis:
        cycle = average_period(t, signal, frequency, samples=2 * n_basis, phase=phase)
    m = cycle.shape[0]
    t_cycle = np.arange(m) / (m * frequency)
    cycle_poses = np.hstack([cycle[:, :3], quat.multiply(quat.exp(cycle[:, 3:]), q_mean)])
    return PosePrimitive.fit("periodic", t_cycle, cycle_poses, n_basis, frequency=frequency,
                             smoothing_window=max(5, (m // 16) | 1))


def learn_ccdmp(mode: str, follower: PoseSamples, leader: PoseSamples | None = None, n_basis: int = 30,
                samples: int | None = None, leader_scaling: str = "rotation", follower_scaling: str = "approach",
                smoothing_s: float | None = None, leader_frame: LeaderFrame | None = None,
                follower_end: str = "rest", position_only: bool = False) -> tuple[CCDMP, dict]:
    """
    Fit a :class:`~ccdmp_ros.core.ccdmp.CCDMP` of ``mode`` from one demonstration.

    Parameters
    ----------
    mode : str
        One of ``discrete-discrete``, ``discrete-periodic``, ``periodic-discrete``,
        ``periodic-periodic``.
    follower, leader : tuple (t (n,), poses (n, 7))
        Timestamps (s) and global poses ``x y z qx qy qz qw``. Without a leader, only
        ``discrete-periodic`` is possible: the follower's trajectory is decomposed.
    n_basis : int
        Number of basis functions of each primitive.
    samples : int, optional
        Size of the even grid (default: the follower's number of samples).
    leader_scaling, follower_scaling : {"approach", "uniform", "rotation", "per-axis", "none"}
        Scaling of a discrete leader's and follower's position (see :mod:`ccdmp_ros.core.discrete_dmp`).
        The leader moves in the world, where a direction means nothing: ``rotation`` (frame
        independent). The follower moves in the leader's frame, where directions are the task
        (the side of the palm it approaches): ``approach`` sets off towards the goal and arrives
        along the demonstrated directions.
    smoothing_s : float, optional
        Savitzky-Golay window of the derivatives in seconds (see :func:`smoothing_window`).
    leader_frame : LeaderFrame, optional
        How the follower hangs on the leader (:mod:`ccdmp_ros.core.leader_frame`): the follower's
        local demonstration is its pose in that frame. Default: the leader's full pose (Eq. 5).
    follower_end : {"rest", "closest", "clip"}
        Where a discrete follower's local motion ends: ``rest``, where it comes to rest in the leader's
        frame (:func:`rest_onset`; the clip's end when it does not), so that a receiver's hand that
        holds the object and is carried on with it learns the handover's timing, not the carrying
        away; ``closest``, where it comes closest to the leader (:func:`closest_approach`: a handover
        whose tracked hand never rests on the object, a body tracker's wrist); ``clip``, the clip's end.
    position_only : bool
        The follower was tracked without an orientation (a skeleton keypoint, a single marker; its
        quaternions are placeholders): no orientation is learned, and the model's follower keeps the
        orientation it starts with (``Level.position_only``).

    Returns
    -------
    model : CCDMP
    report : dict
        ``mode``, ``samples``, ``smoothing_s``; measured reproduction errors (RMSE over the
        demonstration): ``rmse_m`` and ``follower_orientation_rmse_deg`` of the follower's global
        pose (with the observed leader where there is one), ``leader_rmse_m`` and
        ``leader_orientation_rmse_deg`` of the leader primitive's own rollout (also for an
        observed leader, whose primitive is kept for offline use); ``frequency_hz`` where a
        primitive is periodic, ``window`` (samples per period, 3 decimals) and
        ``frequency_drift_pct`` (the per-cycle frequencies' range over their mean) for a
        decomposition, whose follower level carries the measured amplitude and tempo profiles
        (its clock follows the demonstration's tempo, :mod:`ccdmp_ros.core.canonical_clock`);
        ``follower_end_s``, where a discrete follower's local motion ends (s after the start);
        ``jitter_m`` and ``rmse_limit_m``, the follower's own jitter and the limit it allows
        (:func:`jitter_limit`); ``position_only`` when so.

    Raises
    ------
    CCDMPError
        On bad input, and when a fitted primitive does not reproduce its demonstration (RMSE over
        :data:`MAX_RMSE_M` or :data:`MAX_RMSE_DEG`): never a silently wrong model.

    """
    _check_options(mode, n_basis, leader is not None)
    if follower_end not in FOLLOWER_ENDS:
        raise CCDMPError(f"follower end {follower_end!r} is not one of {', '.join(FOLLOWER_ENDS)}")
    t, follower_poses, leader_poses = _on_even_grid(follower, leader, n_basis, samples)
    window = smoothing_window(t.size, float(t[1] - t[0]), smoothing_s)
    report = {"mode": mode, "samples": int(t.size), "smoothing_s": round(window * float(t[1] - t[0]), 6)}
    parts = _Parts(leader_poses) if leader is not None else _decomposed(t, follower_poses, report)
    leader_kind, follower_kind = mode.split("-")
    lead = _fit_leader(leader_kind, t, parts.leader, n_basis, leader_scaling, window, report)
    frame = leader_frame or LeaderFrame()
    local, end = _local_demonstration(t, parts.leader, follower_poses, frame, follower_kind, follower_end,
                                      max(n_basis, window + 1))
    if position_only:
        local[:, 3:] = (0.0, 0.0, 0.0, 1.0)  # no orientation to learn
        report["position_only"] = True
    if follower_kind == "discrete":
        report["follower_end_s"] = round(float(t[end - 1]), 6)
    if follower_kind == "discrete":
        # a periodic pattern is motion, not jitter: its limit stays MAX_RMSE_M
        jitter, limit = jitter_limit(t[:end], local[:end, :3])
        report.update(jitter_m=round(jitter, 6), rmse_limit_m=round(limit, 6))
    fol = _fit_follower(follower_kind, t[:end], local[:end], n_basis, follower_scaling, window, parts, report)
    model = CCDMP([Level(lead, observed=leader is not None, name="leader"),
                   Level(fol, amplitude_profile=parts.amplitude, name="follower", tempo_profile=parts.tempo,
                         position_only=position_only)],
                  leader_frame=frame)
    model.demonstration = {"t": t, "leader": parts.leader, "follower": follower_poses}
    report.update(reproduction_errors(model, t, parts.leader, follower_poses, follower_samples=end))
    check_reproduction(report, _refusal_hint(leader is not None, frame))
    return model, report


def _local_demonstration(t, leader, follower, frame, follower_kind, follower_end, shortest):
    """
    Return the follower's poses in the leader's frame (n, 7), and where its motion ends (a sample count).

    A discrete follower's motion ends where it comes to rest in that frame (``follower_end`` ``rest``,
    when at least ``shortest`` samples remain), its end bent onto the rest (:func:`_end_at_rest`).
    """
    local = to_frame(frame.frames(t, leader), follower)
    local[:, 3:] = quat.make_continuous(local[:, 3:])
    end = t.size
    if follower_kind == "discrete" and follower_end == "rest":
        rest = rest_onset(t, local[:, :3])
        if rest is not None and rest[0] + 1 >= shortest:
            k = rest[0]
            local = _end_at_rest(local, k, rest[1], local[k:, 3:])
            end = k + 1
    elif follower_kind == "discrete" and follower_end == "closest":
        k = closest_approach(t, local[:, :3])
        if k + 1 >= shortest:
            end = k + 1
    return local, end


def closest_approach(t: NDArray[np.float64], positions: NDArray[np.float64]) -> int:
    """
    Return the sample where the follower comes closest to the leader (its local position nearest the origin).

    The local positions (n, 3) are averaged over a centred window of ``REST_MIN_S / 3`` first, so that a
    tracking jump does not make the moment: a receiver's hand takes the object where it comes closest.
    """
    return int(np.argmin(np.linalg.norm(_averaged(float(t[1] - t[0]), positions), axis=1)))


def _averaged(dt: float, positions: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return positions (n, 3) sampled ``dt`` apart averaged over a centred window of ``REST_MIN_S / 3``."""
    w = max(1, int(round(REST_MIN_S / (3.0 * dt))) | 1)
    return moving_average(positions, w) if 1 < w < positions.shape[0] else positions


#: Largest number of demonstrations one model is fitted to.
MAX_DEMONSTRATIONS = 1000


def learn_ccdmp_demonstrations(mode: str, demonstrations, n_basis: int = 30, leader_scaling: str = "rotation",
                               follower_scaling: str = "approach", smoothing_s: float | None = None,
                               leader_frame: LeaderFrame | None = None, follower_end: str = "rest",
                               position_only: bool = False) -> tuple[CCDMP, dict]:
    """
    Fit one :class:`~ccdmp_ros.core.ccdmp.CCDMP` to several demonstrations of the same task (Sec. III-E, extended).

    Each demonstration is a ``(follower, leader)`` pair of :data:`PoseSamples`. One demonstration is
    :func:`learn_ccdmp`. With several, they are aligned in time and in the leader's frame and averaged:

    * in the leader's frame: each follower is expressed in its own leader's frame
      (:class:`~ccdmp_ros.core.leader_frame.LeaderFrame`), where the task's shape is the same whoever
      the partner was and wherever it stood;
    * in time: each follower's local motion, from its start to where it comes to rest in that frame
      (:func:`rest_onset`), is normalised to progress 0..1 and resampled onto one grid; the mean
      follower duration is the primitive's. Each leader, normalised over its own clip, is moved to the
      first leader's start pose (translation and rotation) and averaged the same way;
    * the mean local path (positions averaged, orientations by their principal eigenvector, sample
      by sample) is the follower primitive's demonstration; the mean leader path the leader's.

    The follower's position spread across the demonstrations along the progress (RMS distance from the mean)
    is kept in the report (``spread_m``: its mean, ``spread_max_m``, ``spread_end_m`` at the local goal),
    which the model file keeps in its ``fit``. Only discrete followers are averaged (a periodic
    pattern's cycles already average within one demonstration).

    Returns
    -------
    model : CCDMP
    report : dict
        As :func:`learn_ccdmp` for one demonstration. For several: ``demonstrations`` (their count),
        ``rmse_m`` and ``follower_orientation_rmse_deg`` of the follower primitive against the mean
        local path it was fitted to, ``leader_rmse_m`` and ``leader_orientation_rmse_deg`` of the
        leader primitive against the mean leader path, the spreads, and ``per_demonstration``: for
        each demonstration, the model run with its leader from its start (``rmse_m``, ``end_error_m``:
        the follower's distance from that demonstration's follower where its local motion ended, and
        ``duration_s``, the local motion's).

    """
    _check_demonstrations(demonstrations)
    if len(demonstrations) == 1:
        follower, leader = demonstrations[0]
        return learn_ccdmp(mode, follower, leader, n_basis=n_basis, leader_scaling=leader_scaling,
                           follower_scaling=follower_scaling, smoothing_s=smoothing_s, leader_frame=leader_frame,
                           follower_end=follower_end, position_only=position_only)
    leader_kind = _check_several(mode, n_basis, demonstrations, follower_end)
    frame = leader_frame or LeaderFrame()
    grids = [_one_of_several(i, d, n_basis, smoothing_s, frame, follower_end, position_only)
             for i, d in enumerate(demonstrations)]
    locals_ = [(t[:end], local[:end]) for t, _, _, end, local in grids]
    t_fol, mean_local, local_paths = _time_normalised_mean(locals_)
    spread = np.sqrt(np.mean(np.sum((local_paths[:, :, :3] - mean_local[None, :, :3]) ** 2, axis=2), axis=0))
    t_lead, mean_leader = _aligned_leader_mean([(t, lp) for t, _, lp, _, _ in grids])
    window_f = smoothing_window(t_fol.size, float(t_fol[1] - t_fol[0]), smoothing_s)
    window_l = smoothing_window(t_lead.size, float(t_lead[1] - t_lead[0]), smoothing_s)
    report = {"mode": mode, "demonstrations": len(demonstrations), "samples": int(t_fol.size),
              "smoothing_s": round(window_f * float(t_fol[1] - t_fol[0]), 6),
              "follower_end_s": round(float(t_fol[-1]), 6)}
    lead = _fit_leader(leader_kind, t_lead, mean_leader, n_basis, leader_scaling, window_l, report)
    fol = PosePrimitive.fit("discrete", t_fol, mean_local, n_basis, scaling=follower_scaling,
                            smoothing_window=window_f)
    model = CCDMP([Level(lead, observed=True, name="leader"), Level(fol, name="follower", position_only=position_only)],
                  leader_frame=frame)
    model.demonstration = {"t": grids[0][0], "leader": grids[0][2], "follower": grids[0][1]}
    report["rmse_m"], report["follower_orientation_rmse_deg"] = pose_rmse(_own_rollout(fol, t_fol.size), mean_local)
    report["leader_rmse_m"], report["leader_orientation_rmse_deg"] = pose_rmse(_own_rollout(lead, t_lead.size),
                                                                               mean_leader)
    report.update(spread_m=float(spread.mean()), spread_max_m=float(spread.max()), spread_end_m=float(spread[-1]))
    report["per_demonstration"] = [_rerun(model, t, fp, lp, end) for t, fp, lp, end, _ in grids]
    if position_only:
        report["position_only"] = True
    jitter = [jitter_limit(x[0], x[1][:, :3]) for x in locals_]
    report.update(jitter_m=round(float(np.median([j for j, _ in jitter])), 6),
                  rmse_limit_m=round(float(np.median([lim for _, lim in jitter])), 6))
    check_reproduction(report, _refusal_hint(True, frame))
    return model, report


def _check_demonstrations(demonstrations) -> None:
    """Refuse anything but a list of 1 to :data:`MAX_DEMONSTRATIONS` ``(follower, leader)`` pairs."""
    if not isinstance(demonstrations, (list, tuple)) or not demonstrations:
        raise CCDMPError("learning needs at least one demonstration")
    if len(demonstrations) > MAX_DEMONSTRATIONS:
        raise CCDMPError(f"{len(demonstrations)} demonstrations: at most {MAX_DEMONSTRATIONS} are fitted at once")
    for i, d in enumerate(demonstrations):
        if not isinstance(d, (list, tuple)) or len(d) != 2:
            raise CCDMPError(f"demonstration {i + 1}: expected a (follower, leader) pair")


def _check_several(mode: str, n_basis: int, demonstrations, follower_end: str) -> str:
    """Refuse several demonstrations that cannot be averaged; return the leader's kind."""
    if any(d[1] is None for d in demonstrations):
        raise CCDMPError("several demonstrations: each needs its leader (a decomposition learns from one)")
    _check_options(mode, n_basis, True)
    leader_kind, follower_kind = mode.split("-")
    if follower_kind != "discrete":
        raise CCDMPError(f"several demonstrations of mode {mode}: only discrete followers are averaged; learn a "
                         "periodic follower from one demonstration of several cycles")
    if follower_end not in FOLLOWER_ENDS:
        raise CCDMPError(f"follower end {follower_end!r} is not one of {', '.join(FOLLOWER_ENDS)}")
    return leader_kind


def _one_of_several(i, demonstration, n_basis, smoothing_s, frame, follower_end, position_only):
    """Return one demonstration on its grid: ``(t, follower, leader, end, local)`` (:func:`_local_demonstration`)."""
    follower, leader = demonstration
    try:
        t, fp, lp = _on_even_grid(follower, leader, n_basis)
        window = smoothing_window(t.size, float(t[1] - t[0]), smoothing_s)
    except CCDMPError as exc:
        raise CCDMPError(f"demonstration {i + 1}: {exc}") from exc
    local, end = _local_demonstration(t, lp, fp, frame, "discrete", follower_end, max(n_basis, window + 1))
    if position_only:
        local[:, 3:] = (0.0, 0.0, 0.0, 1.0)
    return t, fp, lp, end, local


def _time_normalised_mean(paths) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """
    Return the mean of pose paths [(t, poses)] over their normalised time: its times, poses and the resampled paths.

    Each path is resampled onto the median number of samples over its own duration; the mean lasts their mean duration.
    """
    n = int(np.median([len(tp) for tp, _ in paths]))
    progress = np.linspace(0.0, 1.0, n)
    resampled = np.stack([resample_poses(tp / tp[-1], pp, progress) for tp, pp in paths])
    return progress * float(np.mean([tp[-1] for tp, _ in paths])), _mean_poses(resampled), resampled


def _aligned_leader_mean(leaders) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Return the leaders' mean path over normalised time, each first moved and turned onto the first one's start."""
    first = leaders[0][1][0]
    moved = []
    for tl, pl in leaders:
        turn = np.tile(quat.multiply(first[3:], quat.conjugate(pl[0, 3:])), (len(pl), 1))
        m = pl.copy()
        m[:, :3] = first[:3] + quat.rotate(turn, pl[:, :3] - pl[0, :3])
        m[:, 3:] = quat.make_continuous(quat.multiply(turn, pl[:, 3:]))
        moved.append((tl, m))
    t, mean, _ = _time_normalised_mean(moved)
    return t, mean


def _own_rollout(primitive: PosePrimitive, n: int) -> NDArray[np.float64]:
    """Return a primitive's own rollout over its demonstrated progress on ``n`` samples (left at its start)."""
    primitive.start()
    out, _ = primitive.rollout_progress(np.linspace(0.0, 1.0, n))
    primitive.start()
    return out


def _rerun(model: CCDMP, t, follower, leader, end) -> dict:
    """Return one demonstration's errors when the model runs with its leader from its start."""
    f, _, _ = model.rollout(t, leader_poses=leader, follower_start=follower[0])
    return {"rmse_m": pose_rmse(f[:end], follower[:end])[0],
            "end_error_m": float(np.linalg.norm(f[end - 1, :3] - follower[end - 1, :3])),
            "duration_s": float(t[end - 1])}


def _mean_poses(paths: NDArray[np.float64]) -> NDArray[np.float64]:
    """Return the sample-by-sample mean of pose paths (k, n, 7): positions averaged, orientations by eigenvector."""
    out = np.empty(paths.shape[1:])
    out[:, :3] = paths[:, :, :3].mean(axis=0)
    for j in range(paths.shape[1]):
        out[j, 3:] = mean_quaternion(paths[:, j, 3:])
    out[:, 3:] = quat.make_continuous(out[:, 3:])
    return out


def _refusal_hint(observed_leader: bool, frame: LeaderFrame) -> str:
    """Say what to change when a follower is not reproduced: the leader's frame, or the clip and the basis."""
    if observed_leader and frame.attachment != "position" and frame.orientation_cutoff_hz is None:
        return ("a tracked leader's orientation noise swings the follower's path at its lever arm: try "
                "--leader-frame position or heading, or --leader-cutoff 1, or cut the clip (--start, --end)")
    return "try more basis functions (--basis), a longer --smoothing, or cut the clip (--start, --end)"


def _check_options(mode: str, n_basis: int, has_leader: bool) -> None:
    """
    Refuse an unknown mode, a bad number of basis functions, or a missing leader demonstration.

    Only ``discrete-periodic`` is decomposed from the follower's alone.
    """
    if mode not in MODES:
        raise CCDMPError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    if not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
        raise CCDMPError(f"number of basis functions must be an integer >= 2, got {n_basis!r}")
    if not has_leader and mode != "discrete-periodic":
        raise CCDMPError(f"mode {mode} needs a leader demonstration (only discrete-periodic is decomposed)")


def _on_even_grid(follower: PoseSamples, leader: PoseSamples | None, n_basis: int, samples: int | None = None
                  ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64] | None]:
    """
    Return the demonstration checked and resampled onto one even grid over the time both cover.

    Returns the grid ``t`` (n,) in seconds since its start (bag stamps are ~1.7e9 s, where float64
    resolves only ~2e-7 s and a grid in absolute time would not be even), the follower's poses
    (n, 7) and the leader's (n, 7, or None without a leader). ``n`` is ``samples``, by default
    the follower's number of samples in the common time.
    """
    tf, pf = check_poses(*follower, what="follower")
    if leader is not None:
        tl, pl = check_poses(*leader, what="leader")
        t0, t1 = max(tf[0], tl[0]), min(tf[-1], tl[-1])
        if t1 - t0 <= 0:
            raise CCDMPError("leader and follower demonstrations do not overlap in time")
        n = samples or int(np.sum((tf >= t0) & (tf <= t1)))
    else:
        t0, t1 = tf[0], tf[-1]
        n = samples or tf.size
    if n < n_basis:
        raise CCDMPError(f"demonstration has {n} samples, fewer than the {n_basis} basis functions")
    t = np.linspace(0.0, t1 - t0, n)
    leader_poses = None if leader is None else resample_poses(tl - t0, pl, t)
    return t, resample_poses(tf - t0, pf, t), leader_poses


@dataclass
class _Parts:
    """
    The leader's poses on the grid, and what a decomposition measured of the follower's pattern.

    Its amplitude and tempo over the leader's progress and the phase of every sample (cycles).
    """

    leader: NDArray[np.float64]
    amplitude: AmplitudeProfile | None = None
    tempo: TempoProfile | None = None
    phase: NDArray[np.float64] | None = None


def _decomposed(t: NDArray[np.float64], follower: NDArray[np.float64], report: dict) -> _Parts:
    """
    Split one discrete-periodic trajectory (n, 7) into a discrete leader and a periodic follower's profiles.

    The measured profiles come from :func:`ccdmp_ros.core.decomposition.decompose`; adds the
    frequency, the window and the frequency drift to ``report``.
    """
    dec = decompose(t, follower[:, :3])
    q_mean = mean_quaternion(follower[:, 3:])
    r = quat.log(quat.multiply(follower[:, 3:], quat.conjugate(q_mean)))
    leader = np.hstack([dec.discrete, quat.multiply(quat.exp(moving_average(r, dec.window)), q_mean)])
    report.update(frequency_hz=dec.frequency, window=round(float(dec.window), 3),
                  frequency_drift_pct=100.0 * dec.frequency_drift)
    # the follower's periods are cut on the measured phase; its tempo over the leader's progress
    return _Parts(leader, AmplitudeProfile(dec.amplitude_progress, dec.amplitude_gain),
                  TempoProfile(dec.tempo_progress, dec.tempo_gain), dec.phase)


def _fit_leader(kind: str, t: NDArray[np.float64], leader: NDArray[np.float64], n_basis: int, scaling: str,
                window: int, report: dict) -> PosePrimitive:
    """Return the leader's pose primitive; a periodic one adds ``leader_frequency_hz`` to ``report``."""
    if kind == "discrete":
        return PosePrimitive.fit("discrete", t, leader, n_basis, scaling=scaling, smoothing_window=window)
    frequency = _frequency_of(t, leader)
    report["leader_frequency_hz"] = frequency
    return fit_periodic_poses(t, leader, n_basis, frequency)


def _fit_follower(kind: str, t: NDArray[np.float64], local: NDArray[np.float64], n_basis: int, scaling: str,
                  window: int, parts: _Parts, report: dict) -> PosePrimitive:
    """
    Return the follower's pose primitive from its poses in the leader's frame (n, 7).

    A periodic one is learned at unit amplitude when a profile restores the amplitude over the leader's progress, and
    adds ``frequency_hz`` to ``report`` (a decomposition's, else measured).
    """
    if kind == "discrete":
        return PosePrimitive.fit("discrete", t, local, n_basis, scaling=scaling, smoothing_window=window)
    frequency = report.get("frequency_hz") or _frequency_of(t, local)
    report["frequency_hz"] = frequency
    target = local
    if parts.amplitude is not None:
        g_t = np.array([parts.amplitude(s) for s in (t - t[0]) / (t[-1] - t[0])])
        c = local[:, :3].mean(axis=0)
        target = local.copy()
        target[:, :3] = c + (local[:, :3] - c) / g_t[:, None]
    return fit_periodic_poses(t, target, n_basis, frequency, phase=parts.phase)


def pose_rmse(a: NDArray[np.float64], b: NDArray[np.float64]) -> tuple[float, float]:
    """Position (m) and orientation (degrees) RMSE between pose trajectories (n, 7)."""
    p = float(np.sqrt(np.mean(np.sum((a[:, :3] - b[:, :3]) ** 2, axis=1))))
    return p, float(np.degrees(np.sqrt(np.mean(angle_between(a[:, 3:], b[:, 3:]) ** 2))))


def reproduction_errors(model: CCDMP, t: NDArray[np.float64], leader: NDArray[np.float64],
                        follower: NDArray[np.float64], follower_samples: int | None = None) -> dict[str, float]:
    """
    Measured reproduction errors of a learned model on its demonstration (see :func:`learn_ccdmp`).

    The leader primitive rolled out on its own, the follower with the demonstrated leader where it is an observed agent
    (as at run time), else with the primitive; the follower over its first ``follower_samples`` (default all): the
    part of the clip its primitive learned (up to where its local motion ends).
    """
    lead0 = model.levels[0]
    out = {}
    observed = lead0.observed
    rep, rep_leader, _ = model.rollout(t, leader_poses=leader if observed else None)
    k = follower.shape[0] if follower_samples is None else int(follower_samples)
    out["rmse_m"], out["follower_orientation_rmse_deg"] = pose_rmse(rep[:k], follower[:k])
    if observed:
        # the leader primitive itself, not the observed poses the rollout was given
        pp = lead0.primitive
        pp.start()
        rep_leader, _ = pp.rollout_progress(np.linspace(0.0, (t[-1] - t[0]) / lead0.duration, t.size))
        pp.start()
    out["leader_rmse_m"], out["leader_orientation_rmse_deg"] = pose_rmse(rep_leader, leader)
    return out


def check_reproduction(report: dict, hint: str = "") -> None:
    """
    Refuse a model whose primitives do not reproduce the demonstration.

    The position limit is :data:`MAX_RMSE_M`, or the follower's ``rmse_limit_m`` when its own jitter
    makes that larger (:func:`jitter_limit`); ``hint`` (what to change) ends a follower's refusal.
    """
    for who, p_key, q_key in (("leader", "leader_rmse_m", "leader_orientation_rmse_deg"),
                              ("follower", "rmse_m", "follower_orientation_rmse_deg")):
        limit = report.get("rmse_limit_m", MAX_RMSE_M) if who == "follower" else MAX_RMSE_M
        if report[p_key] > limit or report[q_key] > MAX_RMSE_DEG:
            tail = f"; {hint}" if hint and who == "follower" else ""
            raise CCDMPError(f"the fitted {who} primitive reproduces the demonstration only within "
                             f"{report[p_key] * 1000:.0f} mm and {report[q_key]:.1f} degrees RMSE "
                             f"(limits {limit * 1000:.0f} mm, {MAX_RMSE_DEG:g} degrees): not saved{tail}")


def jitter_limit(t: NDArray[np.float64], positions: NDArray[np.float64]) -> tuple[float, float]:
    """
    Return a demonstration's jitter (m) and the reproduction limit it allows (m).

    The jitter is the RMS distance of the positions (n, 3) from their centred moving average over
    :data:`JITTER_WINDOW_S`: tracking noise and tremor, which a primitive smooths and must not be
    refused for (a body tracker's wrist: 20-50 mm). The limit is
    ``max(MAX_RMSE_M, min(JITTER_FACTOR * jitter, MAX_JITTER_LIMIT_M))``.
    """
    dt = float(t[1] - t[0])
    w = max(3, int(round(JITTER_WINDOW_S / dt)) | 1)
    if positions.shape[0] <= w:
        return 0.0, MAX_RMSE_M
    jitter = float(np.sqrt(np.mean(np.sum((positions - moving_average(positions, w)) ** 2, axis=1))))
    return jitter, max(MAX_RMSE_M, min(JITTER_FACTOR * jitter, MAX_JITTER_LIMIT_M))
