"""Learning a CCDMP from one demonstration (Sec. III-E).

The leader's DMP is learned directly from the leader's trajectory; the follower's local DMP from
the follower's states expressed in the leader's frame. A discrete-periodic demonstration given as
one trajectory is first decomposed (:mod:`ccdmp_ros.core.decomposition`) into a discrete leader and a
periodic follower. Timestamps may be uneven: both trajectories are resampled onto one even grid
(cubic splines for positions, slerp for orientations) before smoothed differentiation.
"""
import math

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.ccdmp import MODES, CCDMP, AmplitudeProfile, Level, TempoProfile
from ccdmp_ros.core.decomposition import average_period, decompose, dominant_frequency, moving_average
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.pose_dmp import (MAX_TURN_DEG, PosePrimitive, largest_turn_deg, mean_quaternion,
                                unwrap_rotation_vectors)
from ccdmp_ros.core.trajectory import check_poses, resample_poses


#: Longest default Savitzky-Golay window (s): 2 % of a long demonstration would flatten its details.
MAX_DEFAULT_SMOOTHING_S = 0.1
#: A reproduction worse than this is a wrong model, refused rather than saved.
MAX_RMSE_M = 0.05
MAX_RMSE_DEG = 10.0


def smoothing_window(n, dt=None, smoothing_s=None):
    """Savitzky-Golay window (samples, odd, at least 5) for the derivatives of ``n`` samples ``dt``
    apart: ``smoothing_s`` seconds, by default 2 % of the duration but at most
    :data:`MAX_DEFAULT_SMOOTHING_S` (a 0.4 s window on a 20 s demonstration loses a fifth of a
    0.4 s dip; 0.1 s keeps it while still averaging sub-millimetre tracking noise)."""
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


def local_poses(leader, follower):
    """The follower's poses (n, 7) in the leader's frame: ``T_leader^-1 T_follower``."""
    qi = quat.conjugate(leader[:, 3:])
    return np.hstack([quat.rotate(qi, follower[:, :3] - leader[:, :3]),
                      quat.make_continuous(quat.multiply(qi, follower[:, 3:]))])


def _frequency_of(t, poses):
    q = poses[:, 3:]
    r = quat.log(quat.multiply(q, quat.conjugate(mean_quaternion(q))))
    return dominant_frequency(t, np.hstack([poses[:, :3], 0.05 * r]))  # 0.05 m per rad


