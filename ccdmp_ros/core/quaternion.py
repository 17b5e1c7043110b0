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
Unit quaternions in ROS order ``(x, y, z, w)``, vectorised over leading axes.

Every function accepts arrays of shape ``(..., 4)`` (quaternions) or ``(..., 3)`` (rotation
vectors, axis times angle in radians) and broadcasts. The ``*_scalar`` helpers at the end work on
plain Python floats and allocate no arrays: the online ``step`` paths use them.

A quaternion is *usable* when its components are finite and its norm ``sqrt(x² + y² + z² + w²)``
is finite and at least :data:`MIN_QUATERNION_NORM`; it is then normalised. This is the one rule
of the package (:mod:`ccdmp_ros.core.poses` applies it to poses): :func:`norm`,
:func:`quaternion_problem` and :func:`unit_scalar` compute the norm with the same arithmetic, so
an array and a float path accept and refuse exactly the same quaternions.
"""
from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core.errors import CCDMPError

__all__ = [
    "IDENTITY", "MIN_QUATERNION_NORM", "QUATERNION_FIELDS",
    "norm", "quaternion_problem", "unit_scalar", "normalize",
    "multiply", "conjugate", "rotate", "to_matrix", "log", "exp", "make_continuous", "slerp",
    "angular_velocity", "rotation_plane", "rotation_in_plane", "rotation_between",
    "mul_scalar", "exp_scalar", "log_scalar", "exp_mul_scalar", "log_relative_scalar",
]

IDENTITY = np.array([0.0, 0.0, 0.0, 1.0])
#: Smallest quaternion norm accepted anywhere (below it the orientation is noise or a zero).
MIN_QUATERNION_NORM = 1e-6
#: Names of a quaternion's components in messages, in order.
QUATERNION_FIELDS = ("qx", "qy", "qz", "qw")


# ---- the usability rule ---------------------------------------------------------------------

def norm(q: ArrayLike) -> NDArray[np.float64]:
    """
    Return the norms (...) of quaternions (..., 4), summed as ``((x² + y²) + z²) + w²``.

    Summed like the scalar helpers (overflow gives ``inf``, a NaN component ``nan``; no warnings).
    """
    q = np.asarray(q, dtype=float)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    with np.errstate(over="ignore", invalid="ignore"):
        return np.sqrt(x * x + y * y + z * z + w * w)


def quaternion_problem(x: float, y: float, z: float, w: float,
                       names: tuple[str, ...] = QUATERNION_FIELDS) -> str | None:
    """
    Why a quaternion is not usable, as the predicate of a one-line sentence, or None.

    ``"contains NaN (in qx)"``, ``"contains Inf (in qw)"``, ``"has a quaternion whose norm
    overflows"`` or ``"has a zero quaternion (norm 5e-07, below 1e-06)"``: the caller puts the
    subject in front (``"pose 3 has a zero quaternion ..."``). Allocation-free.
    """
    for name, v in zip(names, (x, y, z, w)):
        if not math.isfinite(v):
            return f"contains {'NaN' if math.isnan(v) else 'Inf'} (in {name})"
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if n == math.inf:
        return "has a quaternion whose norm overflows"
    if n < MIN_QUATERNION_NORM:
        return f"has a zero quaternion (norm {n:.3g}, below {MIN_QUATERNION_NORM:g})"
    return None


def unit_scalar(x: float, y: float, z: float, w: float) -> tuple[float, float, float, float] | None:
    """Return the quaternion divided by its norm, on floats, or None when it is not usable."""
    n = math.sqrt(x * x + y * y + z * z + w * w)
    if MIN_QUATERNION_NORM <= n < math.inf:  # False for NaN
        k = 1.0 / n
        return x * k, y * k, z * k, w * k
    return None


def normalize(q: ArrayLike, what: str = "quaternion") -> NDArray[np.float64]:
    """
    Return the unit quaternions (..., 4); raise a :class:`CCDMPError` naming the first one not usable.

    The message is ``"<what> <reason>"`` for one quaternion and ``"<what>: quaternion <i>
    <reason>"`` for several (``i`` the flat index), the reason from :func:`quaternion_problem`.
    """
    q = np.asarray(q, dtype=float)
    if q.shape[-1:] != (4,):
        raise CCDMPError(f"{what}: expected 4 components (x, y, z, w), got shape {q.shape}")
    n = norm(q)
    usable = (n >= MIN_QUATERNION_NORM) & (n < math.inf)
    if not np.all(usable):
        i = int(np.argmin(usable.ravel()))
        reason = quaternion_problem(*q.reshape(-1, 4)[i].tolist())
        raise CCDMPError(f"{what} {reason}" if q.ndim == 1 else f"{what}: quaternion {i} {reason}")
    return q / n[..., None]


# ---- vectorised algebra ---------------------------------------------------------------------
def multiply(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``a * b`` (apply ``b`` first, then ``a``)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ax, ay, az, aw = np.moveaxis(a, -1, 0)
    bx, by, bz, bw = np.moveaxis(b, -1, 0)
    return np.stack([
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
        aw * bw - ax * bx - ay * by - az * bz,
    ], axis=-1)


def conjugate(q: ArrayLike) -> NDArray[np.float64]:
    """Inverse of a unit quaternion."""
    q = np.array(q, dtype=float)
    q[..., :3] *= -1.0
    return q


def rotate(q: ArrayLike, v: ArrayLike) -> NDArray[np.float64]:
    """Rotate vectors ``v`` (..., 3) by unit quaternions ``q`` (..., 4)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    u = q[..., :3]
    w = q[..., 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def to_matrix(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrices (..., 3, 3) of unit quaternions."""
    q = np.asarray(q, dtype=float)
    x, y, z, w = np.moveaxis(q, -1, 0)
    return np.stack([
        np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)], -1),
        np.stack([2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)], -1),
        np.stack([2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)], -1),
    ], -2)


def log(q: ArrayLike) -> NDArray[np.float64]:
    """
    Rotation vector (axis * angle) of unit quaternions, angle in [0, pi].

    The double cover is resolved by taking the shortest rotation (``w >= 0``).
    """
    q = np.asarray(q, dtype=float)
    q = np.where(q[..., 3:4] < 0.0, -q, q)
    v = q[..., :3]
    s = np.linalg.norm(v, axis=-1, keepdims=True)
    angle = 2.0 * np.arctan2(s, q[..., 3:4])
    # angle / sin(angle / 2) -> 2 as s -> 0
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(s > 1e-12, angle / np.where(s > 1e-12, s, 1.0), 2.0)
    return k * v


def exp(r: ArrayLike) -> NDArray[np.float64]:
    """Return the unit quaternions of rotation vectors ``r`` (..., 3)."""
    r = np.asarray(r, dtype=float)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    with np.errstate(invalid="ignore", divide="ignore"):
        k = np.where(angle > 1e-12, np.sin(half) / np.where(angle > 1e-12, angle, 1.0), 0.5)
    return np.concatenate([k * r, np.cos(half)], axis=-1)


def make_continuous(q: ArrayLike) -> NDArray[np.float64]:
    """Flip signs along axis 0 so that consecutive quaternions are in the same hemisphere."""
    q = np.array(q, dtype=float)
    dots = np.sum(q[1:] * q[:-1], axis=-1)
    flips = np.cumprod(np.where(dots < 0.0, -1.0, 1.0))
    q[1:] *= flips[:, None]
    return q


def slerp(t_new: ArrayLike, t: NDArray[np.float64], q: ArrayLike) -> NDArray[np.float64]:
    """
    Spherical linear interpolation of a quaternion trajectory ``q(t)`` at times ``t_new``.

    Times outside ``[t[0], t[-1]]`` are clamped to the end samples.
    """
    q = make_continuous(normalize(q))
    t_new = np.clip(np.asarray(t_new, dtype=float), t[0], t[-1])
    i = np.clip(np.searchsorted(t, t_new, side="right") - 1, 0, len(t) - 2)
    dt = t[i + 1] - t[i]
    s = ((t_new - t[i]) / dt)[:, None]
    q0 = q[i]
    rel = log(multiply(conjugate(q0), q[i + 1]))
    return multiply(q0, exp(s * rel))


def angular_velocity(t: NDArray[np.float64], q: ArrayLike) -> NDArray[np.float64]:
    """World-frame angular velocity (N, 3) of a quaternion trajectory by central differences."""
    q = make_continuous(q)
    w = np.zeros((len(t), 3))
    if len(t) < 2:
        return w
    # omega = 2 * log(q_{k+1} q_{k-1}^*) / (t_{k+1} - t_{k-1})
    qa = np.concatenate([q[:1], q[:-2], q[-2:-1]])
    qb = np.concatenate([q[1:2], q[2:], q[-1:]])
    ta = np.concatenate([t[:1], t[:-2], t[-2:-1]])
    tb = np.concatenate([t[1:2], t[2:], t[-1:]])
    return log(multiply(qb, conjugate(qa))) / (tb - ta)[:, None]


def rotation_plane(a: ArrayLike, b: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """
    Return the plane and angle of the minimal rotation turning direction ``a`` onto ``b`` (any d >= 2).

    Returns unit vectors ``u`` (along ``a``) and ``w`` (orthogonal, in the plane of ``a`` and
    ``b``) and the angle ``theta`` in [0, pi], so that the rotation by ``phi`` in that plane is
    ``R(phi) = I + sin(phi) (w u^T - u w^T) + (cos(phi) - 1) (u u^T + w w^T)`` and
    ``R(theta) a`` is along ``b``. For antiparallel vectors the plane is completed with the
    coordinate axis least aligned with ``a`` (a rotation by pi, never a reflection).
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    ua = a / np.linalg.norm(a)
    ub = b / np.linalg.norm(b)
    c = float(np.clip(ua @ ub, -1.0, 1.0))
    w = ub - c * ua
    nw = np.linalg.norm(w)
    if nw < 1e-12:
        if c > 0:
            return ua, np.zeros_like(ua), 0.0
        e = np.zeros(a.size)
        e[int(np.argmin(np.abs(ua)))] = 1.0
        w = e - (e @ ua) * ua
        nw = np.linalg.norm(w)
    return ua, w / nw, math.acos(c)


def rotation_in_plane(u: NDArray[np.float64], w: NDArray[np.float64], phi: float) -> NDArray[np.float64]:
    """Return the rotation matrix by ``phi`` in the plane of unit vectors ``u``, ``w`` (see :func:`rotation_plane`)."""
    return (np.eye(u.size) + math.sin(phi) * (np.outer(w, u) - np.outer(u, w))
            + (math.cos(phi) - 1.0) * (np.outer(u, u) + np.outer(w, w)))


def rotation_between(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """
    Minimal rotation matrix (d, d) that turns direction ``a`` onto direction ``b`` (any d >= 1).

    The rotation acts in the plane spanned by ``a`` and ``b`` and leaves its orthogonal
    complement fixed (:func:`rotation_plane`).
    """
    a = np.asarray(a, dtype=float)
    if a.size == 1:
        return np.array([[1.0 if float(a[0]) * float(np.asarray(b).ravel()[0]) > 0 else -1.0]])
    u, w, theta = rotation_plane(a, b)
    return rotation_in_plane(u, w, theta)


# ---- scalar helpers for the online step (Python floats, no array allocation) -------------

def mul_scalar(ax: float, ay: float, az: float, aw: float,
               bx: float, by: float, bz: float, bw: float) -> tuple[float, float, float, float]:
    """Hamilton product on floats; returns a 4-tuple (x, y, z, w)."""
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def exp_scalar(rx: float, ry: float, rz: float) -> tuple[float, float, float, float]:
    """Quaternion of a rotation vector, on floats."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        return 0.5 * rx, 0.5 * ry, 0.5 * rz, 1.0
    k = math.sin(0.5 * angle) / angle
    return k * rx, k * ry, k * rz, math.cos(0.5 * angle)


def log_scalar(x: float, y: float, z: float, w: float) -> tuple[float, float, float]:
    """Rotation vector of a unit quaternion, on floats (shortest rotation)."""
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z


def exp_mul_scalar(rx: float, ry: float, rz: float,
                   bx: float, by: float, bz: float, bw: float) -> tuple[float, float, float, float]:
    """``exp(r) b`` on floats: :func:`exp_scalar` then :func:`mul_scalar`, in one call (the online step's)."""
    angle = math.sqrt(rx * rx + ry * ry + rz * rz)
    if angle < 1e-12:
        ax, ay, az, aw = 0.5 * rx, 0.5 * ry, 0.5 * rz, 1.0
    else:
        k = math.sin(0.5 * angle) / angle
        ax, ay, az, aw = k * rx, k * ry, k * rz, math.cos(0.5 * angle)
    return (aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
            aw * bw - ax * bx - ay * by - az * bz)


def log_relative_scalar(ax: float, ay: float, az: float, aw: float,
                        bx: float, by: float, bz: float, bw: float) -> tuple[float, float, float]:
    """
    Rotation vector of ``a b*`` (from unit ``b`` to unit ``a``, world frame) on floats.

    :func:`log_scalar` of :func:`mul_scalar` with the conjugate, in one call (the online step's).
    """
    bx, by, bz = -bx, -by, -bz
    x = aw * bx + ax * bw + ay * bz - az * by
    y = aw * by - ax * bz + ay * bw + az * bx
    z = aw * bz + ax * by - ay * bx + az * bw
    w = aw * bw - ax * bx - ay * by - az * bz
    if w < 0.0:
        x, y, z, w = -x, -y, -z, -w
    s = math.sqrt(x * x + y * y + z * z)
    if s < 1e-12:
        return 2.0 * x, 2.0 * y, 2.0 * z
    k = 2.0 * math.atan2(s, w) / s
    return k * x, k * y, k * z
