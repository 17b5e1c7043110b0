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
Coordinate Change DMP: the follower's primitive runs in the leader's moving frame (Eq. 5-9).

Eq. 9 propagates the follower's state after expressing it in the leader's frame: with
``y^L = R^L_G y^G`` and ``v^L = R^L_G v^G``, one step of Eq. 9 is exactly one step of the plain
transformation system (Eq. 1) on ``(y^L, v^L)`` with the local goal ``g^L`` and the local force
``f^L``, after which the global state is recovered with the leader's *new* pose. This class keeps
the follower's state in leader coordinates and composes it with the leader's current pose::

    p_follower = p_leader + R_leader p_local,     q_follower = q_leader * q_local

so, whatever the leader does, the follower's trajectory seen from the leader is the learned local
one, and a leader that only translates superposes its motion on it (Sec. III-C). The follower's
orientation in the leader's frame (``q_local``) goes beyond the paper, which leaves it to future
work. The exact integration of :mod:`ccdmp_ros.core.transformation` replaces the paper's Euler step.

Levels form a chain: level 0 is the leader in the world (a primitive, or an observed agent whose
pose is passed to :meth:`CCDMP.step`), every next level runs in the frame of the one before
(surface motion -> path on the surface -> wiping pattern). All levels share one multi-dimensional
canonical clock; the *temporal factor ratio* (Fig. 6) is the last level's clock rate relative to
the demonstration's, so a larger ratio draws proportionally more periodic cycles over the same
leader motion (and a discrete follower finishes its local motion sooner).

The clock's leader dimension runs on time by default (``clock_source`` ``"time"``). With an
observed leader it can be driven by the partner instead (``"partner"``, :meth:`CCDMP.set_clock_source`):
an estimator of the partner's phase (periodic leader, :mod:`ccdmp_ros.core.partner_phase`) or
progress (discrete leader, :mod:`ccdmp_ros.core.partner_progress`) along the learned leader
primitive gives the leader's progress each step (:meth:`CanonicalClock.drive`), and the followers
keep pace with the partner through the temporal factor ratio.

