"""Kernel bases of the forcing term (Eq. 2) and their dense lookup tables.

The forcing term is evaluated online from a table sampled densely in the primitive's progress
``s`` and interpolated linearly, so one step costs the same whatever the number of basis
functions (O(1)); the table is rebuilt only when the weights change.
"""
import numpy as np
from scipy.signal import oaconvolve

TABLE_RESOLUTION = 2048   # table samples per unit of progress (demonstration or cycle)


GAUSSIAN_BAND = 13  # kernels evaluated around each sample: +-6 widths, beyond them < 1e-7


def gaussian_sigma(n_basis):
    """Width of the Gaussian kernels in progress units: half their spacing."""
    return 0.5 / max(n_basis - 1, 1)


def gaussian_band(s, n_basis, alpha):
    """The non-negligible part of Eq. 2's features: kernel indices and values (n, band).

    Kernels are Gaussians in progress ``s = -ln(u) / alpha`` (evenly spaced in time), width half
    their spacing; the values are ``Psi_i(u) / sum_j Psi_j(u) * u``. Only the ``GAUSSIAN_BAND``
    kernels nearest to each sample are evaluated (the others are below 1e-7 of the nearest), so
    the cost per sample does not depend on the number of kernels.
    """
    s = np.asarray(s, dtype=float)
    band = min(GAUSSIAN_BAND, n_basis)
    spacing = 1.0 / max(n_basis - 1, 1)
    sigma = gaussian_sigma(n_basis)
    first = np.clip(np.rint(s / spacing).astype(int) - band // 2, 0, n_basis - band)
    idx = first[:, None] + np.arange(band)[None, :]
    d = (s[:, None] - idx * spacing) / sigma
    # subtract the smallest exponent before exp so that the normalisation never underflows
    e = -0.5 * d * d
    e -= e.max(axis=1, keepdims=True)
    psi = np.exp(e)
    vals = psi / psi.sum(axis=1, keepdims=True) * np.exp(-alpha * s)[:, None]
    return idx, vals


def gaussian_features(s, n_basis, alpha):
    """Dense features (n, n_basis) of Eq. 2 (see :func:`gaussian_band`)."""
    idx, vals = gaussian_band(s, n_basis, alpha)
    out = np.zeros((idx.shape[0], n_basis))
    np.put_along_axis(out, idx, vals, axis=1)
    return out


def gaussian_rows_per_spacing(n_basis):
    """Rows of a discrete DMP's forcing table per kernel spacing: 48, and at least 1024 per
    unit of progress (the phase factor ``u`` must be resolved too when there are few kernels)."""
    return max(48, -(-1024 // max(n_basis - 1, 1)))


def gaussian_table(weights, alpha, n_rows):
    """Eq. 2's forcing term on a fine even grid, by convolution (the table of a discrete DMP).

    With ``R = gaussian_rows_per_spacing(n_basis)`` rows per kernel spacing, kernel ``i`` sits on row
    ``i R`` and its value on row ``r`` is ``g(r - i R)`` for one fixed sampled Gaussian ``g``. So
    ``sum_i Psi_i w_i`` is the weights, placed every ``R`` rows, convolved with ``g``, and
    ``sum_i Psi_i`` the same with ones: two short convolutions instead of ``rows x n_basis``
    exponentials. Row ``r`` is at progress ``r / (R (n_basis - 1))``.
    """
    n_basis, dim = weights.shape
    R = gaussian_rows_per_spacing(n_basis)
    half = 8 * R  # the kernel reaches 16 widths (8 spacings): e^-128, negligible
    k = np.arange(-half, half + 1) / R  # distance in spacings; sigma is half a spacing
    g = np.exp(-2.0 * k * k)
    length = max(n_rows, (n_basis - 1) * R + 1)
    spikes = np.zeros((length + 2 * half, dim + 1))
    spikes[half:half + (n_basis - 1) * R + 1:R, :dim] = weights
    spikes[half:half + (n_basis - 1) * R + 1:R, dim] = 1.0
    conv = oaconvolve(spikes, g[:, None], mode="valid", axes=0)[:n_rows]
    s = np.arange(n_rows) / (R * max(n_basis - 1, 1))
    return conv[:, :dim] / conv[:, dim:] * np.exp(-alpha * s)[:, None]



def von_mises_features(phi, n_basis):
    """Normalised von Mises kernels ``exp(h (cos(phi - c_i) - 1))`` of the periodic DMP.

    Parameters
    ----------
    phi : ndarray (n,)
        Phase in radians.
    n_basis : int

    Returns
    -------
    ndarray (n, n_basis)
    """
    phi = np.asarray(phi, dtype=float)[:, None]
    centers = np.linspace(0.0, 2.0 * np.pi, n_basis, endpoint=False)[None, :]
    h = 2.5 * n_basis
    psi = np.exp(h * (np.cos(phi - centers) - 1.0))
    return psi / psi.sum(axis=1, keepdims=True)


def ridge_weights(features, targets, regularization=1e-9):
    """Regularised least squares ``W = (Phi^T Phi + lambda I)^-1 Phi^T F``, all dimensions at once.

    ``lambda`` is relative to the mean diagonal of ``Phi^T Phi`` so that it does not depend on
    the number of samples.
    """
    G = features.T @ features
    lam = regularization * max(np.trace(G) / G.shape[0], 1e-300)
    return np.linalg.solve(G + lam * np.eye(G.shape[0]), features.T @ targets)
