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
What the discrete and periodic DMPs share: Eq. 1 integrated exactly from a tabulated force.

A constant forcing term has Eq. 1's closed-form response, ``tau^2 y'' = K (g - y) - D tau y' + F``
with ``D = 2 sqrt(K)``: ``z = F / K + (z_0 - F / K) (1 + w s) e^(-w s)`` from rest, ``w = sqrt(K)``,
in the primitive's internal time ``s``. A discrete DMP with one kernel and a vanishing ``alpha``,
and a periodic DMP with equal weights (normalised kernels), have exactly that force.
"""
import copy
import math

import numpy as np
import pytest

from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.primitive import check_even_grid, check_vector, is_even_grid
from ccdmp_ros.core.transformation import DEFAULT_K

FORCE = np.array([3.0, -1.0])
GOAL = np.array([0.5, -0.3])
START = np.array([0.2, 0.1])


def constant_force_primitive(kind):
    """Return a primitive of ``kind`` whose forcing term is :data:`FORCE` at every progress, and its time scale."""
    if kind == "discrete":
        # one kernel: f = w u = w exp(-alpha s), constant to 1e-12 for alpha = 1e-12
        return DiscreteDMP(FORCE[None, :], START, GOAL, 2.0, alpha=1e-12, scaling="none"), 1.0 / 2.0
    # equal weights of normalised von Mises kernels: f = w at every phase; theta = 2 pi s
    return PeriodicDMP(np.tile(FORCE, (7, 1)), GOAL, 0.5, START, np.zeros(2)), 2.0 * math.pi / 0.5


def fitted_like_primitive(n_basis=15, seed=0):
    """Return a 3-D discrete DMP of random weights (a forcing term that varies), 2 s long, that moves 0.1 m."""
    weights = np.random.default_rng(seed).normal(0.0, 20.0, (n_basis, 3))
    goal = np.array([0.5, -0.3, 0.2])
    return DiscreteDMP(weights, goal - 0.1, goal, 2.0, scaling="none")


@pytest.mark.parametrize("kind", ["discrete", "periodic"])
def test_steps_at_uneven_times_follow_eq1s_closed_form_response(kind):
    prim, rate = constant_force_primitive(kind)  # rate: d(internal time)/dt
    prim.reset(0.0, START, np.zeros(2))
    w = math.sqrt(DEFAULT_K)
    rest = FORCE / DEFAULT_K  # Eq. 1's equilibrium z = F / K
    z0 = START - GOAL - rest
    # 100 Hz with jitter, and gaps of up to 0.2 s (many table rows: split into sub-steps)
    times = np.cumsum(np.r_[0.0, np.random.default_rng(1).uniform(0.001, 0.2, 40)])
    for t in times:
        y, dy = prim.step(float(t))
        theta = rate * t
        assert np.allclose(y - GOAL, rest + z0 * (1.0 + w * theta) * np.exp(-w * theta), rtol=0.0, atol=1e-12)
        assert np.allclose(dy, -z0 * w * w * theta * np.exp(-w * theta) * rate, rtol=0.0, atol=1e-11)
    assert np.allclose(prim.y - GOAL, rest, rtol=0.0, atol=1e-8), "at rest at F / K off the attractor"


def test_one_step_over_a_long_gap_lands_where_fine_steps_do():
    prim = fitted_like_primitive()
    for target in (0.37, 1.5):  # mid-motion, and after the end (the force's tail w_N u)
        prim.start_from()
        y_long = prim.advance_to(target)[0].copy()  # one call: a caller paused for 0.74 s or 3 s
        prim.start_from()
        y_fine = [prim.advance_to(s)[0].copy() for s in np.linspace(0.0, target, 20001)][-1]
        assert np.abs(y_long - y_fine).max() < 2e-5, "sub-steps of a few table rows follow the table"
    assert prim.steps_per_progress() * 1.5 > 300, "the 3 s gap took hundreds of sub-steps"


def test_the_forcing_gain_scales_the_forced_response_linearly():
    prim = fitted_like_primitive()
    goal = prim.goal.copy()
    s = np.linspace(0.0, 1.2, 241)
    prim.start_from(goal)  # started at the attractor: the whole motion is the forced response
    y1, dy1 = prim.rollout_progress(s)
    assert np.abs(y1 - goal).max() > 0.01
    prim.set_gain(2.0)
    prim.start_from(goal)
    y2, dy2 = prim.rollout_progress(s)
    # Eq. 1 is linear in z = y - g: twice the force, twice the motion about the goal
    assert np.abs((y2 - goal) - 2.0 * (y1 - goal)).max() < 1e-14
    assert np.abs(dy2 - 2.0 * dy1).max() < 1e-12
    prim.clear_gain()
    prim.start_from(goal)
    assert np.array_equal(prim.rollout_progress(s)[0], y1)


@pytest.mark.parametrize("points", [241, 25])  # steps of 2 rows, and of 20 (sub-stepped)
def test_an_offline_rollout_with_a_gain_profile_equals_the_online_steps_with_that_gain(points):
    prim = fitted_like_primitive()
    s = np.linspace(0.0, 1.2, points)
    gain = 1.0 + 0.5 * np.sin(3.0 * s)  # an amplitude that varies over the run
    prim.start_from()
    y_off, dy_off = prim.rollout_progress(s, gain=gain)
    prim.set_gain(gain[0])
    prim.start_from()
    online = []
    for sk, gk in zip(s, gain):
        prim.set_gain(gk)
        online.append(np.r_[prim.advance_to(float(sk))])
    online = np.array(online)
    assert np.abs(online[:, :3] - y_off).max() < 1e-12
    assert np.abs(online[:, 3:] - dy_off).max() < 1e-10


def test_rollout_on_epoch_stamps_is_the_rollout_from_zero_and_uneven_times_are_refused():
    prim = fitted_like_primitive()
    t = np.arange(301) * 0.01
    prim.reset(0.0)
    y0, dy0 = prim.rollout(t)
    prim.reset(1.7e9)  # seconds since 1970: stamps resolve only ~0.2 us
    y1, dy1 = prim.rollout(1.7e9 + t)
    assert np.array_equal(y1, y0) and np.array_equal(dy1, dy0)
    prim.reset(1.7e9)
    stepped = np.array([prim.step(1.7e9 + tt)[0].copy() for tt in t])
    assert np.abs(stepped - y0).max() < 1e-6
    assert is_even_grid(1.7e9 + t)
    assert not is_even_grid(np.array([0.0, 0.01, 0.0201, 0.03]))
    assert not is_even_grid(np.array([0.0, 1.0, 1.0, 2.0]))
    with pytest.raises(CCDMPError, match="rollout: times must be strictly increasing and evenly spaced"):
        prim.rollout(np.array([0.0, 0.01, 0.025]))
    with pytest.raises(CCDMPError, match="^demo times must be strictly increasing and evenly spaced$"):
        check_even_grid(np.array([0.0, 0.02, 0.01]), "demo times")


def test_an_offline_rollout_must_start_where_the_primitive_is_and_never_go_back():
    prim = fitted_like_primitive()
    prim.start_from()
    with pytest.raises(CCDMPError, match="must start at the current progress 0.0"):
        prim.rollout_progress(np.array([0.1, 0.2]))
    with pytest.raises(CCDMPError, match="progress must not decrease"):
        prim.rollout_progress(np.array([0.0, 0.2, 0.1]))
    with pytest.raises(CCDMPError, match="non-empty 1-D array"):
        prim.rollout_progress(np.array([]))


def test_a_deep_copy_taken_mid_run_owns_its_state():
    prim = fitted_like_primitive()
    prim.start_from()
    for s in (0.01, 0.02, 0.03):  # an odd number of steps: the state is in the buffer's second rows
        prim.advance_to(s)
    twin = copy.deepcopy(prim)
    here = np.r_[prim.y, prim.dy]
    assert np.array_equal(np.r_[twin.y, twin.dy], here)
    b = [np.r_[twin.advance_to(s)] for s in (0.05, 0.08, 0.2)]
    assert np.array_equal(np.r_[prim.y, prim.dy], here), "the original stays where it was"
    a = [np.r_[prim.advance_to(s)] for s in (0.05, 0.08, 0.2)]
    assert np.array_equal(a, b)
    assert np.abs(a[-1][:3] - here[:3]).max() > 1e-4, "it moved"


@pytest.mark.parametrize("make, words", [
    (lambda: DiscreteDMP(np.zeros(3), [0.0], [0.0], 1.0), "weights: expected shape (n_basis, dim), got (3,)"),
    (lambda: DiscreteDMP(np.full((3, 1), np.nan), [0.0], [0.0], 1.0), "weights: contain NaN or Inf"),
    (lambda: DiscreteDMP(np.zeros((3, 1)), [0.0], [0.0], 0.0), "duration/period must be finite and positive"),
    (lambda: DiscreteDMP(np.zeros((3, 1)), [0.0], [0.0], 1.0, K=-1.0), "K must be finite and positive"),
    (lambda: DiscreteDMP(np.zeros((3, 2)), [0.0, 0.0], [0.0], 1.0), "goal/anchor: expected shape (2,), got (1,)"),
    (lambda: PeriodicDMP(np.zeros((3, 2)), [0.0, np.inf], 1.0, [0, 0], [0, 0]), "goal/anchor: contains NaN or Inf"),
    (lambda: check_vector("goal", [[1.0, 2.0]], 2), "goal: expected shape (2,), got (1, 2)"),
])
def test_bad_parameters_are_refused_naming_the_field(make, words):
    with pytest.raises(CCDMPError) as e:
        make()
    assert str(e.value).startswith(words) and "\n" not in str(e.value)
