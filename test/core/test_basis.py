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
The kernel bases of the forcing term (Eq. 2) against their definitions, written out in full.

Eq. 2: ``f(u) = sum_i Psi_i(u) w_i / sum_j Psi_j(u) * u`` with Gaussians evenly spaced in progress
``s = -ln(u) / alpha``, width half their spacing; the periodic DMP's normalised von Mises kernels;
and the ridge fit that recovers the weights a forcing term was made of.
"""
import math

import numpy as np
import pytest

from ccdmp_ros.core.basis import (gaussian_features, gaussian_rows_per_spacing, gaussian_sigma, gaussian_table,
                                  ridge_weights, von_mises_features)
from ccdmp_ros.core.canonical_clock import DEFAULT_ALPHA


def eq2_features(s, n_basis, alpha):
    """Return Eq. 2's features with every kernel evaluated: ``Psi_i / sum_j Psi_j * u`` (n, n_basis)."""
    centres = np.linspace(0.0, 1.0, n_basis) if n_basis > 1 else np.zeros(1)
    sigma = 0.5 / max(n_basis - 1, 1)
    psi = np.exp(-0.5 * ((s[:, None] - centres[None, :]) / sigma) ** 2)
    return psi / psi.sum(axis=1, keepdims=True) * np.exp(-alpha * s)[:, None]


@pytest.mark.parametrize("n_basis", [2, 5, 13, 14, 50, 300])
def test_banded_features_are_eq2_with_every_kernel(n_basis):
    # over a discrete DMP's table, progress up to 1 + 6 sigma (further out the dense sum underflows)
    s = np.linspace(0.0, 1.0 + 6.0 * gaussian_sigma(n_basis), 1501)
    got = gaussian_features(s, n_basis, DEFAULT_ALPHA)
    assert got.shape == (s.size, n_basis)
    # only the 13 nearest kernels are evaluated: the others are below 1e-7 of the nearest
    assert np.abs(got - eq2_features(s, n_basis, DEFAULT_ALPHA)).max() < 1e-7
    # normalised kernels times the phase: each row sums to u = exp(-alpha s) (Eq. 3)
    assert np.allclose(got.sum(axis=1), np.exp(-DEFAULT_ALPHA * s), rtol=1e-12, atol=0.0)
    assert got.sum(axis=1)[-1] < 0.01, "u is 0.01 at the demonstration's end, less after it"


def test_kernels_are_half_a_spacing_wide_and_one_kernel_is_the_phase():
    n_basis = 11
    assert gaussian_sigma(n_basis) == pytest.approx(0.05)  # half of the spacing 1 / 10
    centre = np.array([0.5])  # kernel 5's centre; alpha 0 leaves the kernels alone
    row = gaussian_features(centre, n_basis, 0.0)[0]
    # a neighbour one spacing (two widths) away is down by exp(-(1 / 0.5)^2 / 2) = exp(-2)
    assert row[4] / row[5] == pytest.approx(math.exp(-2.0), rel=1e-12)
    assert row[6] / row[5] == pytest.approx(math.exp(-2.0), rel=1e-12)
    assert row[3] / row[5] == pytest.approx(math.exp(-8.0), rel=1e-12)
    # one kernel normalised by itself is 1: the forcing term is w u, the phase of Eq. 3
    s = np.linspace(0.0, 2.0, 9)
    assert np.allclose(gaussian_features(s, 1, DEFAULT_ALPHA)[:, 0], np.exp(-DEFAULT_ALPHA * s), rtol=1e-15)


@pytest.mark.parametrize("n_basis", [1, 5, 50, 300])
def test_the_polyphase_table_is_the_forcing_term_on_its_grid(n_basis):
    weights = np.random.default_rng(n_basis).normal(0.0, 30.0, (n_basis, 3))
    per_spacing = gaussian_rows_per_spacing(n_basis)
    assert per_spacing >= 48 and per_spacing * max(n_basis - 1, 1) >= 1024, "u resolved with few kernels too"
    # a discrete DMP's table: progress up to 1 + 6 sigma, three kernel spacings past the last centre
    n_rows = (max(n_basis - 1, 1) + 3) * per_spacing + 1
    table = gaussian_table(weights, DEFAULT_ALPHA, n_rows)
    s = np.arange(n_rows) / (per_spacing * max(n_basis - 1, 1))  # row r's progress
    expected = gaussian_features(s, n_basis, DEFAULT_ALPHA) @ weights
    assert table.shape == (n_rows, 3)
    assert np.abs(table - expected).max() < 1e-12 * np.abs(weights).max()


