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
The multi-dimensional canonical clock: Eq. 3's phase, the followers driven through the leader, ramps, pauses.

Every expectation is the closed form of the module's equations: ``u = exp(-alpha s)``,
``phi = 2 pi s (mod 2 pi)``, ``ds_0/dt = r_0 c_0`` and ``ds_i/ds_0 = c_i w_i(s_0) r_i / r_0``.
"""
import math

import numpy as np
import pytest

from ccdmp_ros.core.canonical_clock import CanonicalClock, DEFAULT_ALPHA
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.profiles import TempoProfile


def handover_clock():
    """Return a reset clock: a 2 s discrete leader, a 1.5 Hz periodic and a 4 s discrete follower."""
    clock = CanonicalClock(["discrete", "periodic", "discrete"], [1 / 2.0, 1.5, 1 / 4.0])
    clock.reset(10.0)
    return clock


def test_the_discrete_phase_decays_as_eq3_and_the_periodic_phase_turns_at_its_frequency():
    clock = handover_clock()
    assert [clock.phase(0), clock.phase(1), clock.phase(2)] == [1.0, 0.0, 1.0]
    times = 10.0 + np.linspace(0.0, 2.0, 201)
    u, phi = [], []
    for t in times:
        clock.advance(float(t))
        u.append(clock.phase(0))
        phi.append(clock.phase(1))
    u, phi, el = np.array(u), np.array(phi), times - 10.0
    assert clock.elapsed == pytest.approx(2.0)
    # Eq. 3, tau du/dt = -alpha u: u = exp(-alpha t / tau), 0.01 at the demonstration's end
    assert np.allclose(u, np.exp(-DEFAULT_ALPHA * el / 2.0), rtol=1e-12, atol=0.0)
    assert u[-1] == pytest.approx(0.01, rel=1e-12)
    dudt = np.gradient(u, el)[1:-1]
    assert np.allclose(2.0 * dudt, -DEFAULT_ALPHA * u[1:-1], rtol=2e-3)
    assert clock.phase(2) == pytest.approx(0.1, rel=1e-12), "half its duration: u = 100^-0.5"
    # phi = 2 pi f t (mod 2 pi), in [0, 2 pi): three cycles in 2 s at 1.5 Hz
    assert np.all((phi >= 0.0) & (phi < 2.0 * math.pi))
    assert np.allclose(np.unwrap(phi), 2.0 * math.pi * 1.5 * el, rtol=0.0, atol=1e-9)
    assert clock.progress[1] == pytest.approx(3.0)


def test_the_leaders_rate_factor_drives_every_follower_and_a_followers_only_its_own():
    clock = handover_clock()
    clock.advance(11.0)
    clock.set_rate_factor(1, 2.0, 11.0)  # the temporal factor ratio of Fig. 6
    clock.set_rate_factor(0, 1.5, 11.0)  # the leader's tempo, through which every follower is driven
    p = list(clock.advance(12.0))
    assert p == pytest.approx([0.5 + 0.5 * 1.5, 1.5 + 1.5 * 2.0 * 1.5, 0.25 + 0.25 * 1.5])
    assert clock.speed_factors == pytest.approx([1.5, 3.0, 1.5])
    assert clock.rate_factors == [1.5, 2.0, 1.0]


def test_a_ramped_rate_factor_integrates_exactly_on_any_step_pattern_and_keeps_the_speed_continuous():
    def progress_after(times):
        clock = CanonicalClock(["discrete", "periodic"], [0.5, 1.5])
        clock.reset(0.0)
        clock.advance(1.0)
        clock.set_rate_factor(1, 3.0, 1.0, ramp_s=2.0)  # c_1 goes 1 -> 3 linearly over t in [1, 3]
        speeds = []
        for t in times:
            clock.advance(float(t))
            speeds.append(clock.speed_factors[1])
        return clock, np.array(speeds)

    end = 4.5
    # s_1 = 1.5 * (1 + integral of c_1 over [1, 3] (= 4) + 3 * (end - 3))
    expected = 1.5 * (1.0 + 4.0 + 3.0 * (end - 3.0))
    uneven = np.r_[1.0 + np.cumsum(np.random.default_rng(0).uniform(0.001, 0.05, 300)), end]
    uneven = uneven[uneven <= end]
    for times in ([end], np.linspace(1.0, end, 36), uneven):
        clock, speeds = progress_after(times)
        assert clock.progress[1] == pytest.approx(expected, rel=1e-13)
        assert clock.progress[0] == pytest.approx(0.5 * end, rel=1e-13), "the leader does not ramp"
    assert speeds[-1] == 3.0
    assert np.abs(np.diff(speeds)).max() < 0.05 * 1.01, "at most the ramp's 1/s over a 50 ms step"


def test_pause_freezes_every_phase_and_resume_continues_where_it_froze():
    clock = handover_clock()
    clock.advance(11.0)
    clock.pause(11.5)
    frozen = list(clock.progress)
    assert frozen == pytest.approx([0.75, 2.25, 0.375])
    assert clock.speed_factors == [0.0, 0.0, 0.0]
    clock.advance(13.0)
    assert clock.progress == frozen
    clock.resume(14.0)
    clock.advance(15.0)
    assert clock.progress == pytest.approx([0.75 + 0.5, 2.25 + 1.5, 0.375 + 0.25])
    assert clock.speed_factors == [1.0, 1.0, 1.0]


def test_a_partner_driven_leader_never_runs_backwards_and_drives_the_followers_by_their_ratio():
    clock = CanonicalClock(["discrete", "periodic"], [0.5, 2.0])
    clock.reset(0.0)
    clock.set_rate_factor(1, 1.5, 0.0)
    # ds_1 = c_1 r_1 / r_0 ds_0 = 1.5 * 4 * ds_0, whatever the elapsed time
    assert list(clock.drive(0.1, 0.2, 0.8)) == pytest.approx([0.2, 1.2])
    assert clock.speed_factors == pytest.approx([0.8, 1.2])
    assert list(clock.drive(0.2, 0.1, 0.8)) == pytest.approx([0.2, 1.2]), "a smaller estimate holds"
    assert list(clock.drive(0.3, float("nan"), 0.8)) == pytest.approx([0.2, 1.2]), "NaN holds too"
    # a later advance continues from there on time
    assert list(clock.advance(0.4)) == pytest.approx([0.2 + 0.5 * 0.1, 1.2 + 3.0 * 0.1])


def test_after_the_partner_drove_it_an_advance_reports_the_speed_it_runs_at():
    clock = CanonicalClock(["discrete", "periodic"], [0.5, 2.0])
    clock.reset(0.0)
    clock.drive(0.1, 0.2, 0.8)
    before = list(clock.progress)
    clock.advance(0.5)
    # the clock ran on time at its demonstrated rates: ds_i/dt = r_i, speed factor 1
    assert list(clock.progress) == pytest.approx([before[0] + 0.5 * 0.4, before[1] + 2.0 * 0.4])
    assert clock.speed_factors == pytest.approx([1.0, 1.0])


def test_a_tempo_profile_warps_the_follower_and_the_offline_grid_equals_the_online_steps():
    tempo = TempoProfile([0.0, 0.5, 1.0], [1.0, 1.4, 0.8])

    def integral(s):
        """Return the integral of the tempo profile from 0 to the leader's progress ``s``."""
        a, b, rest = np.minimum(s, 0.5), np.clip(s - 0.5, 0.0, 0.5), np.maximum(s - 1.0, 0.0)
        return a + 0.4 * a ** 2 + 1.4 * b - 0.6 * b ** 2 + 0.8 * rest

    clock = CanonicalClock(["discrete", "periodic"], [0.5, 2.0])
    clock.set_warp(1, tempo)
    clock.reset(0.0)
    elapsed = np.linspace(0.0, 2.5, 251)  # the profile's kinks (s_0 = 0.5, 1) on grid points
    grid = clock.progress_grid(elapsed)
    online = np.array([list(clock.advance(float(t))) for t in elapsed]).T
    assert np.abs(grid - online).max() < 1e-12
    # ds_1/ds_0 = w(s_0) r_1 / r_0 = 4 w(s_0): Simpson's rule is exact on the linear pieces
    assert np.allclose(grid[1], 4.0 * integral(grid[0]), rtol=0.0, atol=1e-12)
    assert clock.speed_factors == pytest.approx([1.0, 0.8]), "the tempo held beyond the profile"
    with pytest.raises(CCDMPError, match="freshly reset"):
        clock.progress_grid(elapsed)


@pytest.mark.parametrize("make, words", [
    (lambda: CanonicalClock(["discrete"], [0.0]), "rates must be finite and positive"),
    (lambda: CanonicalClock(["discrete"], [1.0, 2.0]), "1 kinds but rates of shape (2,)"),
    (lambda: CanonicalClock(["cyclic"], [1.0]), "unknown dimension kind 'cyclic'"),
    (lambda: handover_clock().advance(9.0), "before the last one"),
    (lambda: handover_clock().advance(float("nan")), "not a number"),
    (lambda: handover_clock().set_rate_factor(1, 0.0, 10.0), "rate factor must be finite and positive"),
    (lambda: handover_clock().set_rate_factor(1, 2.0, 10.0, ramp_s=-1.0), "ramp time must be finite"),
    (lambda: handover_clock().set_warp(0, TempoProfile([0.0], [1.0])), "leader's dimension takes no tempo"),
])
def test_bad_inputs_are_refused_with_one_line(make, words):
    with pytest.raises(CCDMPError) as e:
        make()
    assert words in str(e.value) and "\n" not in str(e.value)
    assert str(e.value).startswith("canonical clock: ")
