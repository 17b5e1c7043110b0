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
A bounded goal stream: the published goal follows the CCDMP's pose within speed and acceleration limits.

The CCDMP's follower pose is the *target*; the *goal* is what a robot is sent. While the target
moves within the limits the goal is the target, exactly. When it does not (a tracker glitch, a
partner that teleports, a run that begins away from the last goal) the goal moves towards it,
each tick of length ``dt``:

position
    ``r = p_target(prev) - p_goal`` (the lag left after following the target's own motion),
    ``v* = v_target + r / |r| * min(|r| / dt, v_b(|r|))`` (close the lag in one tick, or no faster
    than braking at ``a_max`` allows: ``v_b = a_max dt (sqrt(1/4 + 2 |r| / (a_max dt^2)) - 1/2)``,
    the discrete form of ``sqrt(2 a_max |r|)``, which stops on the target instead of overshooting
    it), ``|v*| <= v_max``, ``|v* - v| <= a_max dt``; ``p_goal += v* dt``. ``v_target`` is the
    target's displacement over the tick divided by ``dt``.
orientation
    a rotation towards the target of at most ``w_max dt`` (slerp), the published quaternion kept
    on the target's side of the sign ambiguity of the previous goal (``q`` and ``-q`` are one
    rotation; a controller that differences components must not see a sign flip).

A tick of a control loop is ``dt`` = the time since the last goal (the target moved over all of it:
a late tick is no faster), but at most :data:`MAX_TICK_PERIODS` nominal periods (:meth:`GoalLimiter.tick`):
after a stall of the process the target has run ahead, and the goal follows it within the limits over
the next ticks instead of jumping; so no published step exceeds ``v_max`` times that many periods.

A limit of 0 is no limit. Each tick on which a limit changed the goal is counted
(:class:`LimitHits`). This is the robot's last line of defence against a goal that jumps, not a
safety rating: a robot's own controller and safety system bound what it does.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError

__all__ = ["GoalLimiter", "LimitHits", "MAX_TICK_PERIODS"]

#: The longest tick the limits allow for, in nominal periods: a tick one period late still moves at full speed.
MAX_TICK_PERIODS = 2.0


@dataclasses.dataclass(slots=True)
class LimitHits:
    """Ticks on which each limit changed the goal (never reset; the node reports differences)."""

    linear_speed: int = 0
    linear_acceleration: int = 0
    angular_speed: int = 0

    def copy(self) -> LimitHits:
        """Return the counts as they are now (to compare with at the next report)."""
        return dataclasses.replace(self)

    def total(self) -> int:
        """Return the ticks counted by any limit."""
        return self.linear_speed + self.linear_acceleration + self.angular_speed


def _limit(name: str, value: float) -> float:
    value = float(value)
    if not math.isfinite(value) or value < 0.0:
        raise CCDMPError(f"{name} must be a finite number >= 0 (0: no limit), got {value!r}")
    return value


