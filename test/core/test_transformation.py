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
Eq. 1's critically damped transformation system ``z'' + D z' + K z = F``, integrated exactly.

The oracle of a step is the matrix exponential of the system augmented with a forcing term that
is linear over the step (first-order hold); the IIR filter of :func:`rollout` is checked against
the step recursion, and both against the closed-form critically damped response.
"""
import math

import numpy as np
import pytest
from scipy.linalg import expm

from ccdmp_ros.core.transformation import DEFAULT_K, rollout, step_coefficient_values, step_coefficients


def first_order_hold(K, h):
    """Return the exact step matrix (2, 4) weighing ``z, z', F_k, F_k+1`` from the augmented system's exponential."""
    # state (z, z', F, dF/ds): z'' = -K z - D z' + F, F' = dF/ds, (dF/ds)' = 0
    M = np.zeros((4, 4))
    M[0, 1] = 1.0
    M[1] = [-K, -2.0 * math.sqrt(K), 1.0, 0.0]
    M[2, 3] = 1.0
    E = expm(M * h)
    # F_k and dF/ds = (F_k+1 - F_k) / h
    return np.column_stack([E[:2, 0], E[:2, 1], E[:2, 2] - E[:2, 3] / h, E[:2, 3] / h])


@pytest.mark.parametrize("K", [4.0, DEFAULT_K, 2500.0])
@pytest.mark.parametrize("wh", [1.01e-3, 0.0125, 0.5, 3.75, 60.0])
def test_a_step_is_the_exact_first_order_hold_solution(K, wh):
    h = wh / math.sqrt(K)
    got = step_coefficients(K, h)
    exact = first_order_hold(K, h)
    # column by column, relative to the column's size (the forcing columns are ~h^2)
    assert np.all(np.abs(got - exact) <= 1e-9 * np.abs(exact).max(axis=0) + 1e-300)
    assert list(step_coefficient_values(K, h)) == got.ravel().tolist()
    # the homogeneous part has the double pole exp(-sqrt(K) h): stable for any step
    assert np.allclose(np.linalg.eigvals(got[:, :2]).real, math.exp(-wh), rtol=1e-6, atol=1e-300)


@pytest.mark.parametrize("wh", [0.5e-3, 0.99e-3])
def test_a_small_step_is_the_first_order_hold_solution_to_third_order(wh):
    K = DEFAULT_K
    h = wh / math.sqrt(K)
    got = step_coefficients(K, h)
    exact = first_order_hold(K, h)
    # a series to third order in h leaves (w h)^2 ~ 1e-6 of each coefficient at most
    assert np.all(np.abs(got - exact) <= 5e-6 * np.abs(exact))


@pytest.mark.parametrize("h", [1e-5, 0.5e-3 / 12.5, 0.01, 0.3, 5.0])
def test_the_equilibrium_and_a_forcing_ramps_steady_response_are_kept_exactly(h):
    K, D = DEFAULT_K, 2.0 * math.sqrt(DEFAULT_K)
    C = step_coefficients(K, h)
    # constant F: z = F / K, z' = 0 is Eq. 1's equilibrium
    assert np.allclose(C @ [2.0 / K, 0.0, 2.0, 2.0], [2.0 / K, 0.0], rtol=0.0, atol=1e-15)
    # F = a + b s: the particular solution z = (a + b s) / K - D b / K^2 (z' = b / K), kept over the step
    a, b, s0 = 1.0, -3.0, 0.7

    def steady(s):
        """Return the ramp's particular solution at ``s``."""
        return (a + b * s) / K - D * b / K ** 2

    after = C @ [steady(s0), b / K, a + b * s0, a + b * (s0 + h)]
    assert np.allclose(after, [steady(s0 + h), b / K], rtol=0.0, atol=1e-15)


@pytest.mark.parametrize("h", [0.02e-3 / 12.5, 0.5e-3 / 12.5, 0.004, 0.05, 2.0])
def test_the_iir_rollout_is_the_step_recursion(h):
    rng = np.random.default_rng(0)
    n = 400
    forcing = np.cumsum(rng.normal(0.0, 10.0, (n, 3)), axis=0)
    z0, dz0 = rng.normal(size=3), rng.normal(size=3)
    z, dz = rollout(DEFAULT_K, h, z0, dz0, forcing)
    C = step_coefficients(DEFAULT_K, h)
    x = np.vstack([z0, dz0])
    states = [x]
    for k in range(n - 1):
        x = C[:, :2] @ x + np.outer(C[:, 2], forcing[k]) + np.outer(C[:, 3], forcing[k + 1])
        states.append(x)
    states = np.array(states)
    # the small-step branch's filter pole is the trace's half: a few 1e-10 over 400 steps
    tol = 1e-13 if math.sqrt(DEFAULT_K) * h >= 1e-3 else 2e-9
    assert np.abs(z - states[:, 0]).max() <= tol * np.abs(states[:, 0]).max()
    assert np.abs(dz - states[:, 1]).max() <= tol * np.abs(states[:, 1]).max()
    for m in (1, 2):  # the recursion's start without the filter
        zm, dzm = rollout(DEFAULT_K, h, z0, dz0, forcing[:m])
        assert np.array_equal(zm, z[:m]) and np.array_equal(dzm, dz[:m])


@pytest.mark.parametrize("dz0", [5.0, 0.0, -12.0, -12.5])
def test_the_unforced_response_is_critically_damped(dz0):
    w = math.sqrt(DEFAULT_K)
    s = np.arange(301) * 0.01
    z, dz = rollout(DEFAULT_K, 0.01, np.array([1.0]), np.array([dz0]), np.zeros((s.size, 1)))
    # z = (z0 + (z0' + w z0) s) exp(-w s): it returns to the attractor without oscillating
    assert np.allclose(z[:, 0], (1.0 + (dz0 + w) * s) * np.exp(-w * s), rtol=0.0, atol=1e-14)
    assert np.allclose(dz[:, 0], (dz0 - w * (dz0 + w) * s) * np.exp(-w * s), rtol=0.0, atol=1e-12)
    assert np.all(z[:, 0] >= -1e-15), "no overshoot past the attractor while z0' >= -w z0"
    assert abs(z[-1, 0]) < 1e-13
