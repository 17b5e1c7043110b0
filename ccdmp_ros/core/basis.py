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
Kernel bases of the forcing term (Eq. 2) and their dense lookup tables.

The forcing term is evaluated online from a table sampled densely in the primitive's progress
``s`` and interpolated linearly, so one step costs the same whatever the number of basis
functions (O(1)); the table is rebuilt only when the weights change.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["TABLE_RESOLUTION", "GAUSSIAN_BAND", "gaussian_sigma", "gaussian_band", "gaussian_features",
           "gaussian_rows_per_spacing", "gaussian_table", "von_mises_features", "ridge_weights"]

TABLE_RESOLUTION = 2048   # table samples per unit of progress (demonstration or cycle)


GAUSSIAN_BAND = 13  # kernels evaluated around each sample: +-6 widths, beyond them < 1e-7


def gaussian_sigma(n_basis: int) -> float:
    """Width of the Gaussian kernels in progress units: half their spacing."""
    return 0.5 / max(n_basis - 1, 1)


def gaussian_band(s: ArrayLike, n_basis: int, alpha: float) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """
    Return the non-negligible part of Eq. 2's features: kernel indices and values (n, band).

    Kernels are Gaussians in progress ``s = -ln(u) / alpha`` (evenly spaced in time), width half
    their spacing; the values are ``Psi_i(u) / sum_j Psi_j(u) * u``. Only the ``GAUSSIAN_BAND``
    kernels nearest to each sample are evaluated (the others are below 1e-7 of the nearest), so
    the cost per sample does not depend on the number of kernels.
    """
    s = np.asarray(s, dtype=float)
    band = min(GAUSSIAN_BAND, n_basis)
    x = s * max(n_basis - 1, 1)  # progress in kernel spacings
    first = np.clip(np.rint(x).astype(np.intp) - band // 2, 0, n_basis - band)
    idx = first[:, None] + np.arange(band)[None, :]
    d = x[:, None] - idx
    # sigma is half a spacing: -(d / sigma)^2 / 2 = -2 d^2; shift by the largest exponent of
    # each row so that the normalisation never underflows
    e = -2.0 * d * d
    e -= e.max(axis=1, keepdims=True)
    psi = np.exp(e)
    vals = psi * (np.exp(-alpha * s) / psi.sum(axis=1))[:, None]
    return idx, vals


def gaussian_features(s: ArrayLike, n_basis: int, alpha: float) -> NDArray[np.float64]:
    """Dense features (n, n_basis) of Eq. 2 (see :func:`gaussian_band`)."""
    idx, vals = gaussian_band(s, n_basis, alpha)
    out = np.zeros((idx.shape[0], n_basis))
    out[np.arange(idx.shape[0])[:, None], idx] = vals
    return out


def gaussian_rows_per_spacing(n_basis: int) -> int:
    """
    Rows of a discrete DMP's forcing table per kernel spacing.

    48, and at least 1024 per unit of progress (the phase factor ``u`` must be resolved too when there are few kernels).
    """
    return max(48, -(-1024 // max(n_basis - 1, 1)))


def gaussian_table(weights: NDArray[np.float64], alpha: float, n_rows: int) -> NDArray[np.float64]:
    """
    Eq. 2's forcing term on a fine even grid (the table of a discrete DMP), polyphase.

    With ``R = gaussian_rows_per_spacing(n_basis)`` rows per kernel spacing, row ``r = k R + p``
    sits ``p / R`` spacings after kernel ``k``, so its kernel values depend only on ``p`` and the
    distance in whole spacings: ``sum_i Psi_i w_i`` on all the rows of phase ``p`` is a short
    correlation of the weights with ``2 M + 1`` fixed kernel values, for every ``p`` in one
    matrix product. Kernels more than ``M = 5`` spacings away (below e^-50 of one at the row)
    are left out. Row ``r`` is at progress ``r / (R (n_basis - 1))``.
    """
    n_basis, dim = weights.shape
    R = gaussian_rows_per_spacing(n_basis)
    M = 5
    K = -(-n_rows // R) + 1
    padded = np.zeros((K + 2 * M, dim + 1))
    padded[M:M + n_basis, :dim] = weights
    padded[M:M + n_basis, dim] = 1.0  # the normalisation sum_i Psi_i rides along
    windows = np.lib.stride_tricks.sliding_window_view(padded, 2 * M + 1, axis=0)[:K]  # (K, dim+1, 2M+1)
    offset = (M - np.arange(2 * M + 1))[:, None] + np.arange(R)[None, :] / R  # spacings to kernel
    G = np.exp(-2.0 * offset * offset)  # sigma = half a spacing
    sums = np.matmul(windows, G).transpose(0, 2, 1).reshape(K * R, dim + 1)[:n_rows]
    s = np.arange(n_rows) / (R * max(n_basis - 1, 1))
    return sums[:, :dim] / sums[:, dim:] * np.exp(-alpha * s)[:, None]


def von_mises_features(phi: ArrayLike, n_basis: int) -> NDArray[np.float64]:
    """
    Normalised von Mises kernels ``exp(h (cos(phi - c_i) - 1))`` of the periodic DMP.

    Parameters
    ----------
    phi : ndarray (n,)
        Phase in radians.
    n_basis : int
        Number of kernels.

    Returns
    -------
    ndarray (n, n_basis)

    """
    phi = np.asarray(phi, dtype=float)[:, None]
    centers = np.linspace(0.0, 2.0 * np.pi, n_basis, endpoint=False)[None, :]
    h = 2.5 * n_basis
    psi = np.exp(h * (np.cos(phi - centers) - 1.0))
    return psi / psi.sum(axis=1, keepdims=True)


def ridge_weights(features: NDArray[np.float64], targets: NDArray[np.float64],
                  regularization: float = 1e-9, smoothness: float | ArrayLike = 0.0,
                  scale: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """
    Regularised least squares for the weights, all dimensions at once.

    With ``scale = None`` and no ``smoothness``: ``W = (Phi^T Phi + lambda I)^-1 Phi^T F``.
    In general the penalties act on ``V = diag(scale) W`` (``scale`` (n_basis,) > 0: what one unit
    of each weight contributes, a discrete DMP's phase ``u`` at the kernel's centre, so that ``V``
    is the force of each kernel and every kernel is penalised on the scale of the data)::

        min_W |Phi W - F|^2 + m (lambda |V|^2 + mu |Delta V|^2),     V = diag(scale) W

    ``Delta`` the second difference between neighbouring kernels (a P-spline penalty, Eilers and
    Marx 1996: a linear trend in the forces is free, a kernel that alternates with its neighbours
    is not), ``lambda = regularization``, ``mu = smoothness`` (a number, or one per second
    difference, (n_basis - 2,)), and ``m`` the mean diagonal of ``Phi~^T Phi~`` with
    ``Phi~ = Phi diag(scale)^-1`` (the Gram matrix of the forces),
    so that neither depends on the number of samples.
    """
    n = features.shape[1]
    s = np.ones(n) if scale is None else np.asarray(scale, dtype=float)
    scaled = features / s[None, :]
    G = scaled.T @ scaled
    m = max(np.trace(G) / n, 1e-300)
    A = G + (m * regularization) * np.eye(n)
    mu = np.asarray(smoothness, dtype=float)
    if n > 2 and np.any(mu > 0):
        # Delta^T diag(mu) Delta, pentadiagonal: difference j is v_j - 2 v_(j+1) + v_(j+2)
        mu = m * np.broadcast_to(mu, (n - 2,))
        j = np.arange(n - 2)
        c = (1.0, -2.0, 1.0)
        for p in range(3):
            for q in range(3):
                np.add.at(A, (j + p, j + q), mu * (c[p] * c[q]))
    return np.linalg.solve(A, scaled.T @ targets) / s[:, None]
