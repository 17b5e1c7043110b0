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
A pose primitive: position and orientation in one linear DMP of six dimensions.

The paper's leader DMP encodes six dimensions, three for the position and three for the
orientation (Eq. 7). The orientation dimensions here are the rotation vector of the orientation
relative to a reference quaternion ``q_ref`` (the goal of a discrete primitive, the mean of a
periodic one)::

    r = log(q * q_ref^-1),      q = exp(r) * q_ref

Driving ``r`` with Eq. 1 towards ``0`` is the log-map orientation DMP of Koutras and Doulgeri
(2020): the quaternion is always obtained through the exponential map, so it stays exactly on the
unit sphere; the system stays linear, so it keeps the exact integration and the filter rollout;
and it converges to ``q_ref`` along the demonstrated turn.

The rotation vectors of a demonstration are *unwrapped* (:func:`unwrap_rotation_vectors`): the log
map alone returns angles in [0, pi], so a partner or a turntable that turns by 270 degrees would be
learned as a 90-degree turn the other way. Made continuous sample by sample, ``r`` may exceed pi
(``exp`` is periodic), and a turn of any size is reproduced; a new start orientation is read on the
branch nearest the demonstrated start (:meth:`PosePrimitive.state_from_pose`).

A discrete pose primitive scales its position with its ``scaling`` mode and its orientation by the
ratio of rotation angles (``"uniform"``, see :mod:`ccdmp_ros.core.discrete_dmp`); the amplitude of a
periodic one acts on the position only.
"""
from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.periodic_dmp import PeriodicDMP
from ccdmp_ros.core.poses import normalize_poses

__all__ = ["PosePrimitive", "POSITION", "ORIENTATION", "POSE_FLOORS", "MAX_TURN_DEG", "TWO_PI", "mean_quaternion",
           "unwrap_rotation_vectors", "largest_turn_deg", "nearest_branch", "poses_to_state", "states_to_poses",
           "angular_velocity_of", "angular_velocities", "check_closed_cycle"]

POSITION = slice(0, 3)
ORIENTATION = slice(3, 6)
#: Start->goal distances (m, rad) under which a discrete pose primitive keeps S = I: a motion
#: smaller than tracking noise has no direction to scale by.
POSE_FLOORS = (1e-3, math.radians(1.0))
TWO_PI = 2.0 * math.pi


def mean_quaternion(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Average orientation of unit quaternions (n, 4): the principal eigenvector of sum q q^T."""
    M = q.T @ q
    w, v = np.linalg.eigh(M)
    m = v[:, -1]
    return m if m[3] >= 0 else -m


#: Largest turn a pose primitive represents (degrees from its reference orientation): the
#: rotation vector is singular at a full turn, where a small rotation about another axis has no
#: nearby representation, so a noisy demonstration through 360 degrees cannot be made continuous.
MAX_TURN_DEG = 330.0


def unwrap_rotation_vectors(r: ArrayLike, anchor: int = 0) -> NDArray[np.float64]:
    """
    Continuous rotation vectors (n, 3) of a trajectory given by principal ones ``r`` (n, 3).

    ``r`` and ``r + 2 pi k r/|r|`` are the same rotation. Going away from sample ``anchor`` (which
    keeps its principal value: the goal, or the sample nearest the mean) the axis is made
    continuous in sign (carried across zero rotations) and the signed angle is unwrapped by 2 pi,
    so a turn through pi continues past it instead of jumping to the other side.
    """
    r = np.asarray(r, dtype=float)
    n = r.shape[0]
    if n < 2:
        return r.copy()
    anchor = anchor % n
    out = np.empty_like(r)
    for idx in (np.arange(anchor, n), np.arange(anchor, -1, -1)):
        out[idx] = _unwrap_signed(r[idx])
    return out


def _unwrap_signed(r: NDArray[np.float64]) -> NDArray[np.float64]:
    angle = np.linalg.norm(r, axis=1)
    defined = angle > 1e-9
    if not np.any(defined):
        return r.copy()
    axis = r / np.where(defined, angle, 1.0)[:, None]
    # a zero rotation has no axis: carry the neighbouring one across it
    last = np.maximum.accumulate(np.where(defined, np.arange(r.shape[0]), 0))
    last[:int(np.argmax(defined))] = int(np.argmax(defined))
    axis = axis[last]
    flips = np.cumprod(np.where(np.einsum("ij,ij->i", axis[1:], axis[:-1]) < 0.0, -1.0, 1.0))
    axis[1:] *= flips[:, None]
    signed = angle.copy()
    signed[1:] *= flips
    return np.unwrap(signed, period=TWO_PI)[:, None] * axis


