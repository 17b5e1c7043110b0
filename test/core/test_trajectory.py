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
Demonstration signals: derivatives exact on polynomials, resampling exact on cubics, refusals naming the sample.

Second-order central differences are exact for quadratics and the cubic Savitzky-Golay filter for
cubics (its ends fitted with cubics too), so the derivatives of such a signal are known exactly.
"""
import math

import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.trajectory import (check_poses, check_times, check_values, derivatives, DIRECT_WINDOW,
                                       moving_start, resample_poses, REST_SPEED)


def cubic_path(x):
    """Return positions (n, 3) along a cubic in time ``x`` (n,)."""
    return np.column_stack([x ** 3 - x, 0.5 * x ** 2, np.ones_like(x)])


def test_central_differences_are_exact_for_a_quadratic_up_to_the_ends():
    dt = 0.01
    t = np.arange(201) * dt
    y = np.column_stack([0.3 + 0.5 * t - 0.7 * t ** 2, 1.0 - 2.0 * t ** 2])
    dy, ddy = derivatives(y, dt)
    assert np.abs(dy - np.column_stack([0.5 - 1.4 * t, -4.0 * t])).max() < 1e-12
    assert np.abs(ddy - [-1.4, -4.0]).max() < 1e-10


@pytest.mark.parametrize("window, seconds", [(11, 2.0), (31, 2.0), (DIRECT_WINDOW + 46, 20.0)])
def test_the_cubic_smoothing_filter_differentiates_a_cubic_exactly(window, seconds):
    dt = 0.01
    t = np.arange(int(round(seconds / dt)) + 1) * dt
    y = np.column_stack([0.3 + 0.5 * t - 0.7 * t ** 2 + 0.04 * t ** 3, 0.01 * t ** 3])
    dy, ddy = derivatives(y, dt, smoothing_window=window)  # the last one by FFT
    true_dy = np.column_stack([0.5 - 1.4 * t + 0.12 * t ** 2, 0.03 * t ** 2])
    true_ddy = np.column_stack([-1.4 + 0.24 * t, 0.06 * t])
    assert np.abs(dy - true_dy).max() < 1e-10 * np.abs(true_dy).max()
    assert np.abs(ddy - true_ddy).max() < 1e-9 * np.abs(true_ddy).max()


def test_one_period_wraps_around_so_its_first_and_last_samples_are_differentiated_too():
    period, n = 0.8, 200
    t = np.arange(n) * period / n  # one period, without its repeated end
    w = 2.0 * math.pi / period
    y = np.column_stack([np.sin(w * t), 0.2 * np.cos(2.0 * w * t)])
    dy, ddy = derivatives(y, period / n, periodic=True)
    true_dy = np.column_stack([w * np.cos(w * t), -0.4 * w * np.sin(2.0 * w * t)])
    true_ddy = np.column_stack([-w * w * np.sin(w * t), -0.8 * w * w * np.cos(2.0 * w * t)])
    assert np.abs(dy - true_dy).max() < 1e-6 * np.abs(true_dy).max()
    assert np.abs(ddy - true_ddy).max() < 2e-3 * np.abs(true_ddy).max()
    assert dy[0, 0] == pytest.approx(w, rel=1e-6) and dy[-1, 1] == pytest.approx(true_dy[-1, 1], rel=1e-5)
    with pytest.raises(CCDMPError, match="one period of 5 samples is too short to differentiate"):
        derivatives(y[:5], period / n, periodic=True)


@pytest.mark.parametrize("times, words", [
    ([[0.0, 1.0]], "leader times: expected a 1-D array, got shape (1, 2)"),
    ([0.0], "leader times: need at least 2 samples, got 1"),
    ([0.0, 1.0, np.nan, 3.0], "leader times: NaN or Inf at sample 2"),
    ([0.0, 1.0, 2.0, 2.0, 3.0], "leader times: not strictly increasing at sample 3"),
    ([0.0, 1.0, 0.5], "leader times: not strictly increasing at sample 2"),
])
def test_bad_times_are_refused_naming_the_sample(times, words):
    with pytest.raises(CCDMPError) as e:
        check_times(times, "leader times")
    assert str(e.value) == words


def test_values_are_columns_of_samples_and_bad_ones_are_refused_naming_the_sample():
    assert check_values([1.0, 2.0, 3.0], 3).shape == (3, 1), "a 1-D signal is one column"
    with pytest.raises(CCDMPError, match=r"^follower positions: NaN or Inf at sample 1$"):
        check_values([[1.0, 2.0], [np.inf, 0.0], [1.0, 1.0]], 3, "follower positions")
    with pytest.raises(CCDMPError, match=r"^positions: expected 3 samples of shape \(n, d\), got shape \(1, 2\)$"):
        check_values([[1.0, 2.0]], 3)


def test_checked_poses_have_continuous_unit_quaternions():
    t = np.linspace(0.0, 1.0, 5)
    q = quat.exp(np.column_stack([np.zeros((5, 2)), np.linspace(0.0, 0.5, 5)]))  # a turn about z
    flipped = q.copy()
    flipped[1::2] *= -1.0  # the same rotations, every other one of the opposite sign
    flipped[2] *= 3.0  # and one not normalised
    _, poses = check_poses(t, np.hstack([np.zeros((5, 3)), flipped]))
    assert np.abs(poses[:, 3:] - q).max() < 1e-15
    bad = np.hstack([np.zeros((5, 3)), q])
    bad[3, 3:] = 0.0
    with pytest.raises(CCDMPError, match="^robot poses: pose 3 has a zero quaternion"):
        check_poses(t, bad, "robot poses")
    with pytest.raises(CCDMPError, match=r"^poses: expected 5 samples of shape \(n, 7\), got shape \(4, 7\)$"):
        check_poses(t, bad[:4])


def test_resampling_is_exact_for_a_cubic_path_and_a_constant_turn_and_holds_the_ends():
    t = np.linspace(0.0, 2.0, 21)
    yaw = 0.8 * t  # 0.8 rad/s about z
    poses = np.hstack([cubic_path(t), np.column_stack([np.zeros((21, 2)), np.sin(yaw / 2), np.cos(yaw / 2)])])
    assert np.abs(resample_poses(t, poses, t) - poses).max() < 1e-15
    t_new = np.array([-0.5, 0.05, 0.333, 1.0, 1.97, 2.0, 2.5])
    got = resample_poses(t, poses, t_new)
    held = np.clip(t_new, 0.0, 2.0)  # before the first and after the last sample: the end poses
    assert np.abs(got[:, :3] - cubic_path(held)).max() < 1e-12, "a not-a-knot spline reproduces a cubic"
    assert np.allclose(2.0 * np.arctan2(got[:, 5], got[:, 6]), 0.8 * held, rtol=0.0, atol=1e-12)
    assert np.allclose(np.linalg.norm(got[:, 3:], axis=1), 1.0, rtol=0.0, atol=1e-15)


@pytest.mark.parametrize("window", [5, 11, DIRECT_WINDOW + 46])
def test_held_ends_continue_a_moving_end_at_its_velocity_and_a_resting_end_at_rest(window):
    """
    ``hold_ends`` extends each end along its straight-line fit: no invented stop at a clip's moving ends.

    A motion at constant velocity is differentiated exactly up to its ends (holding rest there put a
    deceleration of v / (half a window) into the second derivative); a signal at rest at its ends has zero
    derivatives there, as before.
    """
    dt = 0.01
    t = np.arange(1001) * dt
    y = np.column_stack([0.3 + 1.0 * t, -0.5 * t, np.ones_like(t)])
    dy, ddy = derivatives(y, dt, smoothing_window=window, hold_ends=True)
    assert np.abs(dy - [1.0, -0.5, 0.0]).max() < 1e-9 and np.abs(ddy).max() < 1e-6
    assert moving_start(y, dt, window).tolist() == [True, True, False]
    slow = y * [REST_SPEED / 2.0, 0.0, 1.0]  # 2.5 cm/s: noise-level, held at rest
    assert not moving_start(slow, dt, window).any()
    s = np.clip((t - 4.0) / 2.0, 0.0, 1.0)  # longer at rest than the longest window
    rest = np.column_stack([10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5, 0 * t, 0 * t])  # at rest at both ends
    dy, ddy = derivatives(rest, dt, smoothing_window=window, hold_ends=True)
    assert np.abs(dy[[0, -1]]).max() < 1e-12 and np.abs(ddy[[0, -1]]).max() < 1e-9
