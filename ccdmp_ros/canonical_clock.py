"""The multi-dimensional canonical clock (Eq. 3 and its periodic counterpart).

Every primitive of a CCDMP owns one dimension of a single clock, so that leader and follower
stay synchronised (Sec. III-C: "one solution is to have a multi-dimensional canonical system").
Each dimension integrates its *progress* ``s`` (demonstration durations for a discrete dimension,
cycles for a periodic one) from elapsed time::

    ds/dt = rate = 1 / tau          (tau: the dimension's temporal factor, in seconds)

and its phase follows in closed form:

* discrete (Eq. 3, ``tau du/dt = -alpha u``): ``u = exp(-alpha s)``, 1 at the start, 0.01 at the
  demonstration's end for the default ``alpha = ln 100``;
* periodic: ``phi = 2 pi s (mod 2 pi)``.

Because the clock is a function of elapsed time and not a step counter, a caller that steps at an
uneven rate, pauses or runs on simulated time sees the same phases at the same times. Changing a
rate (the temporal factor ratio of Fig. 6) re-anchors the dimension so its phase stays continuous.
"""
import math

import numpy as np

from ccdmp_ros.errors import CCDMPError

DISCRETE = "discrete"
PERIODIC = "periodic"
DEFAULT_ALPHA = math.log(100.0)


class CanonicalClock:
    """Several phase dimensions driven by one elapsed time.

    Parameters
    ----------
    kinds : sequence of {"discrete", "periodic"}
        One entry per dimension.
    rates : sequence of float
        Progress per second ``1 / tau`` of each dimension (1/duration or frequency in Hz).
    alpha : float
        Decay constant of the discrete dimensions (Eq. 3).
    """

    def __init__(self, kinds, rates, alpha=DEFAULT_ALPHA):
        kinds = list(kinds)
        rates = np.asarray(rates, dtype=float)
        if rates.shape != (len(kinds),):
            raise CCDMPError(f"canonical clock: {len(kinds)} kinds but rates of shape {rates.shape}")
        for k in kinds:
            if k not in (DISCRETE, PERIODIC):
                raise CCDMPError(f"canonical clock: unknown dimension kind {k!r}")
        if not np.all(np.isfinite(rates)) or np.any(rates <= 0):
            raise CCDMPError(f"canonical clock: rates must be finite and positive, got {rates.tolist()}")
        self.kinds = kinds
        self.alpha = float(alpha)
        # plain lists of floats: indexing them is several times cheaper than numpy scalars
        self.rates = [float(r) for r in rates]
        self.rate_factors = [1.0] * len(kinds)
        self._speeds = list(self.rates)
        self.progress = [0.0] * len(kinds)
        self._anchor_progress = [0.0] * len(kinds)
        self._n = len(kinds)
        self._anchor_time = 0.0
        self._start_time = 0.0
        self.time = 0.0
        self.paused = False

    def reset(self, t0):
        """Start every dimension at progress 0 at time ``t0`` (s)."""
        self._anchor_time = self._start_time = self.time = float(t0)
        for i in range(self._n):
            self._anchor_progress[i] = 0.0
            self.progress[i] = 0.0
        self.paused = False

    def advance(self, t):
        """Move the clock to time ``t`` (s) and return the progress of every dimension.

        Times before the last one are refused: the clock never runs backwards. The returned
        list is the clock's own and changes with the next call.
        """
        if not t >= self.time:  # also refuses NaN
            raise CCDMPError(f"canonical clock: time {t!r} is before the last one ({self.time!r}) or not a number")
        self.time = t
        if not self.paused:
            dt = t - self._anchor_time
            p, a, v = self.progress, self._anchor_progress, self._speeds
            for i in range(self._n):
                p[i] = a[i] + v[i] * dt
        return self.progress

    def _reanchor(self, t):
        self.advance(t)
        self._anchor_time = self.time
        self._anchor_progress[:] = self.progress

    def set_rate_factor(self, index, factor, t):
        """Multiply dimension ``index``'s base rate by ``factor`` from time ``t`` on."""
        if not math.isfinite(factor) or factor <= 0:
            raise CCDMPError(f"canonical clock: rate factor must be finite and positive, got {factor!r}")
        self._reanchor(t)
        self.rate_factors[index] = float(factor)
        self._speeds[index] = self.rates[index] * self.rate_factors[index]

    def pause(self, t):
        """Freeze every phase at its value at time ``t``."""
        self._reanchor(t)
        self.paused = True

    def resume(self, t):
        """Let the phases run again from time ``t``, continuing where they were frozen."""
        if not self.paused:
            return
        if not math.isfinite(t):
            raise CCDMPError(f"canonical clock: time must be finite, got {t!r}")
        self.time = max(self.time, float(t))
        self._anchor_time = self.time
        self.paused = False

    def phase(self, index):
        """Phase of dimension ``index``: ``u`` (discrete) or ``phi`` in [0, 2 pi) (periodic)."""
        s = self.progress[index]
        if self.kinds[index] == DISCRETE:
            return math.exp(-self.alpha * s)
        return (2.0 * math.pi * s) % (2.0 * math.pi)

    @property
    def elapsed(self):
        """Seconds since :meth:`reset`."""
        return self.time - self._start_time
