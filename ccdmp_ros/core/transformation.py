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
The critically damped transformation system of Eq. 1, integrated exactly.

In normalised time ``s = t / tau`` Eq. 1 is the same linear system for every temporal factor::

    z'' + D z' + K z = F(s),     z = y - g,  D = 2 sqrt(K)  (critically damped),

with ``' = d/ds`` and ``F`` the (scaled) forcing term. It is linear and time invariant, so over a
step of length ``h`` with ``F`` varying linearly between its end values (first-order hold) the new
state is an exact linear combination of the old one and the two forcing samples::

    [z, z']_{k+1} = C(h) @ [z_k, z'_k, F_k, F_{k+1}]

``C`` has a closed form (below). The paper integrates Eq. 9 with explicit Euler; the exact update is
unconditionally stable, needs no sub-stepping at 100 Hz or after a pause, and makes a trajectory
sampled at uneven times agree with an evenly sampled one up to the forcing interpolation.

For a whole trajectory on an even grid the same recursion is a second-order IIR filter with a
double pole at ``exp(-sqrt(K) h)``; :func:`rollout` runs it with :func:`scipy.signal.lfilter`
(no Python loop per step).
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["DEFAULT_K", "step_coefficients", "step_coefficient_values", "rollout"]

DEFAULT_K = 156.25  # alpha_y = 25, beta_y = alpha_y / 4: the usual critically damped DMP gains


def step_coefficients(K: float, h: float, out: NDArray[np.float64] | None = None) -> NDArray[np.float64]:
    """
    Exact first-order-hold coefficients ``C(h)`` (2, 4) of the system ``z'' + D z' + K z = F``.

    Rows give ``z`` and ``z'`` after the step; columns weigh ``z, z', F_k, F_{k+1}``
    (:func:`step_coefficient_values` as an array).
    """
    c = np.empty((2, 4)) if out is None else out
    c.flat[:] = step_coefficient_values(K, h)
    return c


def step_coefficient_values(K: float, h: float) -> tuple[float, float, float, float, float, float, float, float]:
    """
    Return :func:`step_coefficients` as 8 floats, row by row: the online step's form (no array).

    A clock driven by a partner, or a control loop with jitter, changes ``h`` every step, so these
    are recomputed every step there.
    """
    w = math.sqrt(K)
    wh = w * h
    if wh < 1e-3:
        # Taylor series (third order in h): the closed form below cancels badly for tiny steps.
        h2 = h * h
        h3 = h2 * h
        return (1.0 - K * h2 / 2.0 + w * K * h3 / 3.0, h - w * h2 + K * h3 / 2.0,
                h2 / 3.0 - w * h3 / 4.0, h2 / 6.0 - w * h3 / 12.0,
                -K * h + w * K * h2 - K * K * h3 / 2.0, 1.0 - 2.0 * w * h + 1.5 * K * h2 - 2.0 * w * K * h3 / 3.0,
                h / 2.0 - 2.0 * w * h2 / 3.0 + 3.0 * K * h3 / 8.0, h / 2.0 - w * h2 / 3.0 + K * h3 / 8.0)
    E = math.exp(-wh)
    P = 1.0 - (1.0 + wh) * E
    Q = h * (1.0 - E)
    R = 1.0 - E + wh * E
    S = K * h * E
    iw2 = 1.0 / K
    ihw2 = 1.0 / (h * K)
    ihw3 = 1.0 / (h * K * w)
    return ((1.0 + wh) * E, h * E, P * (iw2 + 2.0 * ihw3) - Q * ihw2, -2.0 * P * ihw3 + Q * ihw2,
            -K * h * E, (1.0 - wh) * E, S * (iw2 + 2.0 * ihw3) - R * ihw2, -2.0 * S * ihw3 + R * ihw2)


def rollout(K: float, h: float, z0: ArrayLike, dz0: ArrayLike,
            forcing: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """
    Exact response of the system to forcing samples on an even grid of step ``h``.

    Parameters
    ----------
    K : float
        Spring constant.
    h : float
        Step in normalised time.
    z0, dz0 : ndarray (d,)
        Initial ``z`` and ``z'``.
    forcing : ndarray (n, d)
        ``F`` at the grid points ``s_0 + k h``.

    Returns
    -------
    z, dz : ndarray (n, d)

    """
    forcing = np.asarray(forcing, dtype=float)
    n, d = forcing.shape
    z = np.empty((n, d))
    dz = np.empty((n, d))
    z[0] = z0
    dz[0] = dz0
    if n == 1:
        return z, dz
    C = step_coefficients(K, h)
    A = C[:, :2]
    B0 = C[:, 2]
    B1 = C[:, 3]
    z[1] = C[0, 0] * z0 + C[0, 1] * dz0 + B0[0] * forcing[0] + B1[0] * forcing[1]
    dz[1] = C[1, 0] * z0 + C[1, 1] * dz0 + B0[1] * forcing[0] + B1[1] * forcing[1]
    if n == 2:
        return z, dz
    lam = math.exp(-math.sqrt(K) * h) if math.sqrt(K) * h >= 1e-3 else 0.5 * (A[0, 0] + A[1, 1])
    # Cayley-Hamilton: x_n - 2 lam x_{n-1} + lam^2 x_{n-2} = c0 F_{n-2} + c1 F_{n-1} + c2 F_n
    M = A - 2.0 * lam * np.eye(2)
    c0 = M @ B0
    c1 = M @ B1 + B0
    c2 = B1
    # scipy.signal costs 1.5 s to import: only offline rollouts need it, not every command
    from scipy.signal import lfilter, lfiltic

    a = np.array([1.0, -2.0 * lam, lam * lam])
    for row, out in ((0, z), (1, dz)):
        b = np.array([c2[row], c1[row], c0[row]])
        zi = np.empty((2, d))
        for j in range(d):
            zi[:, j] = lfiltic(b, a, y=[out[1, j], out[0, j]], x=[forcing[1, j], forcing[0, j]])
        out[2:] = lfilter(b, a, forcing[2:], axis=0, zi=zi)[0]
    return z, dz
