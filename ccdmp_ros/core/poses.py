"""Poses ``(x, y, z, qx, qy, qz, qw)``: validation, composition and change of frame.

The one pose toolkit of the package: the core, the file readers, the message adapters, the nodes,
the demo and the tests use these functions, so that a pose is accepted or refused the same way
wherever it comes from (a CSV row, a bag message, a topic, a model file, an API call).

Positions are in metres, quaternions in ROS order ``(x, y, z, w)``. A quaternion is usable when
its components are finite and its norm is at least :data:`MIN_QUATERNION_NORM`; it is then
normalised. The vectorised functions take arrays ``(..., 7)`` and broadcast; the ``*_scalar``
ones work on Python floats and allocate no arrays (the online step's hot path).
"""
import math

import numpy as np

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError

#: Smallest quaternion norm accepted anywhere (below it the orientation is noise or a zero).
MIN_QUATERNION_NORM = 1e-6
#: Names of the seven numbers of a pose, in order.
POSE_FIELDS = ("x", "y", "z", "qx", "qy", "qz", "qw")
IDENTITY = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])


def pose_problem(values):
    """Why 7 numbers are not a usable pose (one line), or None. Allocation-free on floats.

    Parameters
    ----------
    values : sequence of 7 float
        ``x, y, z, qx, qy, qz, qw``.
    """
    x, y, z, qx, qy, qz, qw = values
    for name, v in zip(POSE_FIELDS, values):
        if not math.isfinite(v):
            return f"{name} is {v!r}"
    if abs(qx) > 1e150 or abs(qy) > 1e150 or abs(qz) > 1e150 or abs(qw) > 1e150:
        return "quaternion components beyond 1e150"  # their squares would overflow
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    if n < MIN_QUATERNION_NORM:
        return f"quaternion norm {n:.3g} is below {MIN_QUATERNION_NORM:g}"
    return None


def normalized_scalar(values, what="pose"):
    """The pose as 7 floats with a unit quaternion, or a :class:`CCDMPError` naming the problem.

    The scalar hot path (no arrays): used by the online step for an observed leader.
    """
    try:
        if len(values) != 7:
            raise TypeError
        vals = values.tolist() if isinstance(values, np.ndarray) else [float(v) for v in values]
    except (TypeError, ValueError):
        raise CCDMPError(f"{what}: expected 7 numbers x, y, z, qx, qy, qz, qw") from None
    problem = pose_problem(vals)
    if problem is not None:
        raise CCDMPError(f"{what}: {problem}")
    x, y, z, qx, qy, qz, qw = vals
    k = 1.0 / math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    return x, y, z, qx * k, qy * k, qz * k, qw * k


def normalize_quaternions(q, what="quaternion"):
    """Unit quaternions (..., 4); refuse non-finite ones or norms below :data:`MIN_QUATERNION_NORM`
    with a :class:`CCDMPError` naming the first bad index."""
    q = np.asarray(q, dtype=float)
    if q.shape[-1] != 4:
        raise CCDMPError(f"{what}: expected 4 components (x, y, z, w), got shape {q.shape}")
    with np.errstate(over="ignore", invalid="ignore"):
        n = np.linalg.norm(q, axis=-1, keepdims=True)
    bad = ~np.isfinite(n[..., 0]) | (n[..., 0] < MIN_QUATERNION_NORM)
    if np.any(bad):
        idx = int(np.flatnonzero(bad.ravel())[0])
        raise CCDMPError(f"{what}: zero, NaN or Inf quaternion at index {idx}")
    return q / n


def normalize_poses(poses, what="poses"):
    """Poses (..., 7) with unit quaternions, or a :class:`CCDMPError` (NaN/Inf positions too)."""
    p = np.asarray(poses, dtype=float)
    if p.shape[-1] != 7:
        raise CCDMPError(f"{what}: expected 7 columns x, y, z, qx, qy, qz, qw, got shape {p.shape}")
    bad = ~np.all(np.isfinite(p[..., :3]), axis=-1)
    if np.any(bad):
        raise CCDMPError(f"{what}: NaN or Inf position at index {int(np.flatnonzero(bad.ravel())[0])}")
    return np.concatenate([p[..., :3], normalize_quaternions(p[..., 3:], what)], axis=-1)


def compose(frame, local):
    """Global poses (..., 7) of ``local`` poses given in the frame whose global pose is ``frame``:
    ``p = p_f + R_f p_l``, ``q = q_f q_l``."""
    frame = np.asarray(frame, dtype=float)
    local = np.asarray(local, dtype=float)
    return np.concatenate([frame[..., :3] + quat.rotate(frame[..., 3:], local[..., :3]),
                           quat.multiply(frame[..., 3:], local[..., 3:])], axis=-1)


def to_frame(frame, pose):
    """``pose`` (..., 7) expressed in the frame whose global pose is ``frame``: the inverse of
    :func:`compose`, ``p_l = R_f^T (p - p_f)``, ``q_l = q_f^-1 q``."""
    frame = np.asarray(frame, dtype=float)
    pose = np.asarray(pose, dtype=float)
    inv = quat.conjugate(frame[..., 3:])
    return np.concatenate([quat.rotate(inv, pose[..., :3] - frame[..., :3]),
                           quat.multiply(inv, pose[..., 3:])], axis=-1)


def angle_between(qa, qb):
    """Rotation angles (rad) between unit quaternions (..., 4), in [0, pi]."""
    rel = quat.multiply(quat.conjugate(np.asarray(qa, dtype=float)), np.asarray(qb, dtype=float))
    return 2.0 * np.arctan2(np.linalg.norm(rel[..., :3], axis=-1), np.abs(rel[..., 3]))


def rotate_scalar(qx, qy, qz, qw, vx, vy, vz):
    """``R(q) v`` on floats: ``v + w t + u x t`` with ``t = 2 u x v`` (``u``, ``w``: the
    quaternion's vector and scalar parts)."""
    tx, ty, tz = 2.0 * (qy * vz - qz * vy), 2.0 * (qz * vx - qx * vz), 2.0 * (qx * vy - qy * vx)
    return (vx + qw * tx + (qy * tz - qz * ty), vy + qw * ty + (qz * tx - qx * tz),
            vz + qw * tz + (qx * ty - qy * tx))