class GoalLimiter:
    """
    Moves a goal towards a target pose within speed and acceleration limits (see the module docstring).

    Parameters
    ----------
    max_linear_speed : float
        m/s (0: no limit).
    max_angular_speed : float
        rad/s (0: no limit).
    max_linear_acceleration : float
        m/s^2 (0: no limit).

    Attributes
    ----------
    pose : ndarray (7,)
        The goal after the last :meth:`step` (preallocated, overwritten).
    twist : ndarray (6,)
        Its linear and angular velocity (m/s, rad/s, world frame).
    hits : LimitHits
    limited : bool
        Whether a limit changed the goal on the last step.

    """

    def __init__(self, max_linear_speed: float = 0.0, max_angular_speed: float = 0.0,
                 max_linear_acceleration: float = 0.0) -> None:
        self.pose = np.zeros(7)
        self.twist = np.zeros(6)
        self.hits = LimitHits()
        self.limited = False
        self.set_limits(max_linear_speed, max_angular_speed, max_linear_acceleration)
        self._sign_ref = None  # the last published orientation: its sign outlives clear()
        self._goal = None
        self._last_ns = None  # the last tick's time (tick())
        self.clear()

    def set_limits(self, max_linear_speed: float, max_angular_speed: float, max_linear_acceleration: float) -> None:
        """Change the limits (each >= 0, 0: no limit); applies from the next step."""
        self.v_max = _limit("max_linear_speed", max_linear_speed)
        self.w_max = _limit("max_angular_speed", max_angular_speed)
        self.a_max = _limit("max_linear_acceleration", max_linear_acceleration)

    def clear(self) -> None:
        """Forget the goal: the next target is taken as it is (nothing to move from), on the last one's sign."""
        if self._goal is not None:
            self._sign_ref = self._goal[3:]
        self._goal = None  # [x, y, z, qx, qy, qz, qw]
        self.hold()

    def hold(self) -> None:
        """Say the goal stood still (a pause, a stop, between runs): it moves on from rest."""
        self._v = [0.0, 0.0, 0.0]
        self._prev_target = None
        self._turn_lagging = False
        self._last_ns = None

    @property
    def has_goal(self) -> bool:
        """Return True once a goal has been given out (the next one moves from it)."""
        return self._goal is not None

    def step(self, target: ArrayLike, target_twist: ArrayLike, dt: float
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Move the goal towards ``target`` for one tick of ``dt`` seconds.

        Parameters
        ----------
        target : array (7,)
            The CCDMP's pose (unit quaternion).
        target_twist : array (6,)
            Its velocity; published as the goal's while no limit binds.
        dt : float
            The tick's length (s); nothing moves when it is not positive.

        Returns
        -------
        pose, twist : ndarray (7,), ndarray (6,)
            Views of :attr:`pose` and :attr:`twist`.

        """
        t = target.tolist() if hasattr(target, "tolist") else list(target)
        tw = target_twist.tolist() if hasattr(target_twist, "tolist") else list(target_twist)
        g = self._goal
        if g is None:
            return self._first(t, tw)
        if not dt > 0.0:
            return self.pose, self.twist
        speed_hit, accel_hit, v, lagging = self._linear(t, tw, dt)
        turn_hit, w = self._angular(t, dt)
        turn_lagging, self._turn_lagging = self._turn_lagging, turn_hit
        self.limited = speed_hit or accel_hit or turn_hit
        hits = self.hits
        hits.linear_speed += speed_hit
        hits.linear_acceleration += accel_hit
        hits.angular_speed += turn_hit
        self._prev_target = t[:3]
        self.pose[:] = self._goal
        # the CCDMP's own twist while the goal is the target; the goal's velocity while it catches up
        self.twist[0:3] = v if (speed_hit or accel_hit or lagging) else tw[:3]
        self.twist[3:6] = w if (turn_hit or turn_lagging) else tw[3:]
        return self.pose, self.twist

    def tick(self, target: ArrayLike, target_twist: ArrayLike, now_ns: int, period_s: float
             ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        :meth:`step` for a control loop's tick at ``now_ns`` (ns) of nominal period ``period_s`` (s).

        The tick's length is the time since the last tick, at most :data:`MAX_TICK_PERIODS` periods;
        the first after :meth:`hold` or :meth:`clear` is one period (it moves on from rest).
        """
        last = self._last_ns
        dt = period_s if last is None else min((now_ns - last) * 1e-9, MAX_TICK_PERIODS * period_s)
        self._last_ns = now_ns
        return self.step(target, target_twist, dt)

    def _first(self, t: list, tw: list) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Take the first target after :meth:`clear` as it is, on the last goal's sign."""
        ref = self._sign_ref
        if ref is not None and ref[0] * t[3] + ref[1] * t[4] + ref[2] * t[5] + ref[3] * t[6] < 0.0:
            t[3], t[4], t[5], t[6] = -t[3], -t[4], -t[5], -t[6]  # a new start keeps the sign too
        self._goal = list(t)
        self._prev_target = t[:3]
        self._v = tw[:3]
        self.pose[:] = t
        self.twist[:] = tw
        self.limited = False
        return self.pose, self.twist

    def _linear(self, t: list, tw: list, dt: float) -> tuple[bool, bool, list, bool]:
        """
        Move the goal's position (see the module docstring).

        Returns (speed limited, acceleration limited, the goal's velocity, whether it was behind the target).
        """
        g, prev = self._goal, self._prev_target
        if prev is None:  # from rest: the target's own velocity is its twist
            ff = [tw[0], tw[1], tw[2]]
            r = [t[0] - g[0] - ff[0] * dt, t[1] - g[1] - ff[1] * dt, t[2] - g[2] - ff[2] * dt]
        else:
            ff = [(t[0] - prev[0]) / dt, (t[1] - prev[1]) / dt, (t[2] - prev[2]) / dt]
            r = [prev[0] - g[0], prev[1] - g[1], prev[2] - g[2]]
        rn = math.sqrt(r[0] * r[0] + r[1] * r[1] + r[2] * r[2])
        close = rn / dt
        accel_hit = False
        if self.a_max > 0.0 and rn > 0.0:
            # the speed from which braking by a_max dt per tick stops within |r| (sqrt(2 a |r|) as dt -> 0)
            adt = self.a_max * dt
            brake = adt * (math.sqrt(0.25 + 2.0 * rn / (adt * dt)) - 0.5)
            if brake < close:
                close, accel_hit = brake, True
        k = close / rn if rn > 0.0 else 0.0
        v = [ff[0] + k * r[0], ff[1] + k * r[1], ff[2] + k * r[2]]
        speed_hit = False
        vn = math.sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2])
        if self.v_max > 0.0 and vn > self.v_max:
            s = self.v_max / vn
            v = [v[0] * s, v[1] * s, v[2] * s]
            speed_hit = True
        if self.a_max > 0.0:
            v0 = self._v
            dv = [v[0] - v0[0], v[1] - v0[1], v[2] - v0[2]]
            dn = math.sqrt(dv[0] * dv[0] + dv[1] * dv[1] + dv[2] * dv[2])
            if dn > self.a_max * dt:
                s = self.a_max * dt / dn
                v = [v0[0] + dv[0] * s, v0[1] + dv[1] * s, v0[2] + dv[2] * s]
                accel_hit = True
        if speed_hit or accel_hit:
            g[0] += v[0] * dt
            g[1] += v[1] * dt
            g[2] += v[2] * dt
        else:  # not limited: the goal is the target, exactly
            g[0], g[1], g[2] = t[0], t[1], t[2]
        self._v = v
        return speed_hit, accel_hit, v, rn > 1e-12

    def _angular(self, t: list, dt: float) -> tuple[bool, tuple]:
        """Turn the goal's orientation towards the target's; return (limited, the goal's angular velocity)."""
        g = self._goal
        gx, gy, gz, gw = g[3], g[4], g[5], g[6]
        qx, qy, qz, qw = t[3], t[4], t[5], t[6]
        dot = gx * qx + gy * qy + gz * qz + gw * qw
        if dot < 0.0:  # the same rotation on the previous goal's side: no sign flip
            qx, qy, qz, qw, dot = -qx, -qy, -qz, -qw, -dot
        # relative rotation d = q g^-1 (world frame), its angle and axis
        dx, dy, dz, _ = quat.mul_scalar(qx, qy, qz, qw, -gx, -gy, -gz, gw)
        s = math.sqrt(dx * dx + dy * dy + dz * dz)
        angle = 2.0 * math.atan2(s, dot)
        step = self.w_max * dt
        if self.w_max <= 0.0 or angle <= step or s == 0.0:
            g[3], g[4], g[5], g[6] = qx, qy, qz, qw
            k = angle / (s * dt) if s > 0.0 else 0.0
            return False, (dx * k, dy * k, dz * k)
        # rotate by `step` about the axis of d: q_new = exp(step * axis) g
        k = math.sin(0.5 * step) / s
        nx, ny, nz, nw = quat.mul_scalar(dx * k, dy * k, dz * k, math.cos(0.5 * step), gx, gy, gz, gw)
        n = math.sqrt(nx * nx + ny * ny + nz * nz + nw * nw)
        g[3], g[4], g[5], g[6] = nx / n, ny / n, nz / n, nw / n
        k = self.w_max / s
        return True, (dx * k, dy * k, dz * k)
