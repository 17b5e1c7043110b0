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
Online progress of an observed discrete leader along its demonstrated motion (issue 9, item 2).

With an observed leader (a person's hand) the leader's dimension of the canonical clock
(:mod:`ccdmp_ros.core.canonical_clock`) should be driven by the partner, not by time: a person who
hands over twice as slowly should get a follower that arrives twice as late. This estimator turns
the partner's poses into the leader's progress ``s`` (demonstration durations: 0 at the start, 1 at
the demonstration's end), non-decreasing, with a stated fallback to time.

Method
------
The partner does the demonstrated kind of motion, but from elsewhere, to elsewhere, turned, at its
own pace ``c`` and on its own scale ``k``. Both are unknown and constant over a motion::

    x(t) = k X(s(t)),        s(t) = c (t - t_on),        X(s) = e_demo(s) / e_demo(1)

where ``e`` is the *excursion* from the motion's start, position and rotation together::

    e = sqrt(|p - p_0|^2 + (rho theta(q_0, q))^2)

(``rho``, :data:`DEFAULTS` ``rotation_length``, m per rad). The excursion is invariant to where the
partner starts and to how its whole motion is turned (``theta`` is the angle of ``q_0^-1 q``), it
holds when the partner pauses, and unlike the arc length it does not accumulate tracking noise (the
arc length of a 5 mm noisy 100 Hz track grows by ~0.8 m/s at rest). ``X`` and its derivative
``G = dX/ds`` are tabulated once from the leader primitive's rollout
(:meth:`~ccdmp_ros.core.pose_dmp.PosePrimitive.rollout_progress`).

Two pieces of evidence about ``s``, each blind where the other sees:

* **distance** (before the speed peak): ``s_A = X^-1(x / k_0)`` with the prior scale ``k_0 = 1``
  (the demonstrated excursion). Accurate for ``k = 1``, but ``k`` cannot be known before the
  partner decelerates, so ``s_A`` is capped at the demonstration's speed peak ``s_pk`` (argmax
  of ``G``): a partner reaching further must not run the clock to its end half-way.
* **speed profile** (after the peak): with ``v = dx/dt = k c G(s)``, the ratio to the partner's
  peak speed ``v_pk = k c G(s_pk)`` is free of both scale and pace::

      v / v_pk = G(s) / G(s_pk) = R(s),      s_B = R^-1(v / v_pk)   on the decreasing branch.

  It is used once the speed has fallen below ``gate`` times its peak (and ``s_A >= gate_progress``),
  and it advances only on updates that add new excursion (``x > x_max``), by at most::

      ds_B <= max((x - x_max) / (k_lo G(s_B)),  pace_margin c_hat dt)

  with ``c_hat = (s_pk - s_on) / (t_pk - t_on)`` the pace measured from the onset to the speed peak
  (scale-free). A partner that stops abruptly half-way (``v -> 0``, ``R^-1 -> 1``) or moves back
  adds no excursion, so it cannot push ``s_B`` on: a real arrival decelerates while still gaining
  excursion, a pause does not. After a pause or a reversal the speed profile waits until the
  speed has come back to its (new) peak. The filtered speed lags by ``filter_s + speed_filter_s``:
  ``s_B`` is read that much later (``+ lag c_hat``).

The target is ``s* = max(s_A, s_B)``. **Arrival**: once the partner is at rest (its speed below
``rest_fraction`` of its peak, or no new pose for ``silence_s`` and 2.5 sample intervals) with ``s_B >= arrive``,
the target is 1 (the end of the demonstrated motion, where the demonstrated speed is 0); at rest
with ``s_B`` below that it is a **pause**: the target holds. After reaching 1 the progress runs
on at the demonstrated pace (``speed`` 1), as the time clock does past the demonstration's end,
so the follower settles on its goal.

The progress follows the target from below only, by at most ``max_speed`` demonstrated paces
and ``max_step`` per update::

    s <- s + min(max(s* - s, 0), max_speed r dt, max_step)        (r = 1 / duration)

so it is monotone, never jumps, and after a dropout it catches up over a few updates.

The partner's position and rotation angle are first low-passed (``filter_s``), the excursion's
rate ``v`` by ``speed_filter_s``; the distance evidence is read at the filtered excursion
extrapolated over the filters' lag (``x + (filter_s + speed_filter_s) v``). The start
``p_0, q_0`` is the partner's filtered pose at rest before its motion (anchored with ``anchor_s``,
held once the excursion exceeds a third of ``onset``): the motion starts (the *onset*) when the
excursion exceeds ``onset`` (m), above the tracking noise; until then the progress is 0.

