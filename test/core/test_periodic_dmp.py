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

"""Physical properties of the periodic DMP (Eq. 3) of the numerical core: pattern, amplitude, frequency."""

import numpy as np

from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.trajectory import derivatives


def max_dist(a, b):
    return float(np.max(np.linalg.norm(np.asarray(a) - np.asarray(b), axis=1)))


def online(dmp, times, t0=None, y0=None):
    dmp.reset(times[0] if t0 is None else t0, y0)
    out = []
    for tt in times:
        y, _ = dmp.step(float(tt))
        out.append(y.copy())
    return np.array(out)


FREQ = 0.8


def periodic_demo(n_periods=5, fs=200.0, anchor=(0.4, 0.1, 0.2)):
    t = np.arange(0.0, n_periods / FREQ, 1.0 / fs)
    w = 2 * np.pi * FREQ * t
    y = np.asarray(anchor) + np.column_stack([
        0.05 * np.sin(w) + 0.02 * np.sin(2 * w + 0.3),
        0.04 * np.cos(w) - 0.015 * np.cos(2 * w),
        0.01 * np.sin(2 * w),
    ])
    return t, y


def fit_periodic(t, y, n_basis=50):
    dy, ddy = derivatives(y, t[1] - t[0])
    return PeriodicDMP.fit(t, y, dy, ddy, FREQ, n_basis=n_basis)


def test_periodic_reproduces_two_harmonic_pattern():
    t, y = periodic_demo()
    p = fit_periodic(t, y)
    assert abs(p.frequency - FREQ) < 1e-12
    p.reset(0.0)
    Y, _ = p.rollout(t)
    err = max_dist(Y, y)
    assert err < 1e-3, f"periodic reproduction error {err} m"
    # and it keeps going: the 6th-10th periods equal the 1st-5th
    p.reset(0.0)
    t2 = np.arange(2 * len(t)) / 200.0
    Y2, _ = p.rollout(t2)
    assert max_dist(Y2[len(t):], y) < 1e-3


def test_periodic_amplitude_scales_around_anchor_exactly():
    t, y = periodic_demo()
    p = fit_periodic(t, y)
    anchor = p.anchor.copy()
    p.reset(0.0)
    Y1, _ = p.rollout(t)
    for r in (0.5, 3.0):
        p.set_amplitude(r)
        p.reset(0.0)
        Yr, _ = p.rollout(t)
        assert np.max(np.abs((Yr - anchor) - r * (Y1 - anchor))) < 1e-9
    # online too
    p.set_amplitude(3.0)
    y_on = online(p, t)
    assert np.max(np.abs((y_on - anchor) - 3.0 * (Y1 - anchor))) < 1e-9


def test_periodic_frequency_change_time_scales_pattern():
    t, y = periodic_demo()
    p = fit_periodic(t, y)
    k = 2.5
    fast = PeriodicDMP(p.weights, p.anchor, p.duration / k, p.demo_start, p.demo_start_velocity * k, K=p.K)
    assert abs(fast.frequency - k * FREQ) < 1e-12
    dt = 0.002
    t_slow = np.arange(0, 2000) * dt * k
    t_fast = np.arange(0, 2000) * dt
    p.reset(0.0)
    Ys, dYs = p.rollout(t_slow)
    fast.reset(0.0)
    Yf, dYf = fast.rollout(t_fast)
    assert np.max(np.abs(Yf - Ys)) < 1e-9, "a faster frequency must draw the same pattern sooner"
    assert np.max(np.abs(dYf - k * dYs)) < 1e-8, "and proportionally faster"


def test_set_amplitude_on_constructed_periodic_dmp():
    """A PeriodicDMP built from its parameters (as load_model does) must accept an amplitude."""
    t, y = periodic_demo()
    p = fit_periodic(t, y)
    q = PeriodicDMP(p.weights, p.anchor, p.duration, p.demo_start, p.demo_start_velocity, K=p.K)
    try:
        q.set_amplitude(2.0)
    except AttributeError as e:
        raise AssertionError(f"PeriodicDMP.set_amplitude before the forcing table exists crashes: {e!r}")
    p.set_amplitude(2.0)
    p.reset(0.0)
    q.reset(0.0)
    assert np.max(np.abs(p.rollout(t)[0] - q.rollout(t)[0])) < 1e-12
