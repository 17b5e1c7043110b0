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
Poses ``(x, y, z, qx, qy, qz, qw)``: validation, composition and change of frame.

The one pose toolkit of the package: the core, the file readers, the message adapters, the nodes,
the demo and the tests use these functions, so that a pose is accepted or refused the same way,
with the same one-line reason, wherever it comes from (a CSV row, a bag message, a topic, a model
file, an API call).

Positions are in metres, quaternions in ROS order ``(x, y, z, w)``. A pose is usable when its
position's coordinates are finite and at most :data:`MAX_POSITION_M` from the origin, and its
quaternion is usable (:mod:`ccdmp_ros.core.quaternion`: finite, with a finite norm of at least
:data:`MIN_QUATERNION_NORM`); it is then normalised. A reason is the
predicate of a sentence (``"contains NaN (in x)"``, ``"has a zero quaternion (norm 5e-07, below
1e-06)"``) that the caller completes with its subject (``"bag 'b': topic '/a' message 3 ..."``).

The vectorised functions take arrays ``(..., 7)`` and broadcast; the ``*_scalar`` ones work on
Python floats and allocate no arrays (the online step's hot path).
"""
from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.quaternion import MIN_QUATERNION_NORM

__all__ = [
    "MIN_QUATERNION_NORM", "MAX_POSITION_M", "POSE_FIELDS", "IDENTITY",
    "pose_problem", "first_pose_problem", "normalized_scalar", "normalize_quaternions",
    "normalize_poses", "compose", "to_frame", "transform_points", "points_to_frame",
    "angle_between", "rotate_scalar", "FrameChange",
]

#: Names of the seven numbers of a pose, in order.
POSE_FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw")
IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])
_INF = math.inf
#: Largest position coordinate accepted anywhere (m): beyond the Earth's radius (6.4e6 m), so that
#: Earth-centred and UTM world frames work, and small enough that every product and sum the
#: package forms from positions stays finite (a tracker's 1e200 is garbage, not a pose).
MAX_POSITION_M = 1e7

#: Unit quaternions (..., 4), refusing the unusable ones: :func:`ccdmp_ros.core.quaternion.normalize`.
normalize_quaternions = quat.normalize


# ---- validation -------------------------------------------------------------------------------

def pose_problem(values: Sequence[float]) -> str | None:
    """
    Why 7 numbers are not a usable pose (the predicate of a one-line sentence), or None.

    Parameters
    ----------
    values : sequence of 7 float
        ``x, y, z, qx, qy, qz, qw``. Allocation-free on floats.

    """
    x, y, z, qx, qy, qz, qw = values
    for name, v in zip(POSE_FIELDS, (x, y, z)):
        if not math.isfinite(v):
            return f"contains {'NaN' if math.isnan(v) else 'Inf'} (in {name})"
    problem = quat.quaternion_problem(qx, qy, qz, qw)
    if problem is not None:
        return problem
    for name, v in zip(POSE_FIELDS, (x, y, z)):
        if not -MAX_POSITION_M <= v <= MAX_POSITION_M:
            return f"has a position beyond {MAX_POSITION_M:g} m of the origin ({name} = {v:g} m)"
    return None


def first_pose_problem(poses: ArrayLike) -> tuple[int, str] | None:
    """
    Return the first pose of ``poses`` (..., 7) that is not usable, as ``(flat index, reason)``, or None.

    Vectorised; the reason is :func:`pose_problem`'s for that pose, so that an array and a single
    pose are refused with the same words.
    """
    flat = np.asarray(poses, dtype=float).reshape(-1, 7)
    n = quat.norm(flat[:, 3:])
    usable = np.all(np.abs(flat[:, :3]) <= MAX_POSITION_M, axis=1) & (n >= MIN_QUATERNION_NORM) & (n < math.inf)
    if np.all(usable):
        return None
    i = int(np.argmin(usable))
    return i, pose_problem(flat[i].tolist())


def normalized_scalar(values: Sequence[float] | NDArray[np.float64],
                      what: str = "pose") -> tuple[float, float, float, float, float, float, float]:
    """
    Return the pose as 7 floats with a unit quaternion, else raise ``CCDMPError("<what> <reason>")``.

    The scalar hot path (no arrays): used by the online step for an observed leader, so the
    rule of :func:`ccdmp_ros.core.quaternion.unit_scalar` is written out here (no call per step).
    The usual pose passes one norm and three range tests (NaN fails them); only a refused one
    goes through :func:`pose_problem` for its reason.
    """
    try:
        if len(values) != 7:
            raise TypeError(f"{len(values)} values")
        x, y, z, qx, qy, qz, qw = values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]
    except (TypeError, ValueError) as exc:
        raise CCDMPError(f"{what}: expected 7 numbers x, y, z, qx, qy, qz, qw") from exc
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    m = MAX_POSITION_M
    if not (MIN_QUATERNION_NORM <= n < _INF and -m <= x <= m and -m <= y <= m and -m <= z <= m):
        problem = pose_problem((x, y, z, qx, qy, qz, qw))
        if problem is not None:
            raise CCDMPError(f"{what} {problem}")
    k = 1.0 / n
    return x, y, z, qx * k, qy * k, qz * k, qw * k


def normalize_poses(poses: ArrayLike, what: str = "poses") -> NDArray[np.float64]:
    """
    Poses (..., 7) with unit quaternions, or a :class:`CCDMPError` naming the first unusable one.

    The message is ``"<what> <reason>"`` for one pose (7,) and ``"<what>: pose <i> <reason>"`` for
    several (``i`` the flat index), the reason from :func:`pose_problem`.
    """
    p = np.asarray(poses, dtype=float)
    if p.shape[-1:] != (7,):
        raise CCDMPError(f"{what}: expected 7 columns x, y, z, qx, qy, qz, qw, got shape {p.shape}")
    found = first_pose_problem(p)
    if found is not None:
        i, reason = found
        raise CCDMPError(f"{what} {reason}" if p.ndim == 1 else f"{what}: pose {i} {reason}")
    return np.concatenate([p[..., :3], p[..., 3:] / quat.norm(p[..., 3:])[..., None]], axis=-1)


# ---- frames -----------------------------------------------------------------------------------

def transform_points(frame: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """
    Global positions (..., 3) of ``points`` given in the frame whose global pose is ``frame`` (..., 7).

    ``p = p_f + R_f p_l``.
    """
    frame = np.asarray(frame, dtype=float)
    return frame[..., :3] + quat.rotate(frame[..., 3:], points)


def points_to_frame(frame: ArrayLike, points: ArrayLike) -> NDArray[np.float64]:
    """
    Global positions ``points`` (..., 3) in the frame whose global pose is ``frame`` (..., 7).

    ``p_l = R_f^T (p - p_f)``, the inverse of :func:`transform_points`.
    """
    frame = np.asarray(frame, dtype=float)
    return quat.rotate(quat.conjugate(frame[..., 3:]), np.asarray(points, dtype=float) - frame[..., :3])


def compose(frame: ArrayLike, local: ArrayLike) -> NDArray[np.float64]:
    """
    Global poses (..., 7) of ``local`` poses given in the frame whose global pose is ``frame``.

    ``p = p_f + R_f p_l``, ``q = q_f q_l`` (unit quaternions in, unit quaternions out).
    """
    frame = np.asarray(frame, dtype=float)
    local = np.asarray(local, dtype=float)
    return np.concatenate([transform_points(frame, local[..., :3]),
                           quat.multiply(frame[..., 3:], local[..., 3:])], axis=-1)


def to_frame(frame: ArrayLike, pose: ArrayLike) -> NDArray[np.float64]:
    """
    ``pose`` (..., 7) expressed in the frame whose global pose is ``frame``.

    The inverse of :func:`compose`, ``p_l = R_f^T (p - p_f)``, ``q_l = q_f^-1 q``.
    """
    frame = np.asarray(frame, dtype=float)
    pose = np.asarray(pose, dtype=float)
    return np.concatenate([points_to_frame(frame, pose[..., :3]),
                           quat.multiply(quat.conjugate(frame[..., 3:]), pose[..., 3:])], axis=-1)


def angle_between(qa: ArrayLike, qb: ArrayLike) -> NDArray[np.float64]:
    """Rotation angles (rad) between unit quaternions (..., 4), in [0, pi]."""
    rel = quat.multiply(quat.conjugate(np.asarray(qa, dtype=float)), np.asarray(qb, dtype=float))
    return 2.0 * np.arctan2(np.linalg.norm(rel[..., :3], axis=-1), np.abs(rel[..., 3]))


def rotate_scalar(qx: float, qy: float, qz: float, qw: float,
                  vx: float, vy: float, vz: float) -> tuple[float, float, float]:
    """
    Return ``R(q) v``, the vector ``v`` rotated by the unit quaternion ``q``, on floats.

    ``v + w t + u x t`` with ``t = 2 u x v`` (``u``, ``w``: the unit quaternion's vector and scalar parts).
    """
    tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
            vz + qw * tz + (qx * ty - qy * tx))


class FrameChange:
    """
    Poses and velocities of the world frame expressed in another frame, on floats.

    Parameters
    ----------
    frame : array (7,), optional
        The other frame's pose in the world frame (unit quaternion); None: the world frame itself.

    """

    def __init__(self, frame: ArrayLike | None = None) -> None:
        self.set_frame(frame)

    def set_frame(self, frame: ArrayLike | None) -> None:
        """Change the frame's pose in the world frame (None: the identity)."""
        self.identity = frame is None
        f = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0] if frame is None else [float(v) for v in frame]
        # inverse rotation: the conjugate
        self._p = f[:3]
        self._qi = (-f[3], -f[4], -f[5], f[6])

    def _rot(self, vx: float, vy: float, vz: float) -> tuple[float, float, float]:
        qx, qy, qz, qw = self._qi
        tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
        return (vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
                vz + qw * tz + (qx * ty - qy * tx))

    def pose(self, pose: NDArray[np.float64], out: NDArray[np.float64]) -> NDArray[np.float64]:
        """Write ``pose`` (7,), given in the world frame, into ``out`` in this frame; return ``out``."""
        if self.identity:
            out[:] = pose
            return out
        x, y, z, bx, by, bz, bw = pose.tolist()
        p = self._p
        ax, ay, az, aw = self._qi
        out[0:3] = self._rot(x - p[0], y - p[1], z - p[2])
        out[3:7] = (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
                    aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)
        return out

    def twist(self, twist: NDArray[np.float64], out: NDArray[np.float64]) -> NDArray[np.float64]:
        """Write ``twist`` (6,), world-frame components, into ``out`` with this frame's components."""
        if self.identity:
            out[:] = twist
            return out
        vx, vy, vz, wx, wy, wz = twist.tolist()
        out[0:3] = self._rot(vx, vy, vz)
        out[3:6] = self._rot(wx, wy, wz)
        return out
