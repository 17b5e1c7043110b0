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
Decomposition of discrete-periodic demonstrations (Sec.

III-E, IV-B): the moving average over a fractional period, few cycles, and a tempo that drifts (issue 6, items 4, 5 and
8).

Demonstrations as in ``test_core_learning.wiping``: a minimum-jerk discrete path with a
two-harmonic wiping pattern on top and 0.3 mm of noise, here at 100 Hz (the ROS default rate).
"""
import re

import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.decomposition import average_period, decompose, MIN_CYCLES, moving_average
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.periodic_dmp import PeriodicDMP

F_WIPE = 1.37


def min_jerk(s):
    return 10 * s**3 - 15 * s**4 + 6 * s**5


def pattern(phase):
    """Return the wiping pattern at ``phase`` (cycles), shape (n, 3): 40 mm wide, a second harmonic across."""
    w = 2 * np.pi * np.asarray(phase)
    return np.column_stack([0.04 * np.sin(w), 0.02 * np.sin(2 * w + 0.5), 0.005 * np.cos(w)])


def demo(T, f=F_WIPE, fs=100, seed=1, noise=0.0003, drift=0.0, bowed=False):
    """
    Return ``T`` s of a discrete path with the pattern at the tempo ``f (1 + drift sin(2 pi t / T))`` Hz.

    The path is 0.59 m minimum jerk, or 0.4 m bowed sideways by 0.15 m; the mean tempo is ``f``.
    Returns t, y, path and the true phase (cycles).
    """
    rng = np.random.default_rng(seed)
    t = np.linspace(0.0, T, int(round(T * fs)) + 1)
    s = t / T
    m = min_jerk(s)
    if bowed:
        path = np.array([0.3, -0.2, 0.4]) + np.column_stack([0.4 * m, 0.15 * np.sin(np.pi * m),
                                                             0.05 * (1 - np.cos(2 * np.pi * s))])
    else:
        path = np.array([0.3, -0.2, 0.4]) + np.outer(m, [0.5, 0.3, -0.1])
    phase = f * (t - drift * T / (2 * np.pi) * (np.cos(2 * np.pi * s) - 1))
    y = path + pattern(phase) + rng.normal(0.0, noise, (t.size, 3))
    return t, y, path, phase


def path_error(dec, path):
    return np.linalg.norm(dec.discrete - path, axis=1)


# --- item 4: one period of any number of samples ----------------------------------------------------

@pytest.mark.parametrize("P", [10.0, 20.0, 36.6])
def test_moving_average_cancels_one_period_of_an_even_or_fractional_number_of_samples(P):
    k = np.arange(600.0)
    trend = np.column_stack([0.001 * k, -0.0005 * k])
    y = trend + np.column_stack([0.04 * np.sin(2 * np.pi * k / P), 0.04 * np.cos(4 * np.pi * k / P + 0.3)])
    ma = moving_average(y, P)
    assert ma.shape == y.shape
    # an odd window of round(P) | 1 samples leaves 1-9 % of the pattern (2-4 mm of a 40 mm one)
    assert np.abs(ma - trend).max() < 5e-3 * 0.04, np.abs(ma - trend).max()
    assert np.allclose(moving_average(y[:, 0], P), ma[:, 0])


@pytest.mark.parametrize("f", [5.0, 10.0])
def test_even_samples_per_period_keep_the_pattern_out_of_the_leader(f):
    """20 and 10 samples per period at 100 Hz: the leader within 0.5 mm (was 2 and 4 mm)."""
    t, y, path, _ = demo(12.0, f)
    dec = decompose(t, y)
    assert abs(dec.window - 100.0 / f) < 1e-3 * 100.0 / f
    err = path_error(dec, path)
    P = int(100 / f)
    assert err[P:-P].max() < 0.5e-3, f"leader {err[P:-P].max() * 1e3:.2f} mm off the path"
    assert err.max() < 1e-3
    assert np.abs(dec.amplitude_gain - 1).max() < 0.02


def test_constant_tempo_wiping_is_unchanged():
    """The 12 s, 1.37 Hz wiping at 100 Hz: frequency, leader, flat amplitude and tempo profiles."""
    t, y, path, _ = demo(12.0)
    dec = decompose(t, y)
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.002
    assert isinstance(dec.window, float) and abs(dec.window - 100 / F_WIPE) < 0.2
    err = path_error(dec, path)
    assert err[73:-73].max() < 1e-3 and err.max() < 2e-3
    assert np.abs(dec.amplitude_gain - 1).max() < 0.01
    assert np.abs(dec.tempo_gain - 1).max() < 0.01 and dec.frequency_drift < 0.005
    assert dec.tempo_progress[0] == 0.0 and dec.tempo_progress[-1] == 1.0
    assert dec.phase[0] == 0.0 and np.all(np.diff(dec.phase) > 0)
    assert abs(dec.phase[-1] - dec.frequency * t[-1]) < 1e-9


# --- item 5: few cycles -------------------------------------------------------------------------------

@pytest.mark.parametrize("cycles, bowed", [(3.0, False), (3.2, False), (3.5, False), (4.0, False), (3.0, True)])
def test_three_to_four_cycles_decompose(cycles, bowed):
    """
    The module's stated bound from 3 cycles on.

    Frequency within 0.2 %, leader within 2.5 mm while the path moves 0.59 m (was 36-93 mm, or refused), gains within 2
    % of 1 (was 0.57-1.37).
    """
    t, y, path, _ = demo(cycles / F_WIPE, bowed=bowed)
    dec = decompose(t, y)
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.002, dec.frequency
    err = path_error(dec, path)
    assert err.max() < 2.5e-3, f"{cycles} cycles: leader {err.max() * 1e3:.1f} mm off the path"
    assert np.abs(dec.amplitude_gain - 1).max() < 0.02, dec.amplitude_gain
    assert np.abs(dec.tempo_gain - 1).max() < 0.02


def test_between_the_minimum_and_three_cycles():
    t, y, path, _ = demo(2.7 / F_WIPE)
    dec = decompose(t, y)
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.005
    assert path_error(dec, path).max() < 4e-3
    assert np.abs(dec.amplitude_gain - 1).max() < 0.03


def test_a_small_pattern_is_found_above_the_discrete_motions_curvature():
    """
    A 4 mm pattern on the bowed path.

    The spectrum's strongest peak (1.7 cycles) is the path's curvature, below the minimum; the pattern above it is taken
    (was refused).
    """
    t, y, path, _ = demo(12.0, bowed=True)
    y = path + 0.1 * (y - path)
    dec = decompose(t, y)
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.002
    assert path_error(dec, path).max() < 1e-3


@pytest.mark.parametrize("cycles", [2.0, 2.3])
def test_too_few_cycles_are_refused_naming_found_and_needed(cycles):
    t, y, _, _ = demo(cycles / F_WIPE)
    pattern_ = rf"(\d\.\d\d) cycles of [\d.]+ Hz found in {t[-1]:.2f} s, at least {MIN_CYCLES:g} needed"
    with pytest.raises(CCDMPError, match=pattern_) as e:
        decompose(t, y)
    assert "\n" not in str(e.value)
    found = float(re.search(pattern_, str(e.value)).group(1))
    assert abs(found - cycles) < 0.25
    with pytest.raises(CCDMPError, match="at least 2.5 needed"):
        learn_ccdmp("discrete-periodic", (t, np.hstack([y, np.tile([0, 0, 0, 1.0], (t.size, 1))])))


# --- item 8: a drifting tempo --------------------------------------------------------------------------

def true_cycle_frequencies(t, phase):
    bounds = np.interp(np.arange(int(phase[-1]) + 1), phase, t)
    return 1.0 / np.diff(bounds)


@pytest.fixture(scope="module")
def drifting():
    """12 s of wiping whose tempo rises by 4 % and falls by 4 % (a human's)."""
    t, y, path, phase = demo(12.0, drift=0.04)
    return t, y, path, phase, decompose(t, y)


def test_drifting_tempo_does_not_blur_the_mean_cycle(drifting):
    t, y, path, phase, dec = drifting
    m = dec.mean_cycle.shape[0]
    shape_err = np.linalg.norm(dec.mean_cycle - pattern(np.arange(m) / m), axis=1).max()
    assert shape_err < 1.5e-3, f"mean cycle {shape_err * 1e3:.1f} mm off (a fixed frequency blurs it by 33 mm)"
    assert np.abs(dec.phase - phase).max() < 0.01
    assert dec.phase[0] == 0.0 and np.all(np.diff(dec.phase) > 0)
    assert path_error(dec, path).max() < 1e-3
    assert np.abs(dec.amplitude_gain - 1).max() < 0.02


def test_drifting_tempo_is_measured(drifting):
    t, y, path, phase, dec = drifting
    assert abs(dec.frequency - F_WIPE) / F_WIPE < 0.001
    assert dec.tempo_progress[0] == 0.0 and dec.tempo_progress[-1] == 1.0
    assert np.all(np.diff(dec.tempo_progress) > 0) and dec.tempo_gain.shape == dec.tempo_progress.shape
    expected = 1 + 0.04 * np.sin(2 * np.pi * dec.tempo_progress)
    assert np.abs(dec.tempo_gain - expected).max() < 0.01, np.abs(dec.tempo_gain - expected).max()
    fk = true_cycle_frequencies(t, phase)
    true_drift = np.ptp(fk) / fk.mean()
    assert abs(true_drift - 0.08) < 0.002
    assert abs(dec.frequency_drift - true_drift) < 0.005, (dec.frequency_drift, true_drift)
    # the clock's integral of the tempo profile keeps the follower in phase with the demonstration
    g = np.interp(t / t[-1], dec.tempo_progress, dec.tempo_gain)
    integrated = dec.frequency * np.concatenate([[0.0], np.cumsum(0.5 * (g[1:] + g[:-1]) * np.diff(t))])
    assert np.abs(integrated - phase).max() < 0.01


def test_periods_are_averaged_on_the_measured_phase(drifting):
    t, _, _, phase, dec = drifting
    y = pattern(phase)
    crisp = average_period(t, y, dec.frequency, phase=dec.phase)
    blurred = average_period(t, y, dec.frequency)
    truth = pattern(np.arange(crisp.shape[0]) / crisp.shape[0])
    assert np.abs(crisp - truth).max() < 1e-3
    assert np.abs(blurred - truth).max() > 1e-2
    with pytest.raises(CCDMPError, match="phase"):
        average_period(t, y, dec.frequency, phase=dec.phase[::-1])


def test_periodic_fit_takes_a_measured_phase():
    t = np.linspace(0.0, 6.0, 601)
    w = 2 * np.pi * F_WIPE
    y = np.column_stack([np.sin(w * t), np.cos(2 * w * t)])
    dy = np.column_stack([w * np.cos(w * t), -2 * w * np.sin(2 * w * t)])
    ddy = np.column_stack([-w * w * np.sin(w * t), -4 * w * w * np.cos(2 * w * t)])
    default = PeriodicDMP.fit(t, y, dy, ddy, F_WIPE, n_basis=20)
    given = PeriodicDMP.fit(t, y, dy, ddy, F_WIPE, n_basis=20, phase=w * t)
    assert np.allclose(default.weights, given.weights, rtol=1e-6, atol=1e-9)
    with pytest.raises(CCDMPError, match="phase") as e:
        PeriodicDMP.fit(t, y, dy, ddy, F_WIPE, n_basis=20, phase=w * t[:-1])
    assert "\n" not in str(e.value)


def test_learning_a_drifting_wipe_fits_the_follower_on_the_measured_phase(drifting):
    t, y, _, phase, dec = drifting
    poses = np.hstack([y, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    model, report = learn_ccdmp("discrete-periodic", (t, poses), n_basis=30)
    fk = true_cycle_frequencies(t, phase)
    assert abs(report["frequency_drift_pct"] - 100 * np.ptp(fk) / fk.mean()) < 0.5
    assert report["window"] == round(report["window"], 3) and abs(report["window"] - 100 / F_WIPE) < 0.2
    tempo = model.levels[1].tempo_profile
    assert np.allclose(tempo.progress, dec.tempo_progress) and np.allclose(tempo.gain, dec.tempo_gain)
    # with its clock following the measured tempo, the reproduction stays in phase (was 11-17 mm)
    assert report["rmse_m"] < 2e-3, report["rmse_m"]
    # the follower's learned cycle is the pattern, not a blur of it
    fol = model.levels[1].primitive
    fol.start()
    s = np.linspace(0.0, 1.0, 201)
    cycle, _ = fol.rollout_progress(s)
    fol.start()
    p = cycle[:, :3] - cycle[:-1, :3].mean(axis=0)
    err = np.linalg.norm(p - pattern(s), axis=1).max()
    assert err < 3e-3, f"learned cycle {err * 1e3:.1f} mm off the pattern"
    assert np.allclose(quat.normalize(cycle[:, 3:]), cycle[:, 3:])


def test_tempo_profile_survives_the_model_file_and_online_equals_offline(drifting, tmp_path):
    """
    The tempo profile drives the follower's clock online exactly as in the offline rollout.

    Also when the caller steps unevenly; and the model file keeps it.
    """
    from ccdmp_ros.io.model_file import load_model, save_model

    t, y, _, _, _ = drifting
    poses = np.hstack([y, np.tile([0.0, 0.0, 0.0, 1.0], (t.size, 1))])
    model, _ = learn_ccdmp("discrete-periodic", (t, poses), n_basis=30)
    save_model(model, str(tmp_path / "m.yaml"))
    loaded = load_model(str(tmp_path / "m.yaml"))
    assert np.array_equal(loaded.levels[1].tempo_profile.gain, model.levels[1].tempo_profile.gain)
    grid = t[::2]
    off, _, _ = loaded.rollout(grid)
    loaded.reset(grid[0])
    on = np.array([loaded.step(float(tt))[0].copy() for tt in grid])
    assert np.abs(on - off).max() < 1e-9
    rng = np.random.default_rng(5)
    idx = np.unique(np.concatenate([[0], np.sort(rng.choice(grid.size, grid.size // 3, replace=False))]))
    loaded.reset(grid[0])
    uneven = np.array([loaded.step(float(grid[k]))[0].copy() for k in idx])
    assert np.linalg.norm(uneven[:, :3] - off[idx, :3], axis=1).max() < 1e-4