def largest_turn_deg(r: NDArray[np.float64]) -> float:
    """Return the largest rotation angle (degrees) of rotation vectors ``r`` (n, 3)."""
    return float(np.degrees(np.linalg.norm(r, axis=1).max(initial=0.0)))


def nearest_branch(r: ArrayLike, demo_start: NDArray[np.float64]) -> NDArray[np.float64]:
    """
    Return the rotation vector equivalent to ``r`` (3,) (``r + 2 pi k r/|r|``) closest to the demonstrated turn.

    The demonstrated turn is the segment from 0 (the goal) to ``demo_start`` (3,) in
    rotation-vector space: a start on the demonstrated turn continues it (270 degrees stay 270), a
    start at the goal is 0 (not a full turn), and where the demonstration turned little this is the
    shortest rotation.
    """
    r = np.asarray(r, dtype=float)
    a = float(np.linalg.norm(r))
    if a < 1e-12:
        return r.copy()
    axis = r / a
    L = float(np.linalg.norm(demo_start))
    u = demo_start / L if L > 1e-12 else np.zeros(3)
    best, best_d = r, math.inf
    for k in range(-2, 3):
        c = (a + TWO_PI * k) * axis
        d = float(np.linalg.norm(c - min(max(float(c @ u), 0.0), L) * u))
        if d < best_d - 1e-12:
            best, best_d = c, d
    return best


def poses_to_state(poses: NDArray[np.float64], q_ref: NDArray[np.float64],
                   anchor: int | None = None) -> NDArray[np.float64]:
    """
    Return the six-dimensional states ``[p, log(q q_ref^-1)]`` (n, 6) of poses (n, 7).

    The rotation vectors are unwrapped from sample ``anchor`` (default: the one closest to ``q_ref``).
    """
    r = quat.log(quat.multiply(poses[:, 3:], quat.conjugate(q_ref)))
    if anchor is None:
        anchor = int(np.argmin(np.linalg.norm(r, axis=1)))
    r = unwrap_rotation_vectors(r, anchor)
    turn = largest_turn_deg(r)
    if turn > MAX_TURN_DEG:
        raise CCDMPError(f"the orientation turns by {turn:.0f} degrees from its reference; a pose primitive "
                         f"represents turns of up to {MAX_TURN_DEG:.0f} degrees (no full turns)")
    return np.hstack([poses[:, :3], r])


def states_to_poses(y: NDArray[np.float64], q_ref: NDArray[np.float64]) -> NDArray[np.float64]:
    """Poses (n, 7) of states (n, 6)."""
    return np.hstack([y[:, :3], quat.multiply(quat.exp(y[:, 3:]), q_ref)])


def angular_velocity_of(r: Sequence[float], dr: Sequence[float]) -> tuple[float, float, float]:
    """
    World angular velocity of ``q = exp(r) q_ref`` given ``dr/dt``: ``J_l(r) dr``, on floats.

    ``J_l(r) = I + (1 - cos a)/a^2 [r]x + (a - sin a)/a^3 [r]x^2`` is the left Jacobian of SO(3).
    """
    return _angular_velocity(*r, *dr)


def _angular_velocity(rx: float, ry: float, rz: float, ax: float, ay: float, az: float) -> tuple[float, float, float]:
    """:func:`angular_velocity_of` on six floats (the online step's form)."""
    a2 = rx * rx + ry * ry + rz * rz
    if a2 < 1e-12:
        c1, c2 = 0.5, 1.0 / 6.0
    else:
        a = math.sqrt(a2)
        c1 = (1.0 - math.cos(a)) / a2
        c2 = (a - math.sin(a)) / (a2 * a)
    # r x dr and r x (r x dr)
    cx, cy, cz = ry * az - rz * ay, rz * ax - rx * az, rx * ay - ry * ax
    ccx, ccy, ccz = ry * cz - rz * cy, rz * cx - rx * cz, rx * cy - ry * cx
    return ax + c1 * cx + c2 * ccx, ay + c1 * cy + c2 * ccy, az + c1 * cz + c2 * ccz