Fallback to time
----------------
``mode`` becomes ``"time"`` (for the rest of the run; the progress then runs on at the
demonstrated pace from where it is, speed ramped over ``ramp_s``, never a jump) when the
partner is not doing the demonstrated motion:

* it has not started moving ``start_timeout`` demonstration durations after :meth:`reset`;
* its excursion exceeds ``k_hi`` times the demonstrated one (moving elsewhere, or on and on);
* it moves back (excursion below its maximum by more than ``reverse_fraction`` of it, at least
  ``onset``) for longer than ``reverse_s``;
* it is still moving ``max_duration`` demonstration durations after the onset (slower than
  ``1 / max_duration`` of the demonstrated pace, or never arriving);
* always, when the demonstration itself has less than ``min_excursion`` (m) of excursion (the
  leader stood still in the demonstration: there is no motion to measure progress along).

Bad partners: 5 mm noise is low-passed (the onset and the rest threshold lie above it; the
arrival comes somewhat earlier, as noise keeps the speed from falling to 0); a dropout (no
updates, or the same pose repeated) holds the progress and it catches up afterwards at the
bounded rate; a brief reversal holds the progress (the target only grows with new excursion).

Cost: :meth:`DiscreteProgressEstimator.update` is O(1) on Python floats, with tables built at
construction (one rollout, linear interpolation into uniform grids).
"""
from __future__ import annotations

import copy
import math

import numpy as np
from numpy.typing import ArrayLike

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.pose_dmp import PosePrimitive

__all__ = ["DiscreteProgressEstimator", "DEFAULTS", "PARTNER", "TIME"]

PARTNER = "partner"
TIME = "time"
#: s: low-pass of the reported :attr:`DiscreteProgressEstimator.speed` (the clock's speed factor).
SPEED_FILTER_S = 0.1
#: s: the evidence (distance, speed profile, arrival, off-path checks) is weighed at most this
#: often; every pose still enters the filters. Its inputs are low-passed over 30-100 ms, so a
#: 1 kHz partner is weighed at 200 Hz with nothing lost, at a fifth of the cost; at 100 Hz every pose.
EVIDENCE_S = 0.005

#: The estimator's parameters and their defaults (see the module docstring).
DEFAULTS = {
    "rotation_length": 0.1,   # m per rad: rotation's share of the excursion
    "filter_s": 0.03,         # s: low-pass of the pose
    "speed_filter_s": 0.1,    # s: low-pass of the excursion's rate
    "anchor_s": 0.2,          # s: low-pass of the start pose before the onset
    "onset": 0.015,           # m: excursion that starts the motion (above tracking noise)
    "gate": 0.9,              # speed below this share of its peak: the speed profile is used ...
    "gate_progress": 0.25,    # ... once the distance says at least this much progress (k_lo: the peak)
    "rest_fraction": 0.08,    # speed below this share of its peak: at rest
    "rest_speed": 0.01,       # m/s: at rest below this speed in any case
    "arrive": 0.8,            # progress from which a rest is an arrival (below: a pause)
    "k_lo": 0.25,             # smallest plausible scale (partner's excursion / demonstrated)
    "pace_margin": 3.0,       # the speed profile's progress may run this much faster than the pace
    "k_hi": 2.5,              # largest plausible scale; beyond: off path
    "silence_s": 0.04,        # s: no new pose for this long is a partner at rest (shorter: a tracking gap)
    "max_speed": 4.0,         # largest progress speed, in demonstrated paces
    "max_step": 0.03,         # largest progress step per update
    "start_timeout": 1.0,     # demonstration durations without onset: time fallback
    "reverse_fraction": 0.1,  # moving back by this share of the excursion ...
    "reverse_s": 0.5,         # ... for this long (s): time fallback
    "max_duration": 4.0,      # demonstration durations of motion without arrival: time fallback
    "ramp_s": 0.25,           # s: speed ramp into the time fallback
    "min_excursion": 0.02,    # m: a demonstration with less excursion falls back to time
    "table_size": 501,        # samples of the tables
}


def _lookup(table, x):
    """Linear interpolation into ``table`` sampled on a uniform grid of [0, 1] (clamped)."""
    n = len(table) - 1
    if x <= 0.0:
        return table[0]
    if x >= 1.0:
        return table[n]
    f = x * n
    i = int(f)
    a = table[i]
    return a + (f - i) * (table[i + 1] - a)


def _tables(primitive: PosePrimitive, rho: float, n: int):
    """
    Excursion tables of the demonstrated motion.

    Returns the demonstrated excursion ``e_demo(1)`` (m), the normalised excursion ``X`` and its
    rate ``G`` on the progress grid, ``X^-1`` and ``R^-1`` on uniform grids of [0, 1], and the
    speed peak's progress ``s_pk``.
    """
    prim = copy.deepcopy(primitive)
    prim.start()
    s = np.linspace(0.0, 1.0, n)
    poses, _ = prim.rollout_progress(s)
    d = np.linalg.norm(poses[:, :3] - poses[0, :3], axis=1)
    dot = np.clip(np.abs(poses[:, 3:] @ poses[0, 3:]), 0.0, 1.0)
    e = np.maximum.accumulate(np.hypot(d, rho * 2.0 * np.arccos(dot)))
    total = float(e[-1])
    X = e / total if total > 0 else s.copy()
    X = X + 1e-9 * s  # strictly increasing: invertible
    X /= X[-1]
    G = np.gradient(X, s)
    j = int(np.argmax(G))
    grid = np.linspace(0.0, 1.0, n)
    x_inv = np.interp(grid, X, s)
    R = np.minimum.accumulate(G[j:] / G[j])  # decreasing branch, monotone
    R = R - 1e-9 * np.arange(R.size)
    r_inv = np.interp(grid, R[::-1], s[j:][::-1])
    return total, X, G, x_inv, r_inv, float(s[j])


class DiscreteProgressEstimator:
    """
    Online progress of an observed discrete leader, from its poses.

    Parameters
    ----------
    leader_primitive : PosePrimitive
        The discrete primitive learned from the leader's demonstration (not modified).
    **params
        Any of :data:`DEFAULTS` (see the module docstring).

    Attributes
    ----------
    progress : float
        The last estimate (demonstration durations), non-decreasing over a run, 0 at reset.
    speed : float
        ``d progress / dt`` over the demonstrated rate ``1 / duration``: 1 at the demonstrated pace.
    mode : str
        ``"partner"`` while the estimate comes from the partner's motion, ``"time"`` in the fallback.

    """

    def __init__(self, leader_primitive: PosePrimitive, **params) -> None:
        unknown = sorted(set(params) - set(DEFAULTS))
        if unknown:
            raise CCDMPError(f"partner progress: unknown parameters {unknown}")
        if getattr(leader_primitive, "kind", None) != "discrete":
            raise CCDMPError("partner progress: the leader primitive must be a discrete pose primitive")
        p = {**DEFAULTS, **params}
        for key, value in p.items():
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value >= 0):
                raise CCDMPError(f"partner progress: {key} must be a finite number >= 0, got {value!r}")
        self.params = p
        self.rate = 1.0 / leader_primitive.duration
        total, X, G, x_inv, r_inv, s_pk = _tables(leader_primitive, p["rotation_length"], int(p["table_size"]))
        self.demo_excursion = total
        self.degenerate = total < p["min_excursion"]
        self.s_peak = s_pk
        self._G = G.tolist()
        self._x_inv = x_inv.tolist()
        self._r_inv = r_inv.tolist()
        self._g_floor = 0.05 * float(G.max())
        for key in ("rotation_length", "filter_s", "anchor_s", "onset", "gate", "arrive", "k_lo", "max_step",
                    "pace_margin", "speed_filter_s", "gate_progress", "silence_s"):
            setattr(self, "_" + key, float(p[key]))
        self._rest_fraction, self._rest_speed = float(p["rest_fraction"]), float(p["rest_speed"])
        self._max_rate = float(p["max_speed"]) * self.rate
        self._lag = self._filter_s + self._speed_filter_s
        self._x_hi = float(p["k_hi"])
        self._start_timeout = float(p["start_timeout"]) / self.rate
        self._max_motion = float(p["max_duration"]) / self.rate
        self._reverse = (float(p["reverse_fraction"]), float(p["reverse_s"]))
        self.progress, self.speed, self.mode = 0.0, 0.0, PARTNER
        self.reset(0.0, (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))

    # --- state -------------------------------------------------------------------------------
    def reset(self, t0: float, pose: ArrayLike) -> None:
        """Start a run at time ``t0`` (s) with the partner at ``pose`` (7,: x y z qx qy qz qw)."""
        x = [float(v) for v in pose]
        if len(x) != 7 or not all(math.isfinite(v) for v in x):
            raise CCDMPError(f"partner progress: reset needs a finite pose of 7 numbers, got {pose!r}")
        t0 = float(t0)
        self.progress, self.speed = 0.0, 0.0
        self.mode = TIME if self.degenerate else PARTNER
        self._t0 = self._t_call = self._t_obs = self._t_new = self._t_evidence = t0
        self._dt_obs = math.inf
        self._last = x
        self._f = x[:3] + [0.0]            # filtered position and rotation angle from the start
        self._anchor = x[:3]               # start position (filtered, until the onset)
        self._q0 = x[3:]                   # start orientation
        self._anchor_angle = 0.0
        self._x = 0.0                      # normalised excursion (filtered)
        self._x_max = 0.0
        self._v = 0.0                      # its rate (1/s), filtered
        self._v_pk = 0.0
        self._s_a = self._s_b = self._s_on = self._pace = 0.0
        self._started = self._gated = self._arrived = False
        self._t_onset = self._t_back = None
        self._time_from = (t0, 0.0)        # time fallback: (start time, start speed)
        self._resuming = False             # after a pause: the speed profile waits for the speed's new peak
        self._v_prev = 0.0
        self._gains_dt = self._speed_gain_dt = None  # the filters' gains, for the last update interval
        self.reason = "no motion in the demonstration" if self.degenerate else None

    def skip_to(self, t: float) -> None:
        """Continue from time ``t`` without integrating the time since the last update (a pause)."""
        t = max(float(t), self._t_call)
        self._t_call = self._t_obs = self._t_new = self._t_evidence = t
        if self.mode == TIME:
            self._time_from = (t, 0.0)  # from rest again, ramped

    # --- one observation ---------------------------------------------------------------------
    def update(self, t: float, pose: ArrayLike) -> float:
        """
        Take the partner's pose (7,) at time ``t`` (s, non-decreasing); return the progress.

        A pose equal to the last one is no new information (a tracker slower than the caller); no
        new pose for ``silence_s`` and 2.5 sample intervals means the partner is at rest.
        """
        if not t >= self._t_call:
            raise CCDMPError(f"partner progress: time {t!r} is before the last one ({self._t_call!r})")
        if self.mode == TIME:
            return self._advance_time(t)
        if not self._started and t - self._t0 > self._start_timeout:
            self._fall_back(t, "no onset")
            return self._advance_time(t)
        x = pose.tolist() if hasattr(pose, "tolist") else list(pose)
        if x != self._last:
            dt = t - self._t_obs
            if dt > 0.0:
                self._observe(t, dt, x)
                if self.mode == TIME:
                    return self._advance_time(t)
        else:
            self._silent(t)
        # the target: the larger evidence, or past the end once arrived
        return self._follow(t, math.inf if self._arrived else self._s_a if self._s_a > self._s_b else self._s_b)

    def _silent(self, t):
        """No new pose: for ``silence_s`` and 2.5 sample intervals, the partner is at rest."""
        if t - self._t_new > max(2.5 * self._dt_obs, self._silence_s) and self._v != 0.0:
            self._v = 0.0
            self._classify(t)

    def _observe(self, t, dt, x):
        """Filter the new pose, update the excursion, its rate and the evidence."""
        self._last = x
        self._dt_obs = dt
        self._t_obs = self._t_new = t
        f = self._f
        if dt != self._gains_dt:
            self._set_filter_gains(dt)
        a = self._gain_pose
        qx, qy, qz, qw = self._q0
        x0, x1, x2, x3, x4, x5, x6 = x
        # the rotation angle (rad) from the start orientation
        d = abs(qx * x3 + qy * x4 + qz * x5 + qw * x6)
        ang = 2.0 * math.acos(d) if d < 1.0 else 0.0
        f0, f1, f2, f3 = f
        f[0] = f0 = f0 + a * (x0 - f0)
        f[1] = f1 = f1 + a * (x1 - f1)
        f[2] = f2 = f2 + a * (x2 - f2)
        f[3] = f3 = f3 + a * (ang - f3)
        p0 = self._anchor
        dx, dy, dz = f0 - p0[0], f1 - p0[1], f2 - p0[2]
        dr = self._rotation_length * (f3 - self._anchor_angle)
        e = math.sqrt(dx * dx + dy * dy + dz * dz + dr * dr)
        if not self._started:
            self._t_evidence = t
            self._before_onset(t, dt, e)
            return
        xn = e / self.demo_excursion
        self._v += self._gain_speed * ((xn - self._x) / dt - self._v)
        self._x = xn
        de = t - self._t_evidence
        if de >= EVIDENCE_S:
            self._t_evidence = t
            self._evidence(t, de)

    def _set_filter_gains(self, dt):
        """Set the low-passes' gains ``1 - exp(-dt / T)`` for an update interval ``dt`` (kept while it repeats)."""
        self._gains_dt = dt
        self._gain_pose = 1.0 - math.exp(-dt / self._filter_s) if self._filter_s > 0 else 1.0
        self._gain_speed = 1.0 - math.exp(-dt / self._speed_filter_s) if self._speed_filter_s > 0 else 1.0

    def _before_onset(self, t, dt, e):
        """Anchor the start on the filtered pose at rest; detect the onset or the start timeout."""
        if e > self._onset:
            self._started = True
            self._t_onset = t
            self._x = self._x_max = e / self.demo_excursion
            self._s_on = _lookup(self._x_inv, self._x)
            return
        if t - self._t0 > self._start_timeout:
            return self._fall_back(t, "no onset")
        if e > self._onset / 3.0:
            return  # moving off: the anchor holds (it would be dragged along a slow start)
        b = 1.0 - math.exp(-dt / self._anchor_s) if self._anchor_s > 0 else 1.0
        f, p0 = self._f, self._anchor
        p0[0] += b * (f[0] - p0[0])
        p0[1] += b * (f[1] - p0[1])
        p0[2] += b * (f[2] - p0[2])
        self._anchor_angle += b * (f[3] - self._anchor_angle)

    def _evidence(self, t, dt):
        """Distance and speed-profile evidence of the progress, the peak and the off-path checks."""
        v, xf = self._v, self._x
        x = xf + self._lag * v
        if x > self._x_hi:
            return self._fall_back(t, "too far")
        if v > self._v_pk and not self._resuming:
            self._v_pk = v
            # the pace, from the time from the onset to the speed peak (scale-free)
            self._pace = min((self.s_peak - self._s_on) / max(t - self._lag - self._t_onset, 1e-3), self._max_rate)
        gain = xf - self._x_max  # new excursion (uncompensated: the lag compensation overshoots)
        if gain > 0.0:
            self._x_max = xf  # _moving_back's first case, written out: most poses add excursion
            self._t_back = None
        elif self._moving_back(t, v, gain):
            return None
        if self._arrived:
            return None
        s_a = _lookup(self._x_inv, x)
        if s_a > self.s_peak:
            s_a = self.s_peak
        if s_a > self._s_a:
            self._s_a = s_a
        if self._resuming and v < self._v_prev:
            self._resuming = False  # the speed has come back to its peak after the pause
        self._v_prev = v
        self._speed_profile(v, gain, dt)
        self._classify(t)
        if not self._arrived and t - self._t_onset > self._max_motion:
            self._fall_back(t, "no arrival")
        return None

    def _moving_back(self, t, v, gain):
        """Track the largest excursion; a partner moving back holds the speed profile, for long: time."""
        if gain > 0.0:
            self._x_max = self._x
            self._t_back = None
            return False
        noise = self._onset / self.demo_excursion
        if -gain > noise:
            self._resuming, self._v_prev = True, v  # the speed profile waits for the new peak
        if -gain > max(self._reverse[0] * self._x_max, noise):
            if self._t_back is None:
                self._t_back = t
            elif t - self._t_back > self._reverse[1]:
                self._fall_back(t, "moving back")
                return True
        return False

    def _speed_profile(self, v, gain, dt):
        """Advance ``s_B`` towards ``R^-1(v / v_pk)`` as far as new excursion and the pace allow."""
        if not (0.0 < v < self._gate * self._v_pk) or self._s_a < self._gate_progress or self._resuming:
            return
        if not self._gated:
            self._gated = True
            self._s_b = max(self._s_b, self._s_a)
        if gain <= 0.0:
            return
        s_b = self._s_b
        g = max(self._G[min(int(s_b * (len(self._G) - 1)), len(self._G) - 1)], self._g_floor)
        credit = max(gain / (self._k_lo * g), self._pace_margin * self._pace * dt)
        # the filtered speed is the speed of filter_s + speed_filter_s ago: read the progress that much later
        s_v = _lookup(self._r_inv, v / self._v_pk) + self._lag * self._pace
        self._s_b = max(s_b, min(s_v, s_b + credit))

    def _classify(self, t):
        """At rest after enough progress: the partner has arrived (below: a pause, hold)."""
        if self._arrived or not self._started:
            return
        rest = max(self._rest_speed / self.demo_excursion, self._rest_fraction * self._v_pk)
        if self._v < rest:
            if self._s_b >= self._arrive:
                self._arrived = True
            else:
                self._resuming = True  # a pause (or a reversal)
                self._v_prev = self._v

    # --- output ------------------------------------------------------------------------------
    def _follow(self, t, target):
        """Move the progress towards ``target`` from below, bounded per update; after 1 at pace 1."""
        dt = t - self._t_call
        self._t_call = t
        s = self.progress
        if self._arrived and s >= 1.0:
            step = self.rate * dt
        else:
            step = target - s
            if step < 0.0:
                step = 0.0
            bound = self._max_rate * dt
            if bound > self._max_step:
                bound = self._max_step
            if step > bound:
                step = bound
        s += step
        self.progress = s
        if dt > 0.0:
            if dt != self._speed_gain_dt:
                self._speed_gain_dt, self._speed_gain = dt, 1.0 - math.exp(-dt / SPEED_FILTER_S)
            self.speed += self._speed_gain * (step / (self.rate * dt) - self.speed)
        return s

    def _fall_back(self, t, reason):
        """Switch to time for the rest of the run, from the current progress and speed."""
        self.mode = TIME
        self.reason = reason
        self._time_from = (t, self.speed)

    def _advance_time(self, t):
        """Time fallback: the demonstrated pace, the speed ramped to 1 over ``ramp_s`` (trapezoid, exact)."""
        dt = t - self._t_call
        self._t_call = t
        t_ramp, c0 = self._time_from
        ramp = self.params["ramp_s"]
        a, b = t - dt - t_ramp, t - t_ramp

        def speed_at(u):
            return 1.0 if u >= ramp or ramp <= 0 else c0 + (1.0 - c0) * max(u, 0.0) / ramp

        # speed is piecewise linear in time: integrate exactly by splitting at the ramp's end
        mid = min(max(ramp, a), b)
        area = 0.5 * (speed_at(a) + speed_at(mid)) * (mid - a) + 0.5 * (speed_at(mid) + speed_at(b)) * (b - mid)
        self.speed = speed_at(b)
        self.progress += min(area * self.rate, self._max_step) if dt > 0 else 0.0
        return self.progress