def test_ridge_recovers_the_weights_a_forcing_term_was_made_of():
    n_basis = 20
    s = np.linspace(0.0, 1.0, 500)
    phi = gaussian_features(s, n_basis, DEFAULT_ALPHA)
    weights = np.random.default_rng(1).normal(0.0, 1.0, (n_basis, 3))
    forcing = phi @ weights
    got = ridge_weights(phi, forcing, regularization=1e-12)
    assert np.abs(got - weights).max() < 1e-7
    # the default regularisation still reproduces the forcing term itself far below its size
    assert np.abs(phi @ ridge_weights(phi, forcing) - forcing).max() < 1e-6 * np.abs(forcing).max()


def test_the_ridge_penalty_does_not_depend_on_the_number_of_samples():
    s = np.linspace(0.0, 1.0, 200)
    phi = gaussian_features(s, 15, DEFAULT_ALPHA)
    targets = np.column_stack([np.sin(4 * s), s ** 2])
    once = ridge_weights(phi, targets, regularization=1e-3)  # a penalty strong enough to bias the fit
    twice = ridge_weights(np.vstack([phi, phi]), np.vstack([targets, targets]), regularization=1e-3)
    unpenalised = ridge_weights(phi, targets, regularization=1e-14)
    assert np.abs(once - unpenalised).max() > 1e-3, "the penalty acts"
    assert np.abs(twice - once).max() < 1e-10, "every sample counted twice is the same problem"


def test_von_mises_kernels_are_normalised_periodic_and_centred_on_their_phases():
    n_basis = 8
    phi = np.linspace(-7.0, 14.0, 1001)
    got = von_mises_features(phi, n_basis)
    assert got.shape == (phi.size, n_basis)
    assert np.allclose(got.sum(axis=1), 1.0, rtol=0.0, atol=1e-14)
    assert np.allclose(von_mises_features(phi + 2.0 * math.pi, n_basis), got, rtol=0.0, atol=1e-12)
    centres = 2.0 * math.pi * np.arange(n_basis) / n_basis
    at_centres = von_mises_features(centres, n_basis)
    assert np.array_equal(np.argmax(at_centres, axis=1), np.arange(n_basis))
    # exp(h (cos(phi - c_i) - 1)) with h = 2.5 n: the neighbour's share at a centre
    h = 2.5 * n_basis
    assert at_centres[0, 1] / at_centres[0, 0] == pytest.approx(math.exp(h * (math.cos(2 * math.pi / n_basis) - 1)))
    assert at_centres[0, 1] == pytest.approx(at_centres[0, -1], rel=1e-12), "symmetric about its centre"


def test_the_penalties_act_on_the_kernels_forces_as_the_dense_formula():
    """``ridge_weights`` with ``scale`` and a P-spline ``smoothness`` (per difference) solves the stated problem."""
    rng = np.random.default_rng(1)
    phi, targets = rng.random((60, 9)), rng.random((60, 2))
    scale, mu = np.linspace(1.0, 0.01, 9), rng.random(7)
    got = ridge_weights(phi, targets, 1e-3, mu, scale=scale)
    S_inv = np.diag(1.0 / scale)
    G = (phi @ S_inv).T @ (phi @ S_inv)
    m = np.trace(G) / 9
    delta = np.diff(np.eye(9), n=2, axis=0)
    A = G + m * 1e-3 * np.eye(9) + m * delta.T @ np.diag(mu) @ delta
    np.testing.assert_allclose(got, S_inv @ np.linalg.solve(A, (phi @ S_inv).T @ targets), rtol=1e-10)
    # a linear trend in the forces is not penalised: a force linear in the kernels' centres is fitted as without
    lin = phi @ np.outer(np.linspace(-1.0, 2.0, 9) / scale, [1.0, -0.5])
    np.testing.assert_allclose(ridge_weights(phi, lin, 1e-12, 10.0, scale=scale) * scale[:, None],
                               np.outer(np.linspace(-1.0, 2.0, 9), [1.0, -0.5]), atol=1e-6)