def fit_periodic_poses(t, poses, n_basis, frequency, phase=None):
    """A periodic pose primitive from a trajectory of several periods (Sec. III-E, IV-B).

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


def learn_ccdmp(mode, follower, leader=None, n_basis=30, samples=None, leader_scaling="rotation",
                follower_scaling="approach", smoothing_s=None):
    """Fit a :class:`~ccdmp_ros.core.ccdmp.CCDMP` of ``mode`` from one demonstration.

    Parameters
    ----------
    mode : str
        One of ``discrete-discrete``, ``discrete-periodic``, ``periodic-discrete``,
        ``periodic-periodic``.
    follower, leader : tuple (t (n,), poses (n, 7))
        Timestamps (s) and global poses ``x y z qx qy qz qw``. Without a leader, only
        ``discrete-periodic`` is possible: the follower's trajectory is decomposed.
    n_basis : int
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
        (its clock follows the demonstration's tempo, :mod:`ccdmp_ros.core.canonical_clock`).

    Raises
    ------
    CCDMPError
        On bad input, and when a fitted primitive does not reproduce its demonstration (RMSE over
        :data:`MAX_RMSE_M` or :data:`MAX_RMSE_DEG`): never a silently wrong model.
    """
    if mode not in MODES:
        raise CCDMPError(f"unknown mode {mode!r}; expected one of {', '.join(MODES)}")
    if not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
        raise CCDMPError(f"number of basis functions must be an integer >= 2, got {n_basis!r}")
    leader_kind, follower_kind = mode.split("-")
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
    # work in seconds since the demonstration's start: bag stamps are ~1.7e9 s, where float64
    # resolves only ~2e-7 s and an even grid would not be even
    t = np.linspace(0.0, t1 - t0, n)
    tf = tf - t0
    F = resample_poses(tf, pf, t)
    win = smoothing_window(n, float(t[1] - t[0]), smoothing_s)
    report = {"mode": mode, "samples": int(n), "smoothing_s": round(win * float(t[1] - t[0]), 6)}
    observed = leader is not None
    profile = None
    pattern_phase = tempo = None
    if leader is None:
        if mode != "discrete-periodic":
            raise CCDMPError(f"mode {mode} needs a leader demonstration (only discrete-periodic is decomposed)")
        dec = decompose(t, F[:, :3])
        q_mean = mean_quaternion(F[:, 3:])
        r = quat.log(quat.multiply(F[:, 3:], quat.conjugate(q_mean)))
        r_smooth = moving_average(r, dec.window)
        L = np.hstack([dec.discrete, quat.multiply(quat.exp(r_smooth), q_mean)])
        report.update(frequency_hz=dec.frequency, window=round(float(dec.window), 3),
                      frequency_drift_pct=100.0 * dec.frequency_drift)
        profile = AmplitudeProfile(dec.amplitude_progress, dec.amplitude_gain)
        # the follower's periods are cut on the measured phase; its tempo over the leader's progress
        pattern_phase, tempo = dec.phase, (dec.tempo_progress, dec.tempo_gain)
    else:
        L = resample_poses(tl - t0, pl, t)
    local = local_poses(L, F)
    fit_kw = dict(smoothing_window=win)
    if leader_kind == "discrete":
        lead = PosePrimitive.fit("discrete", t, L, n_basis, scaling=leader_scaling, **fit_kw)
    else:
        f_l = _frequency_of(t, L)
        lead = fit_periodic_poses(t, L, n_basis, f_l)
        report["leader_frequency_hz"] = f_l
    if follower_kind == "discrete":
        fol = PosePrimitive.fit("discrete", t, local, n_basis, scaling=follower_scaling, **fit_kw)
    else:
        f_f = report.get("frequency_hz") or _frequency_of(t, local)
        report["frequency_hz"] = f_f
        target = local
        if profile is not None:
            # learn the pattern at unit amplitude; the profile restores it over the leader's progress
            g_t = np.array([profile(s) for s in (t - t[0]) / (t[-1] - t[0])])
            c = local[:, :3].mean(axis=0)
            target = local.copy()
            target[:, :3] = c + (local[:, :3] - c) / g_t[:, None]
        fol = fit_periodic_poses(t, target, n_basis, f_f, phase=pattern_phase)
    levels = [Level(lead, observed=observed, name="leader"),
              Level(fol, amplitude_profile=profile, name="follower",
                    tempo_profile=None if tempo is None else TempoProfile(*tempo))]
    model = CCDMP(levels)
    model.demonstration = {"t": t, "leader": L, "follower": F}
    report.update(reproduction_errors(model, t, L, F))
    check_reproduction(report)
    return model, report


def _pose_rmse(a, b):
    """Position (m) and orientation (degrees) RMSE between pose trajectories (n, 7)."""
    p = float(np.sqrt(np.mean(np.sum((a[:, :3] - b[:, :3]) ** 2, axis=1))))
    rel = quat.multiply(quat.conjugate(a[:, 3:]), b[:, 3:])
    ang = 2.0 * np.arctan2(np.linalg.norm(rel[:, :3], axis=1), np.abs(rel[:, 3]))
    return p, float(np.degrees(np.sqrt(np.mean(ang ** 2))))


def reproduction_errors(model, t, leader, follower):
    """Measured reproduction errors of a learned model on its demonstration (see
    :func:`learn_ccdmp`): the leader primitive rolled out on its own, the follower with the
    demonstrated leader where it is an observed agent (as at run time), else with the primitive."""
    lead0 = model.levels[0]
    out = {}
    observed = lead0.observed
    rep, rep_leader, _ = model.rollout(t, leader_poses=leader if observed else None)
    out["rmse_m"], out["follower_orientation_rmse_deg"] = _pose_rmse(rep, follower)
    if observed:
        # the leader primitive itself, not the observed poses the rollout was given
        pp = lead0.primitive
        pp.start()
        rep_leader, _ = pp.rollout_progress(np.linspace(0.0, (t[-1] - t[0]) / lead0.duration, t.size))
        pp.start()
    out["leader_rmse_m"], out["leader_orientation_rmse_deg"] = _pose_rmse(rep_leader, leader)
    return out


def check_reproduction(report):
    """Refuse a model whose primitives do not reproduce the demonstration."""
    for who, p_key, q_key in (("leader", "leader_rmse_m", "leader_orientation_rmse_deg"),
                              ("follower", "rmse_m", "follower_orientation_rmse_deg")):
        if report[p_key] > MAX_RMSE_M or report[q_key] > MAX_RMSE_DEG:
            raise CCDMPError(f"the fitted {who} primitive reproduces the demonstration only within "
                             f"{report[p_key] * 1000:.0f} mm and {report[q_key]:.1f} degrees RMSE "
                             f"(limits {MAX_RMSE_M * 1000:.0f} mm, {MAX_RMSE_DEG:g} degrees): not saved")
