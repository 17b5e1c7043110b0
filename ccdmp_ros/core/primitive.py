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
What the discrete and periodic DMPs share: an exactly integrated Eq. 1 with a tabulated force.

A primitive lives in its own *internal time* ``theta`` (demonstration durations for a discrete
primitive, radians of phase for a periodic one); the canonical clock hands it progress ``s`` and
``theta = time_scale * s``. Its state ``(y, dy/dt)`` and the forcing samples live in one
preallocated buffer, so that :meth:`Primitive.advance_to` allocates no arrays, and the forcing
term is read from a dense table (linear interpolation), so a step costs the same whatever the
number of basis functions.
"""
from __future__ import annotations

import copy
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import transformation
from ccdmp_ros.core.basis import TABLE_RESOLUTION
from ccdmp_ros.core.canonical_clock import CanonicalClock
from ccdmp_ros.core.errors import CCDMPError

__all__ = ["Primitive", "MAX_STEP_ROWS", "check_vector", "is_even_grid", "check_even_grid"]

MAX_STEP_ROWS = 4  # longest integration step, in forcing-table rows (longer steps are split)
#: Rows of the forcing table scaled at a time, as the progress reaches them. A new start or goal
#: rescales the table; scaled whole it took 11-14 ms for 1000 basis functions (50 000 rows), in
#: the control loop's tick that began the run; a block of rows costs a fraction of a millisecond.
SCALE_BLOCK_ROWS = 2048


def check_vector(name: str, value: ArrayLike, dim: int) -> NDArray[np.float64]:
    """Return a finite float vector of length ``dim``, else raise a :class:`CCDMPError`."""
    v = np.asarray(value, dtype=float)
    if v.shape != (dim,):
        raise CCDMPError(f"{name}: expected shape ({dim},), got {v.shape}")
    if not np.all(np.isfinite(v)):
        raise CCDMPError(f"{name}: contains NaN or Inf")
    return v


def is_even_grid(x: NDArray[np.float64]) -> bool:
    """
    Return True if ``x`` is strictly increasing and evenly spaced.

    Evenly within the float resolution of its magnitude (stamps of ~1.7e9 s resolve only ~0.2 us).
    """
    if x.size < 2:
        return True
    h = np.diff(x)
    tol = 1e-6 * float(h.mean()) + 8 * np.finfo(float).eps * float(np.abs(x).max())
    return not (np.any(h <= 0) or np.ptp(h) > tol)


def check_even_grid(x: NDArray[np.float64], what: str) -> None:
    """Refuse (CCDMPError) values that are not strictly increasing and evenly spaced."""
    if not is_even_grid(x):
        raise CCDMPError(f"{what} must be strictly increasing and evenly spaced")


class Primitive:
    """
    Base of :class:`~ccdmp_ros.core.discrete_dmp.DiscreteDMP` and :class:`~ccdmp_ros.core.periodic_dmp.PeriodicDMP`.

    Not used on its own.

    Subclasses set ``kind`` and ``time_scale`` and implement ``features``, ``_table_span``,
    ``_table_index``/``_table_indices`` (progress -> table row) and :meth:`start_from`.
    """

    kind = None
    time_scale = 1.0

    def __init__(self, weights: ArrayLike, attractor: ArrayLike, duration: float,
                 K: float = transformation.DEFAULT_K) -> None:
        self.weights = np.array(weights, dtype=float)
        if self.weights.ndim != 2 or self.weights.shape[0] < 1:
            raise CCDMPError(f"weights: expected shape (n_basis, dim), got {self.weights.shape}")
        if not np.all(np.isfinite(self.weights)):
            raise CCDMPError("weights: contain NaN or Inf")
        self.n_basis, self.dim = self.weights.shape
        self.attractor = check_vector("goal/anchor", attractor, self.dim)
        if not (math.isfinite(duration) and duration > 0):
            raise CCDMPError(f"duration/period must be finite and positive, got {duration!r}")
        if not (math.isfinite(K) and K > 0):
            raise CCDMPError(f"K must be finite and positive, got {K!r}")
        self.duration = float(duration)
        self.K = float(K)
        self.D = 2.0 * math.sqrt(self.K)  # critical damping
        self.scaling = np.eye(self.dim)
        self.amplitude = 1.0
        # Online state in one buffer, rows: y_A, dy_A, F_a, F_b, g, y_B, dy_B (dy = dy/dt at the
        # base rate). Steps alternate between reading rows 0-4 and writing rows 5-6, and reading
        # rows 2-6 and writing rows 0-1, with the new forcing sample written over the older one:
        # one (2 x 5) matrix product per step, no copies, no allocation.
        self._B = np.zeros((7, self.dim))
        self._B[4] = self.attractor
        self._coeff_values = np.zeros(20)  # both parities' (2, 5) coefficients, in one buffer
        self._parity = 0
        self._bind_views()
        self._interp = np.zeros(2)
        self._gain = None  # optional per-sample gain of the forcing term (amplitude profile)
        self._wraps = self.kind == "periodic"
        self._coeff_h = [-1.0, -1.0]  # the step each parity's coefficients are for
        self._s = 0.0
        self._clock = None
        self._rebuild_table()

    def _bind_views(self):
        """Make the online step's views of :attr:`_B` and of the coefficients (at init, and in a copy)."""
        B = self._B
        self._coeffs = (self._coeff_values[:10].reshape(2, 5), self._coeff_values[10:].reshape(2, 5))
        self._src = (B[0:5], B[2:7])
        self._dst = (B[5:7], B[0:2])
        self._new_force = (B[3], B[2])
        self._out_y = (B[5], B[0])
        self._out_dy = (B[6], B[1])
        # the state is where the last step wrote it (rows 0-1 before the first)
        self.y = self._out_y[1 - self._parity]
        self.dy = self._out_dy[1 - self._parity]

    def __deepcopy__(self, memo):
        """Copy everything; the copy's views are of its own buffers (numpy copies a view as an array)."""
        new = self.__class__.__new__(self.__class__)
        memo[id(self)] = new
        for key, value in self.__dict__.items():
            setattr(new, key, copy.deepcopy(value, memo))
        new._bind_views()
        return new

    # --- forcing term ------------------------------------------------------------------------
    def features(self, s: ArrayLike) -> NDArray[np.float64]:
        """Return the kernel features at progress ``s`` (n,): an array (n, n_basis)."""
        raise NotImplementedError

    def start_from(self, y0: ArrayLike | None = None, dy0: ArrayLike | None = None) -> None:
        """
        Place the primitive at progress 0 with position ``y0`` and velocity ``dy0`` (dy/dt).

        The defaults are the subclass's demonstrated start.
        """
        raise NotImplementedError

    def _table_index(self, s):
        """Float index into the forcing table for progress ``s`` (a float)."""
        raise NotImplementedError

    def _table_indices(self, s):
        """Float indices into the forcing table for progress values ``s`` (ndarray)."""
        raise NotImplementedError

    def _table_span(self):
        raise NotImplementedError

    def _table_values(self, s):
        """Unscaled forcing term at progress ``s`` (n,): (n, dim)."""
        return self.features(s) @ self.weights

    def _rebuild_table(self):
        """
        Forget the forcing table; it is rebuilt when the primitive is next started.

        Fitting computes only the weights; the table is a run-time structure, built once per
        set of weights by :meth:`_ensure_table` (``benchmarks/bench_core.py`` times both).
        """
        self._table = None
        self._scaled = None
        self._filled = 0
        self._res = self._table_resolution()
        n = int(np.ceil(self._table_span() * self._res)) + 1
        self._span = (n - 1) / self._res
        self._max_h = MAX_STEP_ROWS / self._res * self.time_scale

    def _ensure_table(self):
        if self._table is None:
            self._table = self._build_table(int(round(self._span * self._res)) + 1)
            self._apply_scaling()

    def _table_resolution(self):
        """Table rows per unit of progress."""
        return TABLE_RESOLUTION

    def _build_table(self, n):
        """Unscaled forcing term at the ``n`` table points ``k / resolution``: (n, dim)."""
        return self._table_values(np.arange(n) / self._res)

    def _scale_matrix(self):
        """Return the matrix applied to the forcing term: the spatial scaling times the amplitude."""
        return self.amplitude * self.scaling

    def _apply_scaling(self):
        """
        Scale the forcing table anew (a new scaling or amplitude): its first rows now, the rest as the progress comes.

        ``_scaled`` holds the scaled table and ``_dscaled`` its row differences (the slope of the
        linear interpolation); rows ``[0, _filled)`` are valid. The online step reads the table
        inline while the index is below ``_last_index`` (``_filled - 1``) and otherwise goes through
        :meth:`_forcing_into`, which scales the next block first: no check is added to the step.
        """
        if self._table is None:
            return
        if self._scaled is None or self._scaled.shape != self._table.shape:
            self._scaled = np.empty_like(self._table)
            self._dscaled = np.empty_like(self._table)
        self._scale_T = self._scale_matrix().T.copy()
        self._filled = 0
        self._fill_to(SCALE_BLOCK_ROWS)

    def _scale_rows(self, a: int, b: int) -> NDArray[np.float64]:
        """Return the scaled forcing table's rows ``[a, b)`` (a subclass adds what varies row by row)."""
        return self._table[a:b] @ self._scale_T

    def _fill_to(self, k: int) -> None:
        """Make the scaled rows ``[0, k)`` valid, a block of :data:`SCALE_BLOCK_ROWS` at least at a time."""
        n = self._table.shape[0]
        a = self._filled
        k = min(k, n)
        if k <= a:
            return
        b = min(n, max(k, a + SCALE_BLOCK_ROWS))
        self._scaled[a:b] = self._scale_rows(a, b)
        lo = max(a - 1, 0)  # the slope of the last valid row needed this block's first row
        np.subtract(self._scaled[lo + 1:b], self._scaled[lo:b - 1], out=self._dscaled[lo:b - 1])
        if b == n:
            self._dscaled[n - 1] = 0.0
        self._filled = b
        self._last_index = b - 1.0

    def steps_per_progress(self) -> float:
        """Return the integration steps a unit of progress takes at most (steps of ``MAX_STEP_ROWS`` table rows)."""
        return self._res / MAX_STEP_ROWS

    def forcing(self, s: ArrayLike) -> NDArray[np.float64]:
        """
        Return the scaled forcing term ``scale * f`` at progress values ``s`` (n,), as the steps read it.

        That is the scaled table, interpolated.
        """
        return self._forcing_table_at(np.asarray(s, dtype=float))

    def _forcing_into(self, s, out):
        x = self._table_index(s)
        i = int(x)
        if i + 2 > self._filled:
            self._fill_to(i + 2)
        np.multiply(self._dscaled[i], x - i, out=out)
        out += self._scaled[i]

    # --- online integration ------------------------------------------------------------------
    def _set_coefficients(self, h, parity):
        """Write the step coefficients for ``h`` of the steps of ``parity`` only (a partner changes h every step)."""
        if self._table is None:
            self._ensure_table()
        c00, c01, c02, c03, c10, c11, c12, c13 = transformation.step_coefficient_values(self.K, h)
        k = self.time_scale / self.duration  # d theta / dt at the base rate
        # (y, dy/dt) form of C: y - g = z, dy/dt = k z'
        y0, y1, y2, y3, y4 = c00, c01 / k, c02, c03, 1.0 - c00
        d0, d1, d2, d3, d4 = k * c10, c11, k * c12, k * c13, -k * c10
        # even steps read [y, dy, F_prev, F_new, g]; odd steps read [F_new, F_prev, g, y, dy]
        if parity == 0:
            self._coeff_values[:10] = (y0, y1, y2, y3, y4, d0, d1, d2, d3, d4)
        else:
            self._coeff_values[10:] = (y3, y2, y4, y0, y1, d3, d2, d4, d0, d1)
        self._coeff_h[parity] = h

    def set_state(self, s: float, y: ArrayLike, dy: ArrayLike) -> None:
        """Place the primitive at progress ``s`` with position ``y`` and velocity ``dy/dt``."""
        self._ensure_table()
        self._s = float(s)
        self._parity = 0
        self._B[0] = y
        self._B[1] = dy
        self._B[4] = self.attractor
        self._force_sample(self._s, self._B[2])
        self.y, self.dy = self._B[0], self._B[1]

    def _force_sample(self, s, out):
        """Return the forcing sample at progress ``s`` into ``out``, with the gain if one is set."""
        self._forcing_into(s, out)
        if self._gain is not None:
            np.multiply(out, self._gain, out=out)

    def set_gain(self, gain: float | ArrayLike, rows: slice | None = None) -> None:
        """
        Multiply the forcing samples from now on by ``gain`` on ``rows``.

        ``rows`` defaults to the primitive's amplitude rows, else all. Used for an amplitude that
        varies over time.
        """
        if self._gain is None:
            self._gain = np.ones(self.dim)
        self._gain[self._gain_rows() if rows is None else rows] = gain

    def clear_gain(self) -> None:
        """Forget the gain: the forcing samples from now on are the table's (no product per step)."""
        self._gain = None

    def _gain_rows(self):
        """Return the rows an amplitude or gain acts on: ``amplitude_rows`` where a subclass has them."""
        rows = getattr(self, "amplitude_rows", None)
        return slice(0, self.dim) if rows is None else rows

    def _refresh_force(self):
        """Re-evaluate the current forcing sample after a change of scaling or amplitude."""
        self._ensure_table()
        row = self._B[2] if self._parity == 0 else self._B[3]
        self._force_sample(self._s, row)

    def advance_to(self, s: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Integrate exactly to progress ``s`` (>= the current one); return ``(y, dy/dt)``.

        ``dy/dt`` is for the base rate (1 / duration); an owner that runs the clock at another
        rate multiplies it by its rate factor. The returned arrays are views of the primitive's
        state and change with the next call.
        """
        h = (s - self._s) * self.time_scale
        if h > self._max_h:
            # a long step (a slow or paused caller): sub-steps of at most a few table rows, so
            # that the forcing term's first-order hold follows the table and a trajectory
            # sampled unevenly matches an evenly sampled one
            s0 = self._s
            n = int(h / self._max_h) + 1
            for k in range(1, n):
                self.advance_to(s0 + (s - s0) * k / n)
            h = (s - self._s) * self.time_scale
        if h > 0.0:
            p = self._parity
            if h != self._coeff_h[p]:
                self._set_coefficients(h, p)
            # forcing sample: linear interpolation in the table as a 2-row product (inlined: hot path)
            x = s * self._res
            if self._wraps:
                x %= self._res
            if x < self._last_index:
                i = int(x)
                w = self._interp
                w[1] = x - i
                w[0] = 1.0 - w[1]
                np.dot(w, self._scaled[i:i + 2], out=self._new_force[p])
            else:
                self._forcing_into(s, self._new_force[p])
            if self._gain is not None:
                np.multiply(self._new_force[p], self._gain, out=self._new_force[p])
            np.dot(self._coeffs[p], self._src[p], out=self._dst[p])
            self.y = self._out_y[p]
            self.dy = self._out_dy[p]
            self._parity = 1 - p
            self._s = s
        return self.y, self.dy

    def rollout_progress(self, s: ArrayLike,
                         gain: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Offline: states at an even grid of progress values ``s`` (n,) from the current state.

        Uses the linearity of Eq. 1 (an IIR filter, :func:`transformation.rollout`): the forcing
        samples are known in advance, so the whole trajectory is one filter pass. ``gain`` (n,)
        optionally multiplies the forcing sample of each step (on the gain rows, as
        :meth:`set_gain` does online, held over the step's sub-steps). Returns ``y`` (n, dim) and
        ``dy/dt`` (n, dim) at the base rate; the online state is left unchanged.
        """
        s = np.asarray(s, dtype=float)
        if s.ndim != 1 or s.size < 1:
            raise CCDMPError("rollout: progress must be a non-empty 1-D array")
        if abs(s[0] - self._s) > 1e-12:
            raise CCDMPError(f"rollout: must start at the current progress {self._s}")
        if not is_even_grid(s):
            if np.any(np.diff(s) < 0):
                raise CCDMPError("rollout: progress must not decrease")
            return self._rollout_stepped(s, gain)
        h = float(s[1] - s[0]) * self.time_scale if s.size > 1 else 1.0
        # the same sub-steps as advance_to takes for steps longer than MAX_STEP_ROWS
        n_sub = int(h / self._max_h) + 1 if h > self._max_h else 1
        if n_sub > 1:
            s = s[0] + (s[1] - s[0]) / n_sub * np.arange((s.size - 1) * n_sub + 1)
            h /= n_sub
        F = self._forcing_table_at(s)
        if gain is not None:
            gain = np.asarray(gain, dtype=float)
            fine = np.concatenate([gain[:1], np.repeat(gain[1:], n_sub)])
            F[:, self._gain_rows()] *= fine[:, None]
        elif self._gain is not None:
            F *= self._gain
        k = self.time_scale / self.duration
        z, dz = transformation.rollout(self.K, h, self.y - self.attractor, self.dy / k, F)
        return z[::n_sub] + self.attractor, dz[::n_sub] * k

    def _rollout_stepped(self, s, gain):
        """
        Offline states on an uneven progress grid (a tempo profile warps the follower's clock).

        The online steps themselves, from a copy of the online state that is then restored.
        """
        saved = (self._B.copy(), self._parity, self._s, None if self._gain is None else self._gain.copy())
        y = np.empty((s.size, self.dim))
        dy = np.empty((s.size, self.dim))
        try:
            for k, sk in enumerate(s):
                if gain is not None:
                    self.set_gain(gain[k])
                yk, dyk = self.advance_to(float(sk))
                y[k] = yk
                dy[k] = dyk
        finally:
            B, self._parity, self._s, self._gain = saved
            self._B[:] = B
            self._bind_views()  # y and dy where the restored parity's last step wrote them
        return y, dy

    def _forcing_table_at(self, s):
        self._ensure_table()
        self._fill_to(self._table.shape[0])
        x = self._table_indices(s)
        i = x.astype(int)
        return self._scaled[i] + self._dscaled[i] * (x - i)[:, None]

    # --- standalone use with its own one-dimensional clock --------------------------------------
    def reset(self, t0: float = 0.0, y0: ArrayLike | None = None, dy0: ArrayLike | None = None) -> None:
        """Start the primitive at time ``t0`` (s) from ``y0`` (default: the demonstration's start)."""
        self._clock = CanonicalClock([self.kind], [1.0 / self.duration])
        self._clock.reset(t0)
        self.start_from(y0, dy0)

    def step(self, t: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Advance the canonical clock to time ``t`` (s) and return ``(y, dy/dt)``.

        The same meaning as :meth:`ccdmp_ros.core.ccdmp.CCDMP.step`, with the world as the leader.
        """
        if self._clock is None:
            self.reset(t)
        s = self._clock.advance(t)[0]
        return self.advance_to(s)

    def rollout(self, t: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Offline trajectory at an even time grid ``t`` (n,) starting at the last reset/step time."""
        if self._clock is None:
            self.reset(t[0])
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 1:
            raise CCDMPError("rollout: times must be a non-empty 1-D array")
        check_even_grid(t, "rollout: times")
        # an exactly even progress grid (t may be seconds since 1970, resolved to ~0.2 us)
        ends = self._clock.progress[0] + (t[[0, -1]] - self._clock.time) / self.duration
        return self.rollout_progress(np.linspace(ends[0], ends[1], t.size))
