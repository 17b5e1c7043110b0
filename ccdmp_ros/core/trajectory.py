"""Demonstration signals: validation, resampling onto an even grid, smoothed derivatives."""
import numpy as np
from scipy.interpolate import CubicSpline
from scipy.signal import savgol_filter

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError


def check_times(t, what="times"):
    """Finite, strictly increasing sample times (n,) or a :class:`CCDMPError` naming the row."""
    t = np.asarray(t, dtype=float)
    if t.ndim != 1:
        raise CCDMPError(f"{what}: expected a 1-D array, got shape {t.shape}")
    if t.size < 2:
        raise CCDMPError(f"{what}: need at least 2 samples, got {t.size}")
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        raise CCDMPError(f"{what}: NaN or Inf at sample {int(bad[0])}")
    bad = np.flatnonzero(np.diff(t) <= 0)
    if bad.size:
        raise CCDMPError(f"{what}: not strictly increasing at sample {int(bad[0]) + 1}")
    return t


def check_values(y, n, what="positions"):
    """Finite values (n, d) or a :class:`CCDMPError` naming the sample."""
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    if y.ndim != 2 or y.shape[0] != n:
        raise CCDMPError(f"{what}: expected {n} samples of shape (n, d), got shape {y.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(y), axis=1))
    if bad.size:
        raise CCDMPError(f"{what}: NaN or Inf at sample {int(bad[0])}")
    return y


def check_poses(t, poses, what="poses"):
    """Validate a pose trajectory: times (n,), poses (n, 7) x y z qx qy qz qw; returns unit quats."""
    t = check_times(t, f"{what} times")
    p = check_values(poses, t.size, what)
    if p.shape[1] != 7:
        raise CCDMPError(f"{what}: expected 7 columns x,y,z,qx,qy,qz,qw, got {p.shape[1]}")
    q = quat.normalize(p[:, 3:], what)
    return t, np.hstack([p[:, :3], quat.make_continuous(q)])


def resample_poses(t, poses, t_new):
    """Poses at ``t_new``: cubic splines for position, slerp for orientation."""
    pos = CubicSpline(t, poses[:, :3], axis=0)(np.clip(t_new, t[0], t[-1]))
    return np.hstack([pos, quat.slerp(t_new, t, poses[:, 3:])])


def derivatives(y, dt, smoothing_window=None, hold_ends=False, periodic=False):
    """First and second time derivatives of evenly sampled ``y`` (n, d).

    With ``smoothing_window`` (odd number of samples) a cubic Savitzky-Golay filter smooths the
    noise and differentiates in one pass; without, second-order central differences are used.
    With ``hold_ends`` the signal is extended by one window of rest at its first and last value
    (a discrete demonstration starts and ends at rest), so that the ends are smoothed with
    centred windows too instead of extrapolated polynomials, which amplify noise several times.
    With ``periodic`` the samples are one period of a periodic signal and wrap around.
    """
    if periodic:
        w = max(5, int(smoothing_window or 5) | 1)
        if y.shape[0] <= w:
            raise CCDMPError(f"one period of {y.shape[0]} samples is too short to differentiate")
        dy = savgol_filter(y, w, 3, deriv=1, delta=dt, axis=0, mode="wrap")
        ddy = savgol_filter(y, w, 3, deriv=2, delta=dt, axis=0, mode="wrap")
        return dy, ddy
    n = y.shape[0]
    if smoothing_window and smoothing_window >= 5 and n > smoothing_window:
        w = int(smoothing_window) | 1
        if hold_ends:
            ext = np.concatenate([np.repeat(y[:1], w, axis=0), y, np.repeat(y[-1:], w, axis=0)])
            dy = savgol_filter(ext, w, 3, deriv=1, delta=dt, axis=0, mode="interp")[w:w + n]
            ddy = savgol_filter(ext, w, 3, deriv=2, delta=dt, axis=0, mode="interp")[w:w + n]
            return dy, ddy
        dy = savgol_filter(y, w, 3, deriv=1, delta=dt, axis=0, mode="interp")
        ddy = savgol_filter(y, w, 3, deriv=2, delta=dt, axis=0, mode="interp")
        return dy, ddy
    dy = np.gradient(y, dt, axis=0, edge_order=2)
    ddy = np.gradient(dy, dt, axis=0, edge_order=2)
    return dy, ddy
