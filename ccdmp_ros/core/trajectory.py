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

"""Demonstration signals: validation, resampling onto an even grid, smoothed derivatives."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import CubicSpline
from scipy.signal import oaconvolve, savgol_coeffs, savgol_filter

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import normalize_poses

__all__ = ["check_times", "check_values", "check_poses", "resample_poses", "derivatives", "DIRECT_WINDOW",
           "REST_SPEED", "moving_start"]

#: Speed (m/s for positions, rad/s for rotation vectors) under which a demonstration's end is at rest
#: (:func:`derivatives` with ``hold_ends``): 5 cm/s is a tracker's noise over a derivative window, not
#: motion (a clip cut out of a handover moves at about 1 m/s at its ends).
REST_SPEED = 0.05
#: Longest Savitzky-Golay window (samples) convolved directly; longer ones by FFT. Direct convolution
#: costs n * window, and the default window grows with the sampling rate (0.1 s): 1e6 samples over
#: 10 s are a 10001-sample window, 1e10 operations; by FFT it is n log n.
DIRECT_WINDOW = 255


def check_times(t: ArrayLike, what: str = "times") -> NDArray[np.float64]:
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


def check_values(y: ArrayLike, n: int, what: str = "positions") -> NDArray[np.float64]:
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


def check_poses(t: ArrayLike, poses: ArrayLike,
                what: str = "poses") -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Return a pose trajectory checked: times (n,) and poses (n, 7) with continuous unit quaternions.

    Times as :func:`check_times`, poses ``x y z qx qy qz qw`` as
    :func:`ccdmp_ros.core.poses.normalize_poses`, with unit quaternions made continuous (no sign
    flips between samples).
    """
    t = check_times(t, f"{what} times")
    p = np.asarray(poses, dtype=float)
    if p.ndim != 2 or p.shape[0] != t.size:
        raise CCDMPError(f"{what}: expected {t.size} samples of shape (n, 7), got shape {p.shape}")
    p = normalize_poses(p, what)
    p[:, 3:] = quat.make_continuous(p[:, 3:])
    return t, p


def resample_poses(t: NDArray[np.float64], poses: NDArray[np.float64],
                   t_new: ArrayLike) -> NDArray[np.float64]:
    """Poses at ``t_new``: cubic splines for position, slerp for orientation."""
    pos = CubicSpline(t, poses[:, :3], axis=0)(np.clip(t_new, t[0], t[-1]))
    return np.hstack([pos, quat.slerp(t_new, t, poses[:, 3:])])