def angular_velocities(r: NDArray[np.float64], dr: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`angular_velocity_of` of many samples at once: ``r``, ``dr`` (n, 3) -> (n, 3), vectorised."""
    a2 = np.einsum("ij,ij->i", r, r)
    small = a2 < 1e-12
    a = np.sqrt(np.where(small, 1.0, a2))
    c1 = np.where(small, 0.5, (1.0 - np.cos(a)) / np.where(small, 1.0, a2))
    c2 = np.where(small, 1.0 / 6.0, (a - np.sin(a)) / (np.where(small, 1.0, a2) * a))
    c = np.cross(r, dr)
    return dr + c1[:, None] * c + c2[:, None] * np.cross(r, c)


def check_closed_cycle(r: NDArray[np.float64]) -> None:
    """
    Refuse one period of rotation vectors (m, 3) whose orientation does not come back.

    A partner that keeps turning (a turntable) has no periodic orientation pattern to learn.
    """
    gap = float(np.linalg.norm(r[-1] - r[0]))
    step = float(np.max(np.linalg.norm(np.diff(r, axis=0), axis=1), initial=0.0))
    if gap > max(0.5, 4.0 * step):
        raise CCDMPError(f"periodic demonstration: the orientation turns by {np.degrees(gap):.0f} degrees per cycle "
                         "and does not come back; a periodic primitive needs a pattern that returns to its start")


class PosePrimitive:
    """
    A discrete or periodic primitive over poses ``(x, y, z, qx, qy, qz, qw)``.

    Parameters
    ----------
    primitive : DiscreteDMP or PeriodicDMP
        Of dimension 6: position, then the rotation vector relative to ``reference``.
    reference : ndarray (4,)
        ``q_ref``, unit quaternion (x, y, z, w).

    """

    def __init__(self, primitive: DiscreteDMP | PeriodicDMP, reference: ArrayLike) -> None:
        if primitive.dim != 6:
            raise CCDMPError(f"pose primitive: expected a 6-dimensional primitive, got {primitive.dim}")
        self.primitive = primitive
        self.reference = quat.normalize(reference, "reference orientation")
        self._ref = tuple(self.reference.tolist())
        self.kind = primitive.kind
        self.pose = np.zeros(7)
        self.twist = np.zeros(6)
        self.pose_from_state(primitive.y, primitive.dy, 1.0)

    @property
    def duration(self) -> float:
        return self.primitive.duration

    # --- conversions, on floats for the online path ---------------------------------------------
    def pose_from_state(self, y: NDArray[np.float64], dy: NDArray[np.float64],
                        rate_factor: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Fill :attr:`pose` and :attr:`twist` (linear, angular; the clock's rate applied); return them."""
        pose, twist = self.floats_from_state(y, dy, rate_factor)
        self.pose[:] = pose
        self.twist[:] = twist
        return self.pose, self.twist

    def floats_from_state(self, y: NDArray[np.float64], dy: NDArray[np.float64],
                          rate_factor: float) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """
        Return the pose (7 floats) and twist (6 floats, the clock's rate applied) of a state.

        ``q = exp(r) q_ref`` and ``w = J_l(r) dr/dt`` on Python floats, not numpy scalars: the
        online step's path, where no array is allocated or written (:meth:`advance_floats`).
        """
        y0, y1, y2, r0, r1, r2 = y.tolist()
        d0, d1, d2, e0, e1, e2 = dy.tolist()
        rx, ry, rz, rw = self._ref
        x, yq, z, w = quat.exp_mul_scalar(r0, r1, r2, rx, ry, rz, rw)
        wx, wy, wz = _angular_velocity(r0, r1, r2, e0, e1, e2)
        k = rate_factor
        return (y0, y1, y2, x, yq, z, w), (d0 * k, d1 * k, d2 * k, wx * k, wy * k, wz * k)

    def state_from_pose(self, pose: ArrayLike) -> NDArray[np.float64]:
        """
        Return the six-dimensional state of a pose (7,).

        Its rotation vector is on the branch nearest the demonstrated start's (so a 270-degree turn
        started again turns 270 degrees).
        """
        pose = normalize_poses(pose, "start pose")
        r = quat.log(quat.multiply(pose[3:], quat.conjugate(self.reference)))
        return np.concatenate([pose[:3], nearest_branch(r, self.primitive.demo_start[3:])])

    # --- running ------------------------------------------------------------------------------------
    def start(self, pose: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Start at progress 0 from ``pose`` (default: the demonstration's start)."""
        y0 = None if pose is None else self.state_from_pose(pose)
        self.primitive.start_from(y0)
        return self.pose_from_state(self.primitive.y, self.primitive.dy, 1.0)

    def advance_to(self, s: float, rate_factor: float = 1.0) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Integrate to progress ``s``; return views ``(pose, twist)`` in the primitive's frame."""
        y, dy = self.primitive.advance_to(s)
        return self.pose_from_state(y, dy, rate_factor)

    def advance_floats(self, s: float, rate_factor: float = 1.0) -> tuple[tuple[float, ...], tuple[float, ...]]:
        """
        Integrate to progress ``s``; return the pose and twist in the primitive's frame as floats.

        :meth:`advance_to` without writing :attr:`pose` and :attr:`twist` (which then keep the
        values of the last :meth:`start` or :meth:`advance_to`): the CCDMP's step composes floats.
        """
        y, dy = self.primitive.advance_to(s)
        return self.floats_from_state(y, dy, rate_factor)

    def rollout_progress(self, s: ArrayLike, rate_factor: float = 1.0,
                         gain: ArrayLike | None = None) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Return offline poses (n, 7) and twists (n, 6) at an even grid of progress ``s``.

        ``gain``: see :meth:`ccdmp_ros.core.primitive.Primitive.rollout_progress`.
        """
        y, dy = self.primitive.rollout_progress(s, gain=gain)
        poses = states_to_poses(y, self.reference)
        twist = np.empty((len(s), 6))
        twist[:, :3] = dy[:, :3] * rate_factor
        twist[:, 3:] = angular_velocities(y[:, 3:], dy[:, 3:]) * rate_factor
        return poses, twist

    def goal_pose(self) -> NDArray[np.float64]:
        """Return the goal (discrete) or anchor (periodic) as a pose (7,) in the primitive's frame."""
        pose, _ = self.floats_from_state(self.primitive.attractor, np.zeros(6), 1.0)
        return np.array(pose)

    def set_goal_position(self, position: ArrayLike) -> None:
        """Move the goal (discrete) or anchor (periodic) position, keeping the orientation goal."""
        p = self.primitive
        g = p.attractor.copy()
        g[:3] = position
        if isinstance(p, DiscreteDMP):
            p.set_goal(g)
        else:
            p.set_anchor(g)

    # --- learning -----------------------------------------------------------------------------------
    @classmethod
    def fit(cls, kind: str, t: NDArray[np.float64], poses: NDArray[np.float64], n_basis: int,
            frequency: float | None = None, smoothing_window: int | None = None, **kwargs) -> PosePrimitive:
        """
        Learn from an evenly sampled pose trajectory (n, 7).

        ``kind`` is ``"discrete"`` (a movement to a goal; a clip may start and end moving: its
        derivatives continue its ends, :func:`~ccdmp_ros.core.trajectory.derivatives`, and the
        fit's smoothness penalty acts on the detail of the ``smoothing_window``,
        :meth:`DiscreteDMP.fit`) or ``"periodic"``: then the samples are exactly one period at
        ``frequency`` Hz (see :func:`ccdmp_ros.core.decomposition.average_period`).
        """
        from ccdmp_ros.core.trajectory import derivatives

        q = quat.make_continuous(poses[:, 3:])
        ref = q[-1] if kind == "discrete" else mean_quaternion(q)
        y = poses_to_state(np.hstack([poses[:, :3], q]), ref, anchor=-1 if kind == "discrete" else None)
        if kind == "periodic":
            check_closed_cycle(y[:, 3:])
        dt = float(t[1] - t[0])
        dy, ddy = derivatives(y, dt, smoothing_window, hold_ends=kind == "discrete", periodic=kind == "periodic")
        if kind == "discrete":
            kwargs.setdefault("other_scaling", "uniform")
            kwargs.setdefault("floors", POSE_FLOORS)
            kwargs.setdefault("detail_s", (smoothing_window or 0) * dt)
            prim = DiscreteDMP.fit(t, y, dy, ddy, n_basis=n_basis, scaled_rows=POSITION, **kwargs)
        elif kind == "periodic":
            if frequency is None:
                raise CCDMPError("periodic pose primitive: a frequency is needed")
            prim = PeriodicDMP.fit(t, y, dy, ddy, frequency, n_basis=n_basis, amplitude_rows=POSITION, **kwargs)
        else:
            raise CCDMPError(f"unknown primitive kind {kind!r}")
        return cls(prim, ref)