The first follower runs in the frame :attr:`CCDMP.leader_frame` makes of the leader's pose: the
leader's full pose as in the paper (default), or only its position and heading, or its position,
with its orientation low-passed or not (:mod:`ccdmp_ros.core.leader_frame`).
"""
from __future__ import annotations

import copy
import math
import numbers

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import poses
from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.canonical_clock import CanonicalClock
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.leader_frame import LeaderFrame
from ccdmp_ros.core.pose_dmp import PosePrimitive
from ccdmp_ros.core.primitive import check_even_grid
from ccdmp_ros.core.profiles import AmplitudeProfile, TempoProfile

__all__ = ["CCDMP", "Level", "AmplitudeProfile", "TempoProfile", "MODES", "RATIO_RAMP_S", "CLOCK_SOURCES",
           "AMPLITUDE_RAMP_S", "MAX_PATTERN_REACH_M"]

MODES = ("discrete-discrete", "discrete-periodic", "periodic-discrete", "periodic-periodic")
#: Seconds over which a temporal factor ratio changed during a run is ramped (velocity continuity).
RATIO_RAMP_S = 0.5
#: An observed leader whose pose has not changed for this long (s) is at rest (its velocity 0),
#: whatever the interval between its last two poses was (a partner that jumped and stood still).
REST_AFTER_S = 0.3
#: ... and a silence shorter than this (s) is a gap in the tracking, not a stop (a tracker at the
#: control rate, 1 kHz, that misses a few samples under load keeps its velocity).
TRACKING_GAP_S = 0.04
#: Seconds over which an amplitude scale changed during a run is ramped (no step in the goal).
AMPLITUDE_RAMP_S = 0.5
#: The farthest (m) a scaled periodic pattern may reach from its anchor: an arm's workspace. A larger
#: amplitude scale is refused, not clipped.
MAX_PATTERN_REACH_M = 1.5
#: What drives the canonical clock's leader dimension: elapsed time, or the observed partner.
CLOCK_SOURCES = ("time", "partner")


class Level:
    """
    One link of the chain: a pose primitive (or ``None`` for an observed leader).

    ``demo_duration`` (s) is the demonstrated leader's duration when there is no primitive (the
    leader's clock dimension still runs, for the phase output and the amplitude profile);
    ``amplitude_profile`` (an :class:`AmplitudeProfile`) varies a periodic follower's amplitude
    over the leader's progress, ``tempo_profile`` (a :class:`TempoProfile`) its tempo;
    ``position_only``: learned from positions only (see :attr:`position_only`).
    """

    def __init__(self, primitive: PosePrimitive | None, observed: bool = False, demo_duration: float | None = None,
                 amplitude_profile: AmplitudeProfile | None = None, name: str | None = None,
                 tempo_profile: TempoProfile | None = None, position_only: bool = False) -> None:
        self.primitive = primitive
        #: Learned from positions only (a skeleton keypoint, a single marker): the orientation is not the
        #: demonstration's. A position-only follower keeps the orientation it starts with, in the world.
        self.position_only = bool(position_only)
        self.observed = bool(observed)
        if primitive is None and not observed:
            raise CCDMPError("a level without a primitive must be an observed leader")
        self.kind = primitive.kind if primitive is not None else "discrete"
        self.duration = primitive.duration if primitive is not None else float(demo_duration)
        self.amplitude_profile = amplitude_profile
        self.tempo_profile = tempo_profile
        self.name = name


class CCDMP:
    """
    A leader and one or more followers, each in the frame of the one before.

    Parameters
    ----------
    levels : list of Level
        ``levels[0]`` is the leader in the world frame; the last one is the follower whose pose
        :meth:`step` returns.
    leader_frame : LeaderFrame, optional
        How the first follower hangs on the leader (default: the leader's full pose, Eq. 5).

    """

    def __init__(self, levels: list[Level], leader_frame: LeaderFrame | None = None) -> None:
        if len(levels) < 2:
            raise CCDMPError("a CCDMP needs a leader and at least one follower")
        for lv in levels[1:]:
            if lv.primitive is None:
                raise CCDMPError("only the first level (the leader) can be an observed agent")
        self.levels = levels
        self.leader_frame = leader_frame or LeaderFrame()
        self.mode = "-".join(lv.kind for lv in levels)
        self.clock = CanonicalClock([lv.kind for lv in levels], [1.0 / lv.duration for lv in levels])
        for i, lv in enumerate(levels[1:], start=1):
            if lv.tempo_profile is not None and not lv.tempo_profile.is_constant:
                self.clock.set_warp(i, lv.tempo_profile)
        self.temporal_factor_ratio = 1.0
        self.amplitude_scale = 1.0
        self._amplitude_ramp = None  # (scale from, scale to, t0, t1) while a changed scale ramps
        self._pattern_reach = None   # m: the periodic follower's farthest point from its anchor at scale 1
        n = len(levels)
        self._poses = np.zeros((n, 7))
        self._poses[:, 6] = 1.0
        self._twists = np.zeros((n, 6))
        self.pose = self._poses[-1]
        self.twist = self._twists[-1]
        # every level's global pose and twist as float tuples: what the online step composes; the
        # arrays above are written from them (the follower's each step, the others when read)
        self._level_pose = [tuple(row) for row in self._poses.tolist()]
        self._level_twist = [tuple(row) for row in self._twists.tolist()]
        # the frame the first follower runs in, made from the leader's pose (its own pose by default)
        self._frame_pose = self._level_pose[0]
        self._frame_twist = self._level_twist[0]
        # a position-only follower's orientation: the one it started with, held in the world
        self._position_only = levels[-1].position_only
        self._held_orientation = (0.0, 0.0, 0.0, 1.0)
        self._phase = np.zeros(5)
        self.clock_source = "time"
        self.estimator = None  # the partner's phase or progress estimator (clock_source "partner")
        # the last two distinct observed leader poses and their times (velocity estimate)
        self._obs = [(0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0), (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0)]
        self._obs_t = [None, None]
        self._started = False
        self._learned_local_goal = None  # the follower's learned goal position, before an offset moved it
        self._local_goal = None  # the follower's local goal pose as floats (local_goal_error), None: to compute
        #: The demonstration on its even grid (``t``, ``leader``, ``follower``) when learned here.
        self.demonstration: dict | None = None
        #: The model file's record (:class:`ccdmp_ros.io.model_file.ModelInfo`) when loaded from one.
        self.info = None

    def __deepcopy__(self, memo) -> CCDMP:
        """Copy everything; the copy's :attr:`pose` and :attr:`twist` are views of its own arrays again."""
        new = CCDMP.__new__(CCDMP)
        memo[id(self)] = new
        for key, value in self.__dict__.items():
            setattr(new, key, copy.deepcopy(value, memo))
        new.pose, new.twist = new._poses[-1], new._twists[-1]
        return new

    # --- properties --------------------------------------------------------------------------
    @property
    def leader(self) -> Level:
        return self.levels[0]

    @property
    def follower(self) -> Level:
        return self.levels[-1]

    @property
    def leader_is_observed(self) -> bool:
        """
        Whether the demonstrated leader was an observed agent (a partner's hand).

        At run time its pose should come from observation. Its primitive, if any, is still there for offline rollouts;
        :meth:`step` without a leader pose needs one.
        """
        return self.levels[0].observed

    @property
    def leader_pose(self) -> NDArray[np.float64]:
        """Leader's pose (7,) used by the last step."""
        self._poses[0] = self._level_pose[0]
        return self._poses[0]

    @property
    def phase(self) -> NDArray[np.float64]:
        """
        Return the canonical clock's state (5,).

        Leader phase, follower phase, seconds since the start, the partner's phase and its rate:
        ``u`` or ``phi`` in radians as the clock's phases, and Hz (cycles, or demonstration durations,
        per second). With ``clock_source`` ``"time"`` the last two are the clock's own leader phase and
        rate; with ``"partner"`` the estimator's.
        """
        c = self.clock
        ph = self._phase
        ph[0] = c.phase(0)
        ph[1] = c.phase(len(self.levels) - 1)
        ph[2] = c.elapsed
        est = self.estimator
        if est is None:
            ph[3] = ph[0]
            ph[4] = c.rates[0] * c.speed_factors[0]
        elif c.kinds[0] == "periodic":
            ph[3] = 2.0 * math.pi * est.phase
            ph[4] = est.frequency
        else:
            ph[3] = math.exp(-c.alpha * est.progress)
            ph[4] = c.rates[0] * est.speed
        return ph

    # --- configuration -----------------------------------------------------------------------
    def set_temporal_factor_ratio(self, ratio: float, t: float | None = None, ramp_s: float = RATIO_RAMP_S) -> None:
        """
        Follower/leader temporal factor ratio (Fig. 6), from time ``t`` on (default: now).

        During a run the ratio moves linearly to its new value over ``ramp_s`` seconds
        (:data:`RATIO_RAMP_S`), so the follower's velocity stays continuous; before the first
        :meth:`reset` it is only stored, and :meth:`reset` applies it from the start.
        """
        if not (isinstance(ratio, numbers.Real) and math.isfinite(ratio) and ratio > 0):
            raise CCDMPError(f"temporal factor ratio must be finite and positive, got {ratio!r}")
        self.temporal_factor_ratio = float(ratio)
        if self._started:
            self.clock.set_rate_factor(len(self.levels) - 1, ratio, self.clock.time if t is None else t,
                                       ramp_s=ramp_s)

    def set_amplitude_scale(self, scale: float, t: float | None = None, ramp_s: float = AMPLITUDE_RAMP_S) -> None:
        """
        Scale the periodic follower's amplitude around its anchor (Fig. 6), from time ``t`` on (default: now).

        During a run the scale moves linearly to its new value over ``ramp_s`` seconds
        (:data:`AMPLITUDE_RAMP_S`): the forcing term changes gradually, so the goal does not step.
        Before the first :meth:`reset` it is only stored, and :meth:`reset` applies it from the start.
        A scale that would draw the pattern farther than :data:`MAX_PATTERN_REACH_M` from its anchor
        is refused.
        """
        if not (isinstance(scale, numbers.Real) and math.isfinite(scale) and scale > 0):
            raise CCDMPError(f"amplitude scale must be finite and positive, got {scale!r}")
        if not (math.isfinite(ramp_s) and ramp_s >= 0):
            raise CCDMPError(f"amplitude ramp time must be finite and >= 0, got {ramp_s!r}")
        reach = self.pattern_reach() * scale
        if reach > MAX_PATTERN_REACH_M:
            raise CCDMPError(f"amplitude scale {scale:g} would draw the periodic pattern {reach:.2f} m from its "
                             f"anchor; at most {MAX_PATTERN_REACH_M:g} m (scale <= "
                             f"{MAX_PATTERN_REACH_M / self.pattern_reach():.3g})")
        scale = float(scale)
        now = self.clock.time if t is None else float(t)
        start = self._ramped_amplitude(now)  # where the scale is now: part way along a ramp still running
        self._amplitude_ramp = None
        if self._started and ramp_s > 0 and self.levels[-1].kind == "periodic" and scale != start:
            self._amplitude_ramp = (start, scale, now, now + ramp_s)
        self.amplitude_scale = scale
        self._apply_amplitude(now)

    def natural_duration(self) -> float:
        """
        Return how long the motion lasts (s).

        Its longest discrete level's duration, or three periods of its follower when every level is periodic.
        """
        discrete = [lv.duration for lv in self.levels if lv.kind == "discrete"]
        return max(discrete) if discrete else self.levels[-1].duration * 3

    def pattern_reach(self) -> float:
        """
        Return the periodic follower's farthest point from its anchor (m) at amplitude scale 1.

        0 for a discrete follower (the scale does not apply). From one cycle of its primitive
        (a copy), computed once.
        """
        if self._pattern_reach is None:
            lv = self.levels[-1]
            reach = 0.0
            if lv.kind == "periodic":
                prim = copy.deepcopy(lv.primitive)
                prim.primitive.clear_gain()  # the pattern itself: not an amplitude profile's or a ramp's share of it
                prim.primitive.set_amplitude(1.0)
                prim.start()
                p, _ = prim.rollout_progress(np.linspace(0.0, 1.0, 257))
                reach = float(np.max(np.linalg.norm(p[:, :3] - prim.primitive.attractor[:3], axis=1)))
            self._pattern_reach = reach
        return self._pattern_reach

    def _ramped_amplitude(self, t: float) -> float:
        """Return the amplitude scale in effect at ``t``: a ramp's value while one runs."""
        ramp = self._amplitude_ramp
        if ramp is None:
            return self.amplitude_scale
        a0, a1, t0, t1 = ramp
        return a1 if t >= t1 else a0 + (a1 - a0) * max(t - t0, 0.0) / (t1 - t0)

    def _follower_gain(self, t: float, leader_progress: float) -> float:
        """Return the periodic follower's forcing gain: its amplitude profile, times the ramp's share."""
        lv = self.levels[-1]
        gain = 1.0 if lv.amplitude_profile is None else lv.amplitude_profile(leader_progress)
        ramp = self._amplitude_ramp
        if ramp is not None:
            if t >= ramp[3]:
                self._amplitude_ramp = None  # ramped: the primitive's own amplitude is the scale
            else:
                gain *= self._ramped_amplitude(t) / self.amplitude_scale
        return gain

    def _set_follower_gain(self, t: float, leader_progress: float) -> None:
        lv = self.levels[-1]
        gain = self._follower_gain(t, leader_progress)  # first: it ends a finished ramp, which the test reads
        if lv.amplitude_profile is None and self._amplitude_ramp is None:
            lv.primitive.primitive.clear_gain()  # none: no product per step
        else:
            lv.primitive.primitive.set_gain(gain)

    def _apply_amplitude(self, t: float | None = None):
        lv = self.levels[-1]
        if lv.kind == "periodic":
            # the gain first: the primitive's current forcing sample is refreshed with it (no jump)
            self._set_follower_gain(self.clock.time if t is None else t, self.clock.progress[0])
            lv.primitive.primitive.set_amplitude(self.amplitude_scale)

    def set_clock_source(self, source: str) -> None:
        """
        Drive the canonical clock's leader dimension by elapsed ``"time"`` or by the ``"partner"``.

        ``"partner"`` needs an observed leader with its learned primitive: its phase (periodic) or
        progress (discrete) along that primitive is estimated from the poses given to :meth:`step`.
        Applies from the next :meth:`reset`.
        """
        if source not in CLOCK_SOURCES:
            raise CCDMPError(f"clock source must be one of {', '.join(CLOCK_SOURCES)}, got {source!r}")
        estimator = None
        if source == "partner":
            lv0 = self.levels[0]
            if not lv0.observed:
                raise CCDMPError("clock source 'partner' needs an observed leader; this model's leader is "
                                 "its own primitive (use 'time')")
            if lv0.primitive is None:
                raise CCDMPError("clock source 'partner' needs the leader's learned primitive; this model "
                                 "has none (learn it again, or use 'time')")
            if lv0.kind == "periodic":
                from ccdmp_ros.core.partner_phase import PeriodicPhaseEstimator

                estimator = PeriodicPhaseEstimator(lv0.primitive)
            else:
                from ccdmp_ros.core.partner_progress import DiscreteProgressEstimator

                estimator = DiscreteProgressEstimator(lv0.primitive)
        self.clock_source = source
        self.estimator = estimator
        self._started = False  # the next step or reset starts the estimator too

    def set_leader_goal(self, position: ArrayLike) -> None:
        """Move the leader primitive's goal (discrete) or anchor (periodic) position (3,)."""
        if self.levels[0].primitive is None:
            raise CCDMPError("the leader is an observed agent: it has no goal to move")
        p = np.asarray(position, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise CCDMPError(f"leader goal: expected 3 finite numbers, got {position!r}")
        self.levels[0].primitive.set_goal_position(p)

    def set_local_goal_offset(self, offset: ArrayLike) -> None:
        """
        Place the follower's local goal (a periodic follower's anchor) at its learned one plus ``offset`` (3,).

        In the frame the follower runs in (the leader's, m); a zero offset is the learned goal again.
        """
        d = np.asarray(offset, dtype=float)
        if d.shape != (3,) or not np.all(np.isfinite(d)):
            raise CCDMPError(f"local goal offset: expected 3 finite numbers, got {offset!r}")
        prim = self.levels[-1].primitive
        if self._learned_local_goal is None:
            self._learned_local_goal = prim.goal_pose()[:3].copy()
        prim.set_goal_position(self._learned_local_goal + d)
        self._local_goal = None

    def set_phase_stop(self, factor: float, t: float, whole_clock: bool = False) -> None:
        """
        Phase stopping: hold the follower's canonical clock by ``factor`` in [0, 1] from time ``t`` on.

        The follower's progress (and its primitive's velocity) runs at ``factor`` times its pace; 0 stops
        its local motion where it is while an observed leader's frame still carries it
        (:meth:`ccdmp_ros.core.canonical_clock.CanonicalClock.set_hold`). ``whole_clock`` holds the
        leader's dimension too: a leader the model generates waits as well.
        """
        self.clock.set_hold(factor, t, whole_clock=whole_clock)

    def local_goal_error(self, follower_pose: ArrayLike) -> tuple[float, float] | None:
        """
        Return how far a follower pose (7,) is from the follower's local goal, in the frame it runs in.

        ``(distance m, angle rad)`` in the leader's frame as it was at the last step (the level before,
        for a chain); the angle is 0 for a position-only follower. None for a periodic follower: it
        has no goal. On floats (a control loop asks every tick): ``l = R_f^T (p - p_f)``,
        ``q_l = q_f^* q``, the angle ``2 acos |q_l . q_g|``.
        """
        lv = self.levels[-1]
        if lv.kind != "discrete":
            return None
        goal = self._local_goal
        if goal is None:
            goal = self._local_goal = tuple(lv.primitive.goal_pose().tolist())
        fx, fy, fz, fqx, fqy, fqz, fqw = self._frame_pose if len(self.levels) == 2 else self._level_pose[-2]
        x, y, z, qx, qy, qz, qw = (float(v) for v in follower_pose)
        lx, ly, lz = poses.rotate_scalar(-fqx, -fqy, -fqz, fqw, x - fx, y - fy, z - fz)
        distance = math.sqrt((lx - goal[0]) ** 2 + (ly - goal[1]) ** 2 + (lz - goal[2]) ** 2)
        if self._position_only:
            return distance, 0.0
        n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
        ax, ay, az, aw = quat.mul_scalar(-fqx, -fqy, -fqz, fqw, qx / n, qy / n, qz / n, qw / n)
        dot = abs(ax * goal[3] + ay * goal[4] + az * goal[5] + aw * goal[6])
        return distance, 2.0 * math.acos(min(dot, 1.0))

    # --- running -------------------------------------------------------------------------------
    def reset(self, t0: float, follower_start: ArrayLike | None = None,
              leader_pose: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Start the canonical clock at ``t0`` (s).

        Parameters
        ----------
        t0 : float
            Start time (s).
        follower_start : array (7,), optional
            The follower's global start pose; default: the demonstration's start in the leader's
            frame.
        leader_pose : array (7,), optional
            The leader's current pose; without it the leader primitive starts at its
            demonstrated start (required when there is no leader primitive).

        """
        if not math.isfinite(t0):
            raise CCDMPError(f"reset time must be finite, got {t0!r}")
        self.clock.reset(t0)
        if self.clock.rate_factors[-1] != self.temporal_factor_ratio:
            self.clock.set_rate_factor(len(self.levels) - 1, self.temporal_factor_ratio, t0)
        self._amplitude_ramp = None  # a run starts at its scale
        self._apply_amplitude(t0)
        lv0 = self.levels[0]
        if leader_pose is not None:
            self._level_pose[0] = poses.normalized_scalar(leader_pose, "leader pose")
            self._level_twist[0] = (0.0,) * 6
        elif lv0.primitive is None:
            raise CCDMPError("this CCDMP's leader is an observed agent: reset needs leader_pose")
        else:
            p, tw = lv0.primitive.start()
            self._level_pose[0], self._level_twist[0] = tuple(p.tolist()), tuple(tw.tolist())
        self._obs[0] = self._level_pose[0]
        self._obs_t[0], self._obs_t[1] = float(t0), None
        self.leader_frame.reset(t0, self._level_pose[0])
        self._update_frame(t0)
        if self.estimator is not None:
            self.estimator.reset(float(t0), self._level_pose[0] if leader_pose is not None else None)
        # intermediate levels from their demonstrated starts
        for i in range(1, len(self.levels)):
            prim = self.levels[i].primitive
            if i == len(self.levels) - 1 and follower_start is not None:
                start = poses.normalize_poses(follower_start, "follower start")
                parent = self._frame_pose if i == 1 else self._level_pose[i - 1]
                prim.start(poses.to_frame(np.array(parent), start))
            else:
                prim.start()
            self._compose(i, tuple(prim.pose.tolist()), tuple(prim.twist.tolist()))
        if self._position_only:
            # the start's orientation (composed: the follower start given, or the demonstrated one)
            self._held_orientation = self._level_pose[-1][3:]
            self._hold_orientation()
        self._poses[:] = self._level_pose
        self._twists[:] = self._level_twist
        self._started = True
        return self.pose, self.twist

    def _hold_orientation(self) -> None:
        """Give a position-only follower the orientation it started with (no angular velocity)."""
        p, tw = self._level_pose[-1], self._level_twist[-1]
        self._level_pose[-1] = p[:3] + self._held_orientation
        self._level_twist[-1] = tw[:3] + (0.0, 0.0, 0.0)

    def _update_frame(self, t: float) -> None:
        """Make the first follower's frame from the leader's pose and twist at ``t`` (:attr:`leader_frame`)."""
        if self.leader_frame.is_identity:
            self._frame_pose, self._frame_twist = self._level_pose[0], self._level_twist[0]
        else:
            self._frame_pose, self._frame_twist = self.leader_frame.update(t, self._level_pose[0],
                                                                           self._level_twist[0])

    def _compose(self, i: int, local_pose: tuple[float, ...], local_twist: tuple[float, ...]) -> None:
        """
        Global pose/twist of level ``i`` from level ``i-1``'s and its local ones, on floats (eq. 5).

        Level 1 hangs on the leader's frame (:attr:`leader_frame`), the others on the level before.
        The online step's innermost work, on float tuples (no array is read or written). Its three
        rotations are :func:`ccdmp_ros.core.poses.rotate_scalar` written out: a call per rotation
        is extra work on every step of every level (``benchmarks/bench_core.py`` times the step).
        """
        if i == 1:
            px, py, pz, qx, qy, qz, qw = self._frame_pose
            vx, vy, vz, wx, wy, wz = self._frame_twist
        else:
            px, py, pz, qx, qy, qz, qw = self._level_pose[i - 1]
            vx, vy, vz, wx, wy, wz = self._level_twist[i - 1]
        lx, ly, lz, lqx, lqy, lqz, lqw = local_pose
        ax, ay, az, bx, by, bz = local_twist
        # R l = l + w t + u x t with t = 2 u x l (u, w: the quaternion's vector and scalar parts)
        tx, ty, tz = 2.0 * (qy * lz - qz * ly), 2.0 * (qz * lx - qx * lz), 2.0 * (qx * ly - qy * lx)
        rx = lx + qw * tx + (qy * tz - qz * ty)
        ry = ly + qw * ty + (qz * tx - qx * tz)
        rz = lz + qw * tz + (qx * ty - qy * tx)
        ox, oy, oz, ow = quat.mul_scalar(qx, qy, qz, qw, lqx, lqy, lqz, lqw)
        self._level_pose[i] = (px + rx, py + ry, pz + rz, ox, oy, oz, ow)
        # v = v_p + w_p x (R l) + R v_l,   w = w_p + R w_l
        tx, ty, tz = 2.0 * (qy * az - qz * ay), 2.0 * (qz * ax - qx * az), 2.0 * (qx * ay - qy * ax)
        vlx = ax + qw * tx + (qy * tz - qz * ty)
        vly = ay + qw * ty + (qz * tx - qx * tz)
        vlz = az + qw * tz + (qx * ty - qy * tx)
        tx, ty, tz = 2.0 * (qy * bz - qz * by), 2.0 * (qz * bx - qx * bz), 2.0 * (qx * by - qy * bx)
        wlx = bx + qw * tx + (qy * tz - qz * ty)
        wly = by + qw * ty + (qz * tx - qx * tz)
        wlz = bz + qw * tz + (qx * ty - qy * tx)
        self._level_twist[i] = (vx + (wy * rz - wz * ry) + vlx, vy + (wz * rx - wx * rz) + vly,
                                vz + (wx * ry - wy * rx) + vlz, wx + wlx, wy + wly, wz + wlz)

    def step(self, t: float, leader_pose: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Advance the canonical clock to time ``t`` (s) and return the follower's state.

        Parameters
        ----------
        t : float
            Time in seconds, not before the previous one (elapsed time drives the clock).
        leader_pose : array (7,), optional
            The leader's current global pose (x, y, z, qx, qy, qz, qw); required when the model
            has no leader primitive. Without it the leader primitive generates the leader.

        Returns
        -------
        pose : ndarray (7,)
            The follower's global pose.
        twist : ndarray (6,)
            Its global linear and angular velocity (m/s, rad/s).
            Both are views of preallocated arrays, overwritten by the next step.

        """
        if not self._started:
            self.reset(t, leader_pose=leader_pose)
        clock = self.clock
        if leader_pose is not None:
            # checked first: a refused pose changes nothing (no clock step, no estimate)
            observed = poses.normalized_scalar(leader_pose, "leader pose")
            est = self.estimator
            if est is not None:
                # the partner drives the leader's dimension: its estimated progress along the primitive
                prog = clock.drive(t, est.update(t, observed), est.speed)
            else:
                prog = clock.advance(t)
            self._observe_leader(t, observed)
        elif self.levels[0].primitive is None:
            raise CCDMPError("this CCDMP's leader is an observed agent: step needs leader_pose")
        else:
            prog = clock.advance(t)
            self._level_pose[0], self._level_twist[0] = self.levels[0].primitive.advance_floats(
                prog[0], clock.speed_factors[0])
        self._update_frame(t)
        factors = clock.speed_factors
        levels = self.levels
        last = len(levels) - 1
        for i in range(1, last + 1):
            lv = levels[i]
            if i == last:
                if lv.amplitude_profile is not None or self._amplitude_ramp is not None:
                    self._set_follower_gain(t, prog[0])
            elif lv.amplitude_profile is not None:
                lv.primitive.primitive.set_gain(lv.amplitude_profile(prog[0]))
            p, tw = lv.primitive.advance_floats(prog[i], factors[i])
            self._compose(i, p, tw)
        if self._position_only:
            self._hold_orientation()
        self._poses[-1] = self._level_pose[-1]
        self._twists[-1] = self._level_twist[-1]
        return self.pose, self.twist

    def _observe_leader(self, t: float, pose: tuple[float, ...]) -> None:
        """
        Take the observed leader's pose, and estimate its velocity from the last three distinct poses.

        The derivative at ``t`` of the quadratic through them (exact for a constant acceleration; a backward difference
        would lag half a sample). It amplifies white pose noise about 2.5 times as much as a backward difference. A pose
        equal to the last one is the same observation again (a tracker slower than the control loop) and keeps the
        estimate; no new observation for 2.5 sample intervals (at least :data:`TRACKING_GAP_S`, at most
        :data:`REST_AFTER_S`) means the leader is at rest.
        """
        self._level_pose[0] = pose
        (p1, p2), (t1, t2) = self._obs, self._obs_t
        if pose == p1:
            # no new observation for 2.5 sample intervals (TRACKING_GAP_S to REST_AFTER_S): at rest
            silence = min(max(2.5 * (t1 - t2), TRACKING_GAP_S), REST_AFTER_S) if t2 is not None else None
            if t1 is not None and silence is not None and t - t1 > silence:
                self._level_twist[0] = (0.0,) * 6
            return
        h1 = t - t1
        if h1 <= 1e-9:
            self._obs[0] = pose
            return
        x, y, z, qx, qy, qz, qw = pose
        # rotation vectors of the earlier orientations relative to the current one (world frame)
        r1 = quat.log_relative_scalar(p1[3], p1[4], p1[5], p1[6], qx, qy, qz, qw)
        if t2 is None or t1 - t2 <= 1e-9:
            c0, c1, c2 = 1.0 / h1, -1.0 / h1, 0.0
            r2 = (0.0, 0.0, 0.0)
        else:
            h2 = t1 - t2
            c0 = (2.0 * h1 + h2) / (h1 * (h1 + h2))
            c1 = -(h1 + h2) / (h1 * h2)
            c2 = h1 / (h2 * (h1 + h2))
            r2 = quat.log_relative_scalar(p2[3], p2[4], p2[5], p2[6], qx, qy, qz, qw)
        self._level_twist[0] = (c0 * x + c1 * p1[0] + c2 * p2[0], c0 * y + c1 * p1[1] + c2 * p2[1],
                                c0 * z + c1 * p1[2] + c2 * p2[2],
                                c1 * r1[0] + c2 * r2[0], c1 * r1[1] + c2 * r2[1], c1 * r1[2] + c2 * r2[2])
        self._obs[0], self._obs[1] = pose, p1
        self._obs_t[0], self._obs_t[1] = t, t1

    def pause(self, t: float) -> None:
        """Freeze the canonical clock at time ``t`` (the follower keeps following the leader)."""
        self.clock.pause(t)

    def resume(self, t: float) -> None:
        """Let the canonical clock run again from ``t`` (a partner's estimate picks up from there, no jump)."""
        self.clock.resume(t)
        if self.estimator is not None:
            self.estimator.skip_to(t)

    # --- offline --------------------------------------------------------------------------------
    def _rollout_stepped(self, t, leader_poses, follower_start):
        """
        Roll out through :meth:`step`, sample by sample: a partner-driven clock's estimate is sequential.

        The same arithmetic as a node stepping the model on the same times and poses (identical results).
        """
        self.reset(t[0], follower_start=follower_start, leader_pose=leader_poses[0])
        out = [np.empty((t.size, 7)) for _ in self.levels]
        for k in range(t.size):
            self.step(float(t[k]), leader_poses[k])
            for i, lv_out in enumerate(out):
                lv_out[k] = self._level_pose[i]
        self.reset(t[0], follower_start=follower_start, leader_pose=leader_poses[0])
        return out[-1], out[0], out

    def rollout(self, t: ArrayLike, leader_poses: ArrayLike | None = None, follower_start: ArrayLike | None = None
                ) -> tuple[NDArray[np.float64], NDArray[np.float64], list[NDArray[np.float64]]]:
        """
        Offline trajectory at an even time grid ``t`` (n,) starting with a reset at ``t[0]``.

        Parameters
        ----------
        t : ndarray (n,)
            Times (s), evenly spaced.
        leader_poses : ndarray (n, 7), optional
            The leader's global poses at ``t`` (required for an observed leader); without, the
            leader primitive generates them.
        follower_start : ndarray (7,), optional
            The follower's global start pose, as in :meth:`reset`.

        Returns
        -------
        follower : ndarray (n, 7)
        leader : ndarray (n, 7)
        levels : list of ndarray (n, 7)
            The global pose of every level.

        Uses the linearity of every primitive (:meth:`Primitive.rollout_progress`); the
        composition is vectorised. The online state is left at the start.

        """
        t = np.asarray(t, dtype=float)
        if t.ndim != 1 or t.size < 2:
            raise CCDMPError("rollout: need at least 2 times")
        check_even_grid(t, "rollout: times")
        if leader_poses is not None:
            leader_poses = np.asarray(leader_poses, dtype=float)
            if leader_poses.shape != (t.size, 7):
                raise CCDMPError(f"rollout: leader poses must have shape ({t.size}, 7), got {leader_poses.shape}")
            leader_poses = poses.normalize_poses(leader_poses, "rollout: leader poses")
            if self.estimator is not None:
                return self._rollout_stepped(t, leader_poses, follower_start)
            self.reset(t[0], follower_start=follower_start, leader_pose=leader_poses[0])
        else:
            if self.levels[0].primitive is None:
                raise CCDMPError("rollout: the leader is an observed agent; give its poses")
            self.reset(t[0], follower_start=follower_start)
        # elapsed time on an exactly even grid (t may be seconds since 1970, resolved to ~0.2 us)
        el = np.linspace(0.0, t[-1] - t[0], t.size)
        progress = self.clock.progress_grid(el)
        if leader_poses is None:
            lp, _ = self.levels[0].primitive.rollout_progress(progress[0])
        else:
            lp = leader_poses
        in_world = [lp]  # every level's global poses
        frame = self.leader_frame.frames(el, lp)  # what the first follower hangs on
        for i in range(1, len(self.levels)):
            lv = self.levels[i]
            prim = lv.primitive
            gain = None
            if lv.amplitude_profile is not None:
                # the gain follows the leader's progress sample by sample, as in step()
                gain = lv.amplitude_profile.at(progress[0])
            local, _ = prim.rollout_progress(progress[i], gain=gain)
            in_world.append(poses.compose(frame if i == 1 else in_world[-1], local))
        self.reset(t[0], follower_start=follower_start,
                   leader_pose=None if leader_poses is None else leader_poses[0])
        if self._position_only:
            in_world[-1][:, 3:] = self._held_orientation
        return in_world[-1], in_world[0], in_world
