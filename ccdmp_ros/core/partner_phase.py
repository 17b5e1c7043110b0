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
The phase and frequency of an observed periodic leader (a partner's stirring or wiping), online.

The canonical clock's leader dimension (Sec. III-C) runs on time at the demonstrated pace; a person
never repeats a motion at the same pace. :class:`PeriodicPhaseEstimator` estimates where in its
cycle the partner is, and how fast it goes, from its poses, so that the clock can be driven by the
partner: the followers then keep pace through the temporal factor ratio.

Method: phase estimation against the learned leader pattern, tracked by a phase-locked loop.
Why not adaptive frequency oscillators: an oscillator locks to a signal's frequency but its phase
has no relation to the demonstration's (it must still be aligned with the learned pattern), it
needs several cycles to converge from a far frequency, and it follows one coordinate; the learned
leader primitive already says what every phase of the partner's motion looks like.

* The pattern: one cycle of the leader primitive's positions ``P(phi)`` (its third cycle from the
  demonstrated start, where it is on its limit cycle), sampled at :data:`TABLE_SIZE` phases,
  centred on its mean: ``C(phi) = P(phi) - mean(P)``, and ``C'(phi) = dC/dphi`` (m per cycle).
* The partner's offset: the mean ``m`` of its positions over the last estimated period (a
  sliding window): ``d = x - m`` is where it is in its cycle, wherever it stirs.
* The measured phase: one Gauss-Newton step of ``min |d - C(phi)|^2`` from the predicted phase,
  ``phi_m = phi_p + (d - C(phi_p)) . C'(phi_p) / (|C'(phi_p)|^2 + eps)`` (bounded to a quarter
  cycle): local, so a pattern that crosses itself (a figure eight) stays on its branch.
* The loop (second order, continuous gains, so the same on any update rate)::

      e = phi_m - phi_p,   phi <- phi_p + K_p e dt,   f <- f + K_i e dt,
      K_p = 2 zeta w_n,    K_i = w_n^2,   w_n = 2 pi b f_demo

  with ``b`` the bandwidth in cycles (:data:`BANDWIDTH`): a phase error of 0.3 cycle settles in
  about two cycles, a 20 % change of tempo in about three; ``f`` is kept within
  ``[FREQUENCY_RANGE] * f_demo``.
* Holding: the estimate never runs more than :data:`MAX_LEAD` cycles ahead of the measured phase
  (filtered). A partner that stops (or reverses) is soon behind the prediction: the phase and the
  frequency hold, the offset window stops taking samples, and the partner is looked for on the
  whole pattern (position and velocity) until it moves forward along it again
  (:data:`RESTART_RATE`); tracking goes on from where it is found. The clock therefore holds too
  and the goal does not jump when the partner starts again.
* The clock's progress (:attr:`progress`) is monotone: it follows the estimated phase, unwrapped to
  the cycle nearest the run's own, at the partner's rate plus a bounded catch-up
  (:data:`MAX_CATCH_UP` of the rate): it never runs backwards and never jumps.
* Before one period of poses has come there is no offset and no phase: the progress runs on time
  at the demonstrated pace (:attr:`mode` ``"time"``); then the phase is acquired by a search over
  the whole pattern (position and velocity) and tracked (``"partner"``). A partner whose motion
  stops matching the pattern (a residual over :data:`LOST_RESIDUAL` of the pattern's size for a
  cycle) is re-acquired the same way.