def derivatives(y: NDArray[np.float64], dt: float, smoothing_window: int | None = None, hold_ends: bool = False,
                periodic: bool = False) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    First and second time derivatives of evenly sampled ``y`` (n, d).

    With ``smoothing_window`` (odd number of samples) a cubic Savitzky-Golay filter smooths the
    noise and differentiates in one pass; without, second-order central differences are used.
    With ``hold_ends`` the signal is extended past each end by one window that continues the
    end's motion (:func:`_continued`), so that the ends are smoothed with centred windows too
    instead of extrapolated cubics, which amplify the noise there: per column, the least-squares
    straight line through the window's samples at that end, or rest at the end's sample where that
    line's speed is under :data:`REST_SPEED` (a demonstration at rest at an end, as a discrete
    demonstration was always assumed to be). A clip cut out of a motion (a tracked handover that
    starts or ends moving) thus goes on at the velocity it had instead of being stopped within
    half a window, which put a deceleration into ``ddy`` that was never demonstrated (and that a
    discrete DMP's fit, where the features are only ``u ~ 0.01`` at the end, turned into weights
    of 2e4). A straight line rather than the point reflection about the end sample: a clip that
    sets off abruptly from near rest (real handovers) keeps its acceleration instead of its odd
    mirror image. Rest below the threshold: noise continued as a velocity made a primitive that
    starts at rest blend into a motion that was not there (0.1-0.4 mm per cm/s).
    With ``periodic`` the samples are one period of a periodic signal and wrap around.
    """
    if periodic:
        w = max(5, int(smoothing_window or 5) | 1)
        if y.shape[0] <= w:
            raise CCDMPError(f"one period of {y.shape[0]} samples is too short to differentiate")
        return _savgol(y, w, 1, dt, "wrap"), _savgol(y, w, 2, dt, "wrap")
    n = y.shape[0]
    if smoothing_window and smoothing_window >= 5 and n > smoothing_window:
        w = int(smoothing_window) | 1
        if hold_ends:
            m = min(w, n - 1)  # samples added past each end
            ext = np.concatenate([_continued(y[:w], m, dt), y, _continued(y[:-w - 1:-1], m, dt)[::-1]])
            return _savgol(ext, w, 1, dt, "interp")[m:m + n], _savgol(ext, w, 2, dt, "interp")[m:m + n]
        return _savgol(y, w, 1, dt, "interp"), _savgol(y, w, 2, dt, "interp")
    dy = np.gradient(y, dt, axis=0, edge_order=2)
    ddy = np.gradient(dy, dt, axis=0, edge_order=2)
    return dy, ddy


def _continued(window: NDArray[np.float64], m: int, dt: float) -> NDArray[np.float64]:
    """
    Return the ``m`` samples before ``window`` (w, d) (its first samples at the end) continuing its motion.

    Per column, the least-squares line ``a + b k`` through the window's samples ``k = 0 .. w - 1``,
    at ``k = -m .. -1``; a column whose slope is under :data:`REST_SPEED` (``|b| / dt``) is at rest
    there and is held at its first sample instead, as a discrete demonstration's ends always were
    (tracking noise is no motion to continue). For the end of a signal, pass its last samples
    reversed and reverse the result.
    """
    w = window.shape[0]
    k = np.arange(w, dtype=float) - (w - 1) / 2.0
    mean = window.mean(axis=0)
    b = (k @ (window - mean)) / float(k @ k)
    line = mean + (np.arange(-m, 0, dtype=float) - (w - 1) / 2.0)[:, None] * b
    return np.where(np.abs(b) < REST_SPEED * dt, window[0], line)


def moving_start(y: NDArray[np.float64], dt: float, smoothing_window: int | None = None) -> NDArray[np.bool_]:
    """
    Return which columns of ``y`` (n, d) move at the first sample, as :func:`derivatives` with ``hold_ends`` decides.

    A column moves when the least-squares line through its first ``smoothing_window`` samples (at
    least 5) is at least :data:`REST_SPEED` fast.
    """
    w = min(max(5, int(smoothing_window or 5) | 1), y.shape[0])
    k = np.arange(w, dtype=float) - (w - 1) / 2.0
    b = (k @ (y[:w] - y[:w].mean(axis=0))) / float(k @ k)
    return np.abs(b) >= REST_SPEED * dt


def _savgol(y: NDArray[np.float64], w: int, deriv: int, dt: float, mode: str) -> NDArray[np.float64]:
    """
    Return ``savgol_filter(y, w, 3, deriv, dt, axis=0, mode)`` for ``deriv`` >= 1, in n log n for long windows.

    Windows up to :data:`DIRECT_WINDOW` samples call scipy as it is. Longer ones convolve the same
    coefficients by FFT: over the samples whose window lies inside the signal (``interp``) or around
    the wrapped signal (``wrap``); the ``interp`` ends are cubics fitted to the first and last window,
    as scipy's. The signal's mean is taken out first (a derivative filter ignores it) so that the
    FFT's rounding is relative to the motion, not to where it happens.
    """
    if w <= DIRECT_WINDOW:
        return savgol_filter(y, w, 3, deriv=deriv, delta=dt, axis=0, mode=mode)
    c = savgol_coeffs(w, 3, deriv=deriv, delta=dt, use="conv")[:, None]
    h = w // 2
    centred = y - y.mean(axis=0)
    if mode == "wrap":
        # a period shorter than half the window wraps more than once, as scipy's padding does
        ext = np.take(centred, np.arange(-h, y.shape[0] + h) % y.shape[0], axis=0)
        return oaconvolve(ext, c, mode="valid", axes=0)
    out = np.empty_like(y)
    out[h:y.shape[0] - h] = oaconvolve(centred, c, mode="valid", axes=0)
    out[:h] = _edge_fit(y[:w], np.arange(h), deriv, dt)
    out[y.shape[0] - h:] = _edge_fit(y[-w:], np.arange(w - h, w), deriv, dt)
    return out


def _edge_fit(window: NDArray[np.float64], at: NDArray[np.intp], deriv: int, dt: float) -> NDArray[np.float64]:
    """Return derivative ``deriv`` at samples ``at`` of the cubic fitted to one window (scipy's ``interp`` ends)."""
    x = np.arange(window.shape[0], dtype=float)
    coeffs = np.polyfit(x, window, 3)  # (4, d), highest power first
    return np.stack([np.polyval(np.polyder(c, deriv), at) for c in coeffs.T], axis=1) / dt ** deriv
