"""Learning a CCDMP from one demonstration (Sec. III-E).

The leader's DMP is learned directly from the leader's trajectory; the follower's local DMP from
the follower's states expressed in the leader's frame. A discrete-periodic demonstration given as
one trajectory is first decomposed (:mod:`ccdmp_ros.decomposition`) into a discrete leader and a
periodic follower. Timestamps may be uneven: both trajectories are resampled onto one even grid
(cubic splines for positions, slerp for orientations) before smoothed differentiation.
"""
import numpy as np

from ccdmp_ros import quaternion as quat
from ccdmp_ros.ccdmp import MODES, CCDMP, AmplitudeProfile, Level
from ccdmp_ros.decomposition import average_period, decompose, dominant_frequency, moving_average
from ccdmp_ros.errors import CCDMPError
from ccdmp_ros.pose_dmp import PosePrimitive, mean_quaternion
from ccdmp_ros.trajectory import check_poses, resample_poses


def smoothing_window(n):
    """Savitzky-Golay window for the derivatives: about 2 % of the samples, odd, at least 5."""
    return max(5, (n // 50) | 1)


def local_poses(leader, follower):
    """The follower's poses (n, 7) in the leader's frame: ``T_leader^-1 T_follower``."""
    qi = quat.conjugate(leader[:, 3:])
    return np.hstack([quat.rotate(qi, follower[:, :3] - leader[:, :3]),
                      quat.make_continuous(quat.multiply(qi, follower[:, 3:]))])


def _frequency_of(t, poses):
    q = poses[:, 3:]
    r = quat.log(quat.multiply(q, quat.conjugate(mean_quaternion(q))))
    return dominant_frequency(t, np.hstack([poses[:, :3], 0.05 * r]))  # 0.05 m per rad


def fit_periodic_poses(t, poses, n_basis, frequency):
    """A periodic pose primitive from a trajectory of several periods (Sec. III-E, IV-B).

    The periods are cut and averaged into one mean cycle (positions, and orientations as rotation
    vectors about their mean), which is differentiated as a periodic signal and fitted.
    """
    q = quat.make_continuous(poses[:, 3:])
    q_mean = mean_quaternion(q)
    r = quat.log(quat.multiply(q, quat.conjugate(q_mean)))
    cycle = average_period(t, np.hstack([poses[:, :3], r]), frequency, samples=None)
    if cycle.shape[0] < 2 * n_basis:
        cycle = average_period(t, np.hstack([poses[:, :3], r]), frequency, samples=2 * n_basis)
    m = cycle.shape[0]
    t_cycle = np.arange(m) / (m * frequency)
    cycle_poses = np.hstack([cycle[:, :3], quat.multiply(quat.exp(cycle[:, 3:]), q_mean)])
    return PosePrimitive.fit("periodic", t_cycle, cycle_poses, n_basis, frequency=frequency,
                             smoothing_window=max(5, (m // 16) | 1))


def learn_ccdmp(mode, follower, leader=None, n_basis=30, samples=None):
    """Fit a :class:`~ccdmp_ros.ccdmp.CCDMP` of ``mode`` from one demonstration.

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

    Returns
    -------
    model : CCDMP
    report : dict
        ``mode``, ``samples``, ``rmse_m`` (reproduction error of the follower's global position),
        ``frequency_hz`` where a primitive is periodic, ``window`` for a decomposition.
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
    win = smoothing_window(n)
    report = {"mode": mode, "samples": int(n)}
    observed = leader is not None
    profile = None
    if leader is None:
        if mode != "discrete-periodic":
            raise CCDMPError(f"mode {mode} needs a leader demonstration (only discrete-periodic is decomposed)")
        dec = decompose(t, F[:, :3])
        q_mean = mean_quaternion(F[:, 3:])
        r = quat.log(quat.multiply(F[:, 3:], quat.conjugate(q_mean)))
        r_smooth = moving_average(r, dec.window)
        L = np.hstack([dec.discrete, quat.multiply(quat.exp(r_smooth), q_mean)])
        report.update(frequency_hz=dec.frequency, window=int(dec.window))
        profile = AmplitudeProfile(dec.amplitude_progress, dec.amplitude_gain)
    else:
        L = resample_poses(tl - t0, pl, t)
    local = local_poses(L, F)
    fit_kw = dict(smoothing_window=win)
    if leader_kind == "discrete":
        lead = PosePrimitive.fit("discrete", t, L, n_basis, **fit_kw)
    else:
        f_l = _frequency_of(t, L)
        lead = fit_periodic_poses(t, L, n_basis, f_l)
        report["leader_frequency_hz"] = f_l
    if follower_kind == "discrete":
        fol = PosePrimitive.fit("discrete", t, local, n_basis, **fit_kw)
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
        fol = fit_periodic_poses(t, target, n_basis, f_f)
    levels = [Level(lead, observed=observed, name="leader"),
              Level(fol, amplitude_profile=profile, name="follower")]
    model = CCDMP(levels)
    model.demonstration = {"t": t, "leader": L, "follower": F}
    rep, rep_leader, _ = model.rollout(t, leader_poses=L if observed else None)
    report["rmse_m"] = float(np.sqrt(np.mean(np.sum((rep[:, :3] - F[:, :3]) ** 2, axis=1))))
    report["leader_rmse_m"] = float(np.sqrt(np.mean(np.sum((rep_leader[:, :3] - L[:, :3]) ** 2, axis=1))))
    return model, report