All of it is on Python floats in fixed state; an update costs a few microseconds.
"""

from __future__ import annotations

from collections import deque
import math

import numpy as np
from numpy.typing import ArrayLike

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["PeriodicPhaseEstimator", "TABLE_SIZE", "BANDWIDTH", "DAMPING", "FREQUENCY_RANGE", "MAX_LEAD",
           "MAX_CATCH_UP", "LOST_RESIDUAL", "ERROR_FILTER", "DROPOUT_S", "MAX_STEP_S"]

#: Phases of the pattern table.
TABLE_SIZE = 256
#: Loop bandwidth in cycles of the demonstrated frequency.
BANDWIDTH = 0.35
#: Loop damping ratio.
DAMPING = 0.9
#: The estimated frequency stays within this range of the demonstrated one.
FREQUENCY_RANGE = (0.4, 2.5)
#: Cycles the estimate may run ahead of the measured phase before it holds.
MAX_LEAD = 0.08
#: Catch-up of the clock's progress towards the partner's phase, as a fraction of the rate.
MAX_CATCH_UP = 0.5
#: A match residual over this fraction of the pattern's size, for a cycle, is a lost partner.
LOST_RESIDUAL = 0.6
#: Time constant of the filtered phase error that decides holding, in cycles.
ERROR_FILTER = 0.1
#: While holding, the partner goes on once it moves forward along the pattern at this fraction of
#: the demonstrated rate (its velocity over a baseline of RESTART_BASELINE cycles, filtered).
RESTART_RATE = 0.3
RESTART_BASELINE = 0.15
#: Longest time one update integrates (s): after a longer gap the estimate moves on as if this
#: long had passed (no jump after a stall; :meth:`PeriodicPhaseEstimator.skip_to` after a pause).
MAX_STEP_S = 0.1
#: The same pose repeated is a gap in the tracking (predicted through) for up to this long (s);
#: after it, a partner that stands still.
DROPOUT_S = 0.25


class PeriodicPhaseEstimator:
    """
    Phase and frequency of an observed periodic leader (see the module docstring).

    Parameters
    ----------
    leader_primitive : ccdmp_ros.core.pose_dmp.PosePrimitive
        The leader's learned periodic primitive (its pattern is rolled out once, here).
    bandwidth : float
        Loop bandwidth in cycles (:data:`BANDWIDTH`).

    Attributes
    ----------
    progress : float
        The clock's leader progress (cycles since the reset): monotone, continuous.
    speed : float
        Its rate over the demonstrated frequency (1: the demonstrated pace, 0: holding).
    phase : float
        The partner's estimated phase in its cycle, [0, 1).
    frequency : float
        The partner's estimated frequency (Hz).
    mode : str
        ``"time"`` (no phase yet: progress on time) or ``"partner"``.

    """

    def __init__(self, leader_primitive, bandwidth: float = BANDWIDTH) -> None:
        if leader_primitive is None or leader_primitive.kind != "periodic":
            raise CCDMPError("the partner's phase needs the leader's periodic primitive")
        self.f_demo = 1.0 / leader_primitive.duration
        n = TABLE_SIZE
        s = 2.0 + np.arange(n) / n  # the third cycle: on the limit cycle
        poses, _ = leader_primitive.rollout_progress(np.r_[np.linspace(0.0, 2.0, 2 * n, endpoint=False), s])
        p = poses[2 * n:, :3]
        c = p - p.mean(axis=0)
        dc = (np.roll(c, -1, axis=0) - np.roll(c, 1, axis=0)) * (n / 2.0)  # m per cycle
        self._c = c.tolist()
        self._dc = dc.tolist()
        self.size = float(np.sqrt(np.mean(np.sum(c * c, axis=1))))
        if not self.size > 1e-4:
            raise CCDMPError("the leader's periodic pattern is too small to estimate its phase (under 0.1 mm)")
        self._eps = 1e-3 * float(np.mean(np.sum(dc * dc, axis=1)))
        w_n = 2.0 * math.pi * float(bandwidth) * self.f_demo
        self._kp = 2.0 * DAMPING * w_n
        self._ki = w_n * w_n
        self.reset(0.0, None)

    # --- state ---------------------------------------------------------------------------------
    def reset(self, t0: float, pose: ArrayLike | None) -> None:
        """Start a run at ``t0``: progress 0, no phase yet (the next period of poses finds it)."""
        self.progress = 0.0
        self.speed = 1.0
        self.phase = 0.0
        self.frequency = self.f_demo
        self.mode = "time"
        self.holding = False
        self._t = float(t0)
        self._t_first = float(t0)
        self._phi = 0.0  # unwrapped estimated phase (cycles), meaningful in "partner" mode
        self._target_offset = 0.0  # progress = phi - offset once tracking
        self._window = deque()  # (t, x, y, z) of the last period
        self._sum = [0.0, 0.0, 0.0]
        self._last = None
        self._last_new_t = float(t0)
        self._lost_since = None
        self._e_filtered = 0.0
        self._forward_rate = 0.0
        self._recent = deque(maxlen=256)  # the last poses, for the velocity while holding
        if pose is not None:
            self._add(float(t0), pose)

    def skip_to(self, t: float) -> None:
        """Continue from time ``t`` without integrating the time since the last update (a pause)."""
        self._t = max(self._t, float(t))
        self._last_new_t = self._t

    def _add(self, t: float, pose) -> None:
        x, y, z = float(pose[0]), float(pose[1]), float(pose[2])
        w, sm = self._window, self._sum
        w.append((t, x, y, z))
        self._recent.append((t, x, y, z))
        sm[0] += x
        sm[1] += y
        sm[2] += z
        horizon = t - 1.0 / self.frequency
        while len(w) > 2 and w[0][0] < horizon:
            _, ox, oy, oz = w.popleft()
            sm[0] -= ox
            sm[1] -= oy
            sm[2] -= oz
        self._last = (x, y, z)

    # --- the pattern -------------------------------------------------------------------------------
    def _pattern(self, phi: float) -> tuple:
        """Centred pattern and its derivative at phase ``phi`` (cycles), linearly interpolated."""
        n = TABLE_SIZE
        u = (phi % 1.0) * n
        i = int(u)
        a = u - i
        i %= n
        j = (i + 1) % n
        c0, c1, d0, d1 = self._c[i], self._c[j], self._dc[i], self._dc[j]
        b = 1.0 - a
        return ((b * c0[0] + a * c1[0], b * c0[1] + a * c1[1], b * c0[2] + a * c1[2]),
                (b * d0[0] + a * d1[0], b * d0[1] + a * d1[1], b * d0[2] + a * d1[2]))

    def _acquire(self, d, v) -> float:
        """Search the whole pattern for the phase of centred position ``d`` and velocity ``v`` (m/s)."""
        c = np.asarray(self._c)
        dc = np.asarray(self._dc) * self.frequency
        cost = np.sum((c - d) ** 2, axis=1) + 0.05 * np.sum((dc - v) ** 2, axis=1) / (self.frequency ** 2)
        return float(np.argmin(cost)) / TABLE_SIZE

    # --- the update --------------------------------------------------------------------------------
    def update(self, t: float, pose: ArrayLike) -> float:
        """Take the partner's pose at time ``t`` (s); return the clock's leader progress (see the class)."""
        t = float(t)
        dt = min(t - self._t, MAX_STEP_S)
        if not dt > 0.0:
            return self.progress
        new = self._last is None or (pose[0], pose[1], pose[2]) != self._last
        if new:
            self._last_new_t = t
        elif t - self._last_new_t > DROPOUT_S:
            new = True  # not a gap: the partner stands still
        if self.mode == "time":
            self._run_on_time(t, dt, pose, new)
        elif new:
            self._track(t, dt, pose)
        else:
            self._predict(dt)
        self._t = t
        self._advance_progress(dt)
        return self.progress

    def _centred(self):
        n = len(self._window)
        x, y, z = self._last
        return (x - self._sum[0] / n, y - self._sum[1] / n, z - self._sum[2] / n)

    def _run_on_time(self, t: float, dt: float, pose, new: bool) -> None:
        """No phase yet: the progress runs on time; after a period of poses, acquire the phase."""
        if new:
            self._add(t, pose)
        if t - self._t_first < 1.0 / self.f_demo or len(self._window) < 8:
            return
        w = self._window
        k = max(3, len(w) // 16)  # a sixteenth of a cycle: a velocity that noise does not swamp
        phi = self._acquire(self._centred(), _velocity(w, k))
        # unwrap to the cycle nearest the clock's own progress: the shortest catch-up
        phi += round(self.progress - phi)
        self._phi = phi
        self.mode = "partner"
        self._lost_since = None

    def _predict(self, dt: float) -> None:
        if not self.holding:
            self._phi += self.frequency * dt

    def _track(self, t: float, dt: float, pose) -> None:
        """One loop update with a new pose (see the module docstring)."""
        if self.holding:
            self._last = (float(pose[0]), float(pose[1]), float(pose[2]))
            self._recent.append((t, *self._last))
            self._watch_restart(dt)
            return
        phi_p = self._phi + self.frequency * dt
        self._add(t, pose)
        dx, dy, dz = self._centred()
        (cx, cy, cz), (gx, gy, gz) = self._pattern(phi_p)
        rx, ry, rz = dx - cx, dy - cy, dz - cz
        step = (rx * gx + ry * gy + rz * gz) / (gx * gx + gy * gy + gz * gz + self._eps)
        e = max(-0.25, min(0.25, step))
        a = min(1.0, dt * self.frequency / ERROR_FILTER)
        self._e_filtered += a * (e - self._e_filtered)
        if self._e_filtered < -MAX_LEAD:
            # the partner is behind the prediction: it stopped or turned back; hold until it goes on
            self.holding = True
            self._phi = phi_p
            self._forward_rate = 0.0
            return
        self._watch_residual(t, math.sqrt(rx * rx + ry * ry + rz * rz))
        self._phi = phi_p + self._kp * e * dt
        f = self.frequency + self._ki * e * dt
        lo, hi = FREQUENCY_RANGE
        self.frequency = min(max(f, lo * self.f_demo), hi * self.f_demo)

    def _watch_restart(self, dt: float) -> None:
        """While holding: find the partner on the whole pattern; move on once it goes forward along it."""
        w = self._recent
        k = max(3, int(RESTART_BASELINE * self.f_demo ** -1 / max(dt, 1e-6)))
        if len(w) <= k:
            return
        v = _velocity(w, k)
        phi_a = self._acquire(self._centred(), v)
        _, (gx, gy, gz) = self._pattern(phi_a)
        rate = (v[0] * gx + v[1] * gy + v[2] * gz) / (gx * gx + gy * gy + gz * gz + self._eps)  # cycles/s
        a = min(1.0, dt * self.f_demo / ERROR_FILTER)
        self._forward_rate += a * (rate - self._forward_rate)
        if self._forward_rate > RESTART_RATE * self.f_demo:
            self.holding = False
            self._phi = phi_a + round(self._phi - phi_a)  # found again: the cycle nearest the held one
            self._e_filtered = 0.0
            for item in list(w)[-k:]:
                self._add(item[0], item[1:])

    def _watch_residual(self, t: float, residual: float) -> None:
        if residual <= LOST_RESIDUAL * self.size:
            self._lost_since = None
        elif self._lost_since is None:
            self._lost_since = t
        elif t - self._lost_since > 1.0 / self.frequency:
            self.mode = "time"  # lost: acquire again from the window
            self.holding = False
            self._t_first = t - 1.0 / self.f_demo

    def _advance_progress(self, dt: float) -> None:
        """Move the clock's progress towards the estimated phase: monotone, bounded."""
        if self.mode == "time":
            rate = self.f_demo
        elif self.holding:
            rate = 0.0
        else:
            gap = self._phi - self.progress
            rate = self.frequency * (1.0 + max(-MAX_CATCH_UP, min(MAX_CATCH_UP, gap)))
        self.progress += rate * dt
        self.speed = rate / self.f_demo
        self.phase = self._phi % 1.0


def _velocity(samples, k: int) -> tuple[float, float, float]:
    """Return the velocity (m/s) over the last ``k`` intervals of ``(t, x, y, z)`` samples."""
    t1, x1, y1, z1 = samples[-1]
    t0, x0, y0, z0 = samples[-1 - k]
    h = t1 - t0
    return (x1 - x0) / h, (y1 - y0) / h, (z1 - z0) / h
