"""Kernel bases of the forcing term (Eq. 2) and their dense lookup tables.

The forcing term is evaluated online from a table sampled densely in the primitive's progress
``s`` and interpolated linearly, so one step costs the same whatever the number of basis
functions (O(1)); the table is rebuilt only when the weights change.
"""
import numpy as np

TABLE_RESOLUTION = 2048   # table samples per unit of progress (demonstration or cycle)
DISCRETE_TABLE_SPAN = 3.0  # discrete tables cover s in [0, 3] (u down to 1e-6), then decay


def gaussian_features(s, n_basis, alpha):
    """Normalised Gaussian kernels times the phase, Eq. 2: ``Psi_i(u) / sum Psi * u``.

    The kernels are placed evenly in progress ``s = -ln(u) / alpha`` (evenly in time), with a
    width of half their spacing, so that every part of the movement gets the same resolution.

    Parameters
    ----------
    s : ndarray (n,)
        Progress (0 at the start, 1 at the demonstration's end).
    n_basis : int
    alpha : float
        Decay constant of the canonical system (Eq. 3).

    Returns
    -------
    ndarray (n, n_basis)
    """
    s = np.asarray(s, dtype=float)[:, None]
    centers = np.linspace(0.0, 1.0, n_basis)[None, :]
    sigma = 0.5 / max(n_basis - 1, 1)
    psi = np.exp(-0.5 * ((s - centers) / sigma) ** 2)
    total = psi.sum(axis=1, keepdims=True)
    # Beyond the last kernel the normalisation keeps the last weight (sum never underflows to 0
    # inside the table span because the distance to the nearest kernel is then the same).
    total = np.where(total > 1e-300, total, 1e-300)
    return psi / total * np.exp(-alpha * s)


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
