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
The multi-dimensional canonical clock (Eq. 3 and its periodic counterpart).

Every primitive of a CCDMP owns one dimension of a single clock, so that leader and follower
stay synchronised (Sec. III-C: "one solution is to have a multi-dimensional canonical system.
Consequently, the ratio between the temporal factors governs the synchronization"). Each
dimension integrates its *progress* ``s`` (demonstration durations for a discrete dimension,
cycles for a periodic one); its phase follows in closed form:

* discrete (Eq. 3, ``tau du/dt = -alpha u``): ``u = exp(-alpha s)``, 1 at the start, 0.01 at the
  demonstration's end for the default ``alpha = ln 100``;
* periodic: ``phi = 2 pi s (mod 2 pi)``.

Dimension 0, the leader's, is driven by elapsed time; every other dimension is driven *through
the leader's progress* by its ratio of temporal factors::

    ds_0/dt = r_0 c_0(t),        ds_i/ds_0 = c_i(t) w_i(s_0) r_i / r_0     (i >= 1)

with ``r_i = 1 / tau_i`` the demonstrated rate (1/duration or the frequency in Hz), ``c_i`` the
dimension's *rate factor* (``c_last`` is the temporal factor ratio of Fig. 6) and ``w_i`` an
optional tempo profile (:class:`ccdmp_ros.core.profiles.TempoProfile`, 1 when absent): the
demonstration's local frequency over its mean, so that a follower whose demonstration drifted in
tempo stays in phase with its leader. Whatever drives the leader, the followers keep pace with it.

Because the clock is a function of elapsed time and not of a step counter, a caller that steps at
an uneven rate, pauses or runs on simulated time sees the same phases at the same times. Changing a
rate factor re-anchors the clock so the phases stay continuous; with ``ramp_s > 0`` the factor
moves linearly to its new value over that time, so the speeds (and the follower's velocity) stay
continuous too. While a ramp runs or a tempo profile is set, the progress is integrated per step by
Simpson's rule, split at the ramps' ends: exact for the piecewise-linear speeds of ramps, and the
same on any step pattern up to the tempo profile's curvature.

Phase stopping (Ijspeert et al. 2013, Sec. 2.1.5: the canonical system slowed by the tracking error) is a
*hold factor* ``k`` in [0, 1] that multiplies the speeds of the held dimensions: ``ds_i/dt`` becomes
``k ds_i/dt`` (:meth:`CanonicalClock.set_hold`). Either the followers alone are held (an observed
leader goes on: its frame still carries them) or the whole clock. ``k = 0`` stops them where they
are, and a later ``k = 1`` goes on from there: the phases never jump.
"""
from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.profiles import ProgressProfile

__all__ = ["CanonicalClock", "DISCRETE", "PERIODIC", "DEFAULT_ALPHA"]

DISCRETE = "discrete"
PERIODIC = "periodic"
DEFAULT_ALPHA = math.log(100.0)


class CanonicalClock:
    """
    Several phase dimensions driven by one elapsed time.

    Parameters
    ----------
    kinds : sequence of {"discrete", "periodic"}
        One entry per dimension; dimension 0 is the leader's.
    rates : sequence of float
        Progress per second ``1 / tau`` of each dimension (1/duration or frequency in Hz).
    alpha : float
        Decay constant of the discrete dimensions (Eq. 3).

    Attributes
    ----------
    progress : list of float
        Progress of every dimension at :attr:`time` (the clock's own list).
    rate_factors : list of float
        The target rate factor ``c_i`` of every dimension.
    speed_factors : list of float
        Each dimension's speed ``ds_i/dt`` over its demonstrated rate ``r_i`` at :attr:`time`:
        the factor a primitive's velocity is multiplied by (0 while paused).

    """

    def __init__(self, kinds: Sequence[str], rates: ArrayLike, alpha: float = DEFAULT_ALPHA) -> None:
        kinds = list(kinds)
        rates = np.asarray(rates, dtype=float)
        if rates.shape != (len(kinds),):
            raise CCDMPError(f"canonical clock: {len(kinds)} kinds but rates of shape {rates.shape}")
        for k in kinds:
            if k not in (DISCRETE, PERIODIC):
                raise CCDMPError(f"canonical clock: unknown dimension kind {k!r}")
        if not np.all(np.isfinite(rates)) or np.any(rates <= 0):
            raise CCDMPError(f"canonical clock: rates must be finite and positive, got {rates.tolist()}")
        n = len(kinds)
        self.kinds = kinds
        self.alpha = float(alpha)
        # plain lists of floats: the step reads and writes Python floats, no numpy scalars
        self.rates = [float(r) for r in rates]
        self.rate_factors = [1.0] * n
        self.speed_factors = [1.0] * n
        self._driven = False  # drive() set the speed factors to the partner's: advance() puts them back
        self.warps = [None] * n
        self.progress = [0.0] * n
        self._n = n
        self._speeds = list(self.rates)
        self._anchor_progress = [0.0] * n
        self._anchor_time = 0.0
        self._start_time = 0.0
        # ramps: factor goes linearly from _from[i] at _t0[i] to rate_factors[i] at _t1[i]
        self._from = [1.0] * n
        self._t0 = [0.0] * n
        self._t1 = [-math.inf] * n
        self._integrating = False  # a ramp runs or a warp is set: Simpson steps
        self._drive_ratios = [r / self.rates[0] for r in self.rates]
        self.time = 0.0
        self.paused = False
        #: The hold factor of phase stopping (1: not held) and the first dimension it holds.
        self.hold_factor = 1.0
        self.hold_from = 1
        self._held = [1.0] * n  # each dimension's total multiplier from the hold

    # --- state -------------------------------------------------------------------------------
    def reset(self, t0: float) -> None:
        """Start every dimension at progress 0 at time ``t0`` (s); ramps in progress end."""
        self._anchor_time = self._start_time = self.time = float(t0)
        for i in range(self._n):
            self._anchor_progress[i] = 0.0
            self.progress[i] = 0.0
            self._t1[i] = -math.inf
            self._held[i] = 1.0
        self.hold_factor = 1.0
        self.paused = False
        self._refresh_constants()

    def _factor(self, i, t):
        if t >= self._t1[i]:
            return self.rate_factors[i]
        t0 = self._t0[i]
        return self._from[i] + (self.rate_factors[i] - self._from[i]) * (t - t0) / (self._t1[i] - t0)

    def _refresh_constants(self):
        """Speeds of the closed-form path, and whether the integrating path is needed."""
        c0 = self.rate_factors[0]
        held = self._held
        self._speeds[0] = self.rates[0] * c0 * held[0]
        for i in range(1, self._n):
            self._speeds[i] = self.rates[i] * self.rate_factors[i] * c0 * held[i]
        ramping = any(t1 > self.time for t1 in self._t1)
        self._integrating = ramping or any(w is not None for w in self.warps)
        # drive()'s constant ds_i / ds_0 while nothing ramps or warps
        self._drive_ratios = [self.rates[i] / self.rates[0] * self.rate_factors[i] for i in range(self._n)]
        if not self.paused:
            self._set_speed_factors(self.time)

    def _set_speed_factors(self, t):
        c0 = self._factor(0, t)
        sf = self.speed_factors
        held = self._held
        sf[0] = c0 * held[0]
        s0 = self.progress[0]
        for i in range(1, self._n):
            w = self.warps[i]
            sf[i] = self._factor(i, t) * c0 * (1.0 if w is None else w(s0)) * held[i]

    def advance(self, t: float) -> list[float]:
        """
        Move the clock to time ``t`` (s) and return the progress of every dimension.

        Times before the last one are refused: the clock never runs backwards. The returned
        list is the clock's own and changes with the next call.
        """
        self._check_time(t)
        if self._driven:
            self._driven = False
            if not self.paused:
                self._set_speed_factors(t)
        if self.paused:
            self.time = t
        elif not self._integrating:
            dt = t - self._anchor_time
            p, a, v = self.progress, self._anchor_progress, self._speeds
            for i in range(self._n):
                p[i] = a[i] + v[i] * dt
            self.time = t
        else:
            self._integrate(t)
        return self.progress

    def _check_time(self, t: float) -> None:
        """Refuse a time before the last one: the clock never runs backwards (also refuses NaN)."""
        if not t >= self.time:
            raise CCDMPError(f"canonical clock: time {t!r} is before the last one ({self.time!r}) or not a number")

    def _integrate(self, t):
        """Simpson steps from :attr:`time` to ``t``, split where ramps end."""
        tp = self.time
        for b in sorted(e for e in self._t1 if tp < e < t) + [t]:
            if b > tp:
                self._simpson(tp, b)
            tp = b
        self.time = t
        self._set_speed_factors(t)
        if not any(t1 > t for t1 in self._t1) and all(w is None for w in self.warps):
            # the last ramp ended: back to the closed form from here
            self._anchor_time = t
            self._anchor_progress[:] = self.progress
            self._refresh_constants()

    def _simpson(self, a, b):
        h = b - a
        m = 0.5 * (a + b)
        r0 = self.rates[0]
        va, vm, vb = r0 * self._factor(0, a), r0 * self._factor(0, m), r0 * self._factor(0, b)
        p = self.progress
        held = self._held
        sa = p[0]
        sm = sa + held[0] * 0.25 * h * (va + vm)       # exact: the speed is linear over [a, b]
        sb = sa + held[0] * h / 6.0 * (va + 4.0 * vm + vb)
        for i in range(1, self._n):
            k = self.rates[i] / r0
            w = self.warps[i]
            ga = k * self._factor(i, a) * va
            gm = k * self._factor(i, m) * vm
            gb = k * self._factor(i, b) * vb
            if w is not None:
                ga *= w(sa)
                gm *= w(sm)
                gb *= w(sb)
            p[i] += held[i] * h / 6.0 * (ga + 4.0 * gm + gb)
        p[0] = sb

    def drive(self, t: float, leader_progress: float, leader_speed: float) -> list[float]:
        """
        Move the clock to time ``t`` (s) with the leader's progress given: a partner's, estimated.

        The leader's dimension is set to ``leader_progress`` (never backwards: a smaller value
        holds it) and its speed factor to ``leader_speed`` (its rate over the demonstrated one);
        every other dimension is driven through it as always (the module docstring), its increment
        ``ds_i = c_i(t) w_i(s_0) r_i / r_0 ds_0`` evaluated at the step's midpoint. The leader's
        own rate factor does not apply: the partner sets the pace. While paused nothing moves.
        Returns the clock's progress list, as :meth:`advance` does.
        """
        self._check_time(t)
        p = self.progress
        if self.paused:
            self.time = t
            return p
        ds0 = leader_progress - p[0]
        if not ds0 > 0.0:
            ds0 = 0.0  # also refuses NaN: the leader's progress holds
        tm = 0.5 * (self.time + t)
        sm = p[0] + 0.5 * ds0
        r0 = self.rates[0]
        sf = self.speed_factors
        sf[0] = leader_speed
        held = self._held
        if not self._integrating:
            ratios, factors = self._drive_ratios, self.rate_factors
            for i in range(1, self._n):
                p[i] += ratios[i] * ds0 * held[i]
                sf[i] = factors[i] * leader_speed * held[i]
        else:
            for i in range(1, self._n):
                w = self.warps[i]
                k = self.rates[i] / r0 * self._factor(i, tm) * held[i]
                p[i] += k * (1.0 if w is None else w(sm)) * ds0
                sf[i] = self._factor(i, t) * leader_speed * (1.0 if w is None else w(p[0] + ds0)) * held[i]
        p[0] += ds0
        self.time = t
        # a later advance() continues from here on time, at the demonstrated speeds
        self._driven = True
        self._anchor_time = t
        self._anchor_progress[:] = p
        return p

    def _reanchor(self, t):
        self.advance(t)
        self._anchor_time = self.time
        self._anchor_progress[:] = self.progress

    # --- changes -------------------------------------------------------------------------------
    def set_rate_factor(self, index: int, factor: float, t: float, ramp_s: float = 0.0) -> None:
        """
        Set dimension ``index``'s rate factor to ``factor`` from time ``t`` on.

        With ``ramp_s > 0`` (s) the factor moves linearly from its current value to ``factor``
        over that time; the speeds stay continuous. Dimension 0's factor scales every dimension
        (the followers are driven through the leader's progress).
        """
        if not math.isfinite(factor) or factor <= 0:
            raise CCDMPError(f"canonical clock: rate factor must be finite and positive, got {factor!r}")
        if not (math.isfinite(ramp_s) and ramp_s >= 0):
            raise CCDMPError(f"canonical clock: ramp time must be finite and >= 0, got {ramp_s!r}")
        self._reanchor(t)
        if ramp_s > 0:
            self._from[index] = self._factor(index, self.time)
            self._t0[index] = self.time
            self._t1[index] = self.time + float(ramp_s)
        else:
            self._t1[index] = -math.inf
        self.rate_factors[index] = float(factor)
        self._refresh_constants()

    def set_warp(self, index: int, warp: ProgressProfile | None) -> None:
        """
        Drive follower dimension ``index`` (>= 1) with a tempo profile over the leader's progress.

        The profile is a :class:`ccdmp_ros.core.profiles.ProgressProfile`, or ``None`` for none.
        """
        if index < 1:
            raise CCDMPError("canonical clock: the leader's dimension takes no tempo profile")
        self._reanchor(self.time)
        self.warps[index] = warp
        self._refresh_constants()

    def set_hold(self, factor: float, t: float, whole_clock: bool = False) -> None:
        """
        Hold the followers (or, with ``whole_clock``, every dimension) by ``factor`` from time ``t`` on.

        Phase stopping: the held dimensions' speeds are multiplied by ``factor`` in [0, 1] (0: they stop
        where they are; 1: not held). A driven leader (:meth:`drive`, a partner's progress) is never held:
        the partner sets its pace. The phases stay continuous.
        """
        factor = float(factor)
        if not 0.0 <= factor <= 1.0:  # also refuses NaN
            raise CCDMPError(f"canonical clock: hold factor must be in [0, 1], got {factor!r}")
        first = 0 if whole_clock else 1
        if factor == self.hold_factor and first == self.hold_from:
            return
        if self._driven:
            self._check_time(t)  # drive() moved the clock to its time: its increments take the factor from here
        else:
            self._reanchor(t)
        self.hold_factor, self.hold_from = factor, first
        for i in range(self._n):
            self._held[i] = factor if i >= first else 1.0
        self._refresh_constants()

    def pause(self, t: float) -> None:
        """Freeze every phase at its value at time ``t``; the speeds are 0 while paused."""
        self._reanchor(t)
        self.paused = True
        for i in range(self._n):
            self.speed_factors[i] = 0.0

    def resume(self, t: float) -> None:
        """Let the phases run again from time ``t``, continuing where they were frozen."""
        if not self.paused:
            return
        if not math.isfinite(t):
            raise CCDMPError(f"canonical clock: time must be finite, got {t!r}")
        self.time = max(self.time, float(t))
        self._anchor_time = self.time
        self.paused = False
        self._refresh_constants()

    # --- reading -------------------------------------------------------------------------------
    def phase(self, index: int) -> float:
        """Phase of dimension ``index``: ``u`` (discrete) or ``phi`` in [0, 2 pi) (periodic)."""
        s = self.progress[index]
        if self.kinds[index] == DISCRETE:
            return math.exp(-self.alpha * s)
        return (2.0 * math.pi * s) % (2.0 * math.pi)

    @property
    def elapsed(self) -> float:
        """Seconds since :meth:`reset`."""
        return self.time - self._start_time

    def progress_grid(self, elapsed: ArrayLike) -> NDArray[np.float64]:
        """
        Offline: the progress (n_dims, n) at elapsed times ``elapsed`` (n,) from a reset.

        The clock must be as :meth:`reset` left it (no ramp, not paused); the same arithmetic as
        :meth:`advance` on the same times (Simpson steps where a tempo profile is set), so an
        offline rollout equals stepping online on its grid.
        """
        if self.elapsed != 0.0 or self.paused or any(t1 > self.time for t1 in self._t1):
            raise CCDMPError("canonical clock: progress_grid needs a freshly reset clock")
        el = np.asarray(elapsed, dtype=float)
        out = np.empty((self._n, el.size))
        v0 = self._speeds[0]
        out[0] = v0 * el
        h = np.diff(el)
        for i in range(1, self._n):
            w = self.warps[i]
            if w is None:
                out[i] = self._speeds[i] * el
                continue
            s0 = out[0]
            sm = s0[:-1] + 0.5 * h * v0
            g = self._speeds[i]
            inc = h / 6.0 * g * (w.at(s0[:-1]) + 4.0 * w.at(sm) + w.at(s0[1:]))
            out[i, 0] = 0.0
            np.cumsum(inc, out=out[i, 1:])
        return out
