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
Periodic DMP: von Mises kernels, an anchor point, amplitude and frequency.

Transformation system of Eq. 1 with a periodic canonical system ``tau dphi/dt = 1``,
``tau = 1 / (2 pi f)``::

    tau dv/dt = K (g - y) - D v + r f(phi),     tau dy/dt = v
    f(phi) = sum_i Psi_i(phi) w_i / sum_i Psi_i(phi),  Psi_i = exp(h (cos(phi - c_i) - 1))

``g`` is the anchor (the centre of the pattern), ``r`` the amplitude factor: because Eq. 1 is
linear in ``z = y - g``, the steady pattern around the anchor scales exactly by ``r``.
The frequency ``f`` is the canonical clock's rate, so changing it (or the temporal factor ratio)
changes how fast the pattern is drawn and not its shape.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import transformation
from ccdmp_ros.core.basis import ridge_weights, von_mises_features
from ccdmp_ros.core.canonical_clock import PERIODIC
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.primitive import check_vector, Primitive

__all__ = ["PeriodicDMP", "TWO_PI"]

TWO_PI = 2.0 * math.pi


class PeriodicDMP(Primitive):
    """
    A periodic movement primitive of any dimension.

    Parameters
    ----------
    weights : ndarray (n_basis, dim)
    anchor : ndarray (dim,)
    period : float
        Seconds per cycle (1 / frequency).
    start, start_velocity : ndarray (dim,)
        A state on the learned limit cycle at phase 0 (dy/dt in units per second), where a
        reset starts by default so that the pattern has no transient.
    K : float
    amplitude_rows : slice, optional
        Dimensions the amplitude factor acts on (default all; a pose scales only its position).

    """

    kind = PERIODIC
    time_scale = TWO_PI

    def __init__(self, weights: ArrayLike, anchor: ArrayLike, period: float, start: ArrayLike,
                 start_velocity: ArrayLike, K: float = transformation.DEFAULT_K,
                 amplitude_rows: slice | None = None) -> None:
        super().__init__(weights, anchor, period, K)
        self.demo_start = check_vector("start", start, self.dim)
        self.demo_start_velocity = check_vector("start velocity", start_velocity, self.dim)
        self.amplitude_rows = amplitude_rows

    @property
    def frequency(self) -> float:
        return 1.0 / self.duration

    @property
    def anchor(self) -> NDArray[np.float64]:
        return self.attractor

    def features(self, s: ArrayLike) -> NDArray[np.float64]:
        return von_mises_features(TWO_PI * np.asarray(s, dtype=float), self.n_basis)

    def _table_span(self):
        return 1.0

    def _table_index(self, s):
        return (s % 1.0) * self._res

    def _table_indices(self, s):
        return (np.asarray(s) % 1.0) * self._res

    def _scale_matrix(self):
        rows = self._gain_rows()
        A = np.eye(self.dim)
        A[rows, rows] *= self.amplitude
        return A @ self.scaling

    def set_amplitude(self, r: float) -> None:
        """Scale the pattern around the anchor by ``r`` (> 0) from now on."""
        if not (math.isfinite(r) and r > 0):
            raise CCDMPError(f"amplitude must be finite and positive, got {r!r}")
        self.amplitude = float(r)
        self._apply_scaling()
        self._refresh_force()

    def set_anchor(self, anchor: ArrayLike) -> None:
        """Move the anchor; the pattern is drawn around the new one after a short transient."""
        anchor = check_vector("anchor", anchor, self.dim)
        self.attractor = anchor.copy()
        self._B[4] = anchor

    def start_from(self, y0: ArrayLike | None = None, dy0: ArrayLike | None = None) -> None:
        """
        Start at phase 0 from ``y0``.

        The default is the learned limit cycle's state at phase 0, at the current amplitude: no
        transient.
        """
        if y0 is None:
            # the limit-cycle state at phase 0, with the current amplitude
            rows = self._gain_rows()
            z = self.demo_start - self.attractor
            dz = self.demo_start_velocity.copy()
            z[rows] *= self.amplitude
            dz[rows] *= self.amplitude
            y0 = self.attractor + z
            dy0 = dz
        y0 = check_vector("start", y0, self.dim)
        dy0 = np.zeros(self.dim) if dy0 is None else check_vector("start velocity", dy0, self.dim)
        self.set_state(0.0, y0, dy0)

    @classmethod
    def fit(cls, t: ArrayLike, y: ArrayLike, dy: ArrayLike, ddy: ArrayLike, frequency: float, n_basis: int = 30,
            K: float = transformation.DEFAULT_K, phase0: float = 0.0, anchor: ArrayLike | None = None,
            amplitude_rows: slice | None = None, regularization: float = 1e-9,
            phase: ArrayLike | None = None) -> PeriodicDMP:
        """
        Learn from an evenly sampled demonstration of several periods (Sec. III-E).

        Every sample contributes at its phase ``phi``, so the weights are the least-squares average
        over all periods; the targets invert Eq. 1, ``F = tau^2 ddy - K (g - y) + D tau dy``; the
        anchor is the mean of the demonstration unless given. By default
        ``phi = phase0 + 2 pi f (t - t0)`` and ``tau = 1 / (2 pi f)``; a measured ``phase`` (n,)
        (radians per sample, e.g. ``2 pi`` times :attr:`ccdmp_ros.core.decomposition.Decomposition.phase`)
        replaces it for a demonstration whose tempo drifts, with the local
        ``tau = 1 / (dphi/dt)``, so that the periods are not blurred. ``frequency`` stays the
        primitive's (mean) frequency.
        """
        t = np.asarray(t, dtype=float)
        y = np.asarray(y, dtype=float)
        if not (math.isfinite(frequency) and frequency > 0):
            raise CCDMPError(f"frequency must be finite and positive, got {frequency!r}")
        if y.shape[0] < n_basis:
            raise CCDMPError(f"demonstration has {y.shape[0]} samples, fewer than the {n_basis} basis functions")
        g = y.mean(axis=0) if anchor is None else np.asarray(anchor, dtype=float)
        D = 2.0 * math.sqrt(K)
        if phase is None:
            phi = phase0 + TWO_PI * frequency * (t - t[0])
            tau = 1.0 / (TWO_PI * frequency)
        else:
            phi = np.asarray(phase, dtype=float)
            if phi.shape != t.shape or not np.all(np.isfinite(phi)) or np.any(np.diff(phi) <= 0):
                raise CCDMPError(f"periodic fit: the phase must be {t.size} finite, increasing values (rad), "
                                 f"one per sample")
            tau = (1.0 / np.gradient(phi, t))[:, None]
        F = tau * tau * ddy - K * (g - y) + D * tau * dy
        W = ridge_weights(von_mises_features(phi, n_basis), F, regularization)
        # the limit-cycle state at phase 0 (the first sample at that phase of the fitted cycle)
        model = cls(W, g, 1.0 / frequency, y[0], dy[0], K=K, amplitude_rows=amplitude_rows)
        model._set_limit_cycle_start()
        return model

    def _set_limit_cycle_start(self):
        """Find the periodic steady state (phase 0) by running the linear system a few cycles."""
        n = int(self._res)
        s = np.arange(0, 3 * n + 1) / n
        self._ensure_table()
        F = self._table[np.arange(s.size) % n]
        z, dz = transformation.rollout(self.K, TWO_PI / n, np.zeros(self.dim), np.zeros(self.dim), F)
        self.demo_start = z[-1] + self.attractor
        self.demo_start_velocity = dz[-1] * TWO_PI / self.duration
