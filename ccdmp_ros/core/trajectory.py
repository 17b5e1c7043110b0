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
from scipy.signal import savgol_filter

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import normalize_poses

__all__ = ["check_times", "check_values", "check_poses", "resample_poses", "derivatives"]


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
    With ``hold_ends`` the signal is extended by one window of rest at its first and last value
    (a discrete demonstration starts and ends at rest), so that the ends are smoothed with
    centred windows too instead of extrapolated polynomials, which amplify the noise there.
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
