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
Conversions between ROS 2 messages and numpy arrays.

This package is the only place in ccdmp_ros that reads or writes the fields of
``geometry_msgs``, ``std_msgs``, ``nav_msgs``, ``diagnostic_msgs`` and ``builtin_interfaces``
messages. Everything
else works on plain numpy arrays:

* a pose is a float64 array of shape (7,): ``x, y, z, qx, qy, qz, qw``; the
  quaternion is in ROS order (x, y, z, w);
* a time stamp is a float in seconds.

Quaternions are normalised on the way in (message -> array) when they are
usable, and passed through as received otherwise, so that :func:`check_pose`
refuses them with the reason every other reader gives
(:mod:`ccdmp_ros.core.poses`). On the way out (array -> message) the values
are written as given, so that what a node computes is what it publishes.

The message classes are imported lazily, so importing this module costs
nothing when no ROS message is touched; the functions work with any object
that has the fields of the ROS message (duck typing), including the message
classes of ``rosbags``.
"""

from __future__ import annotations

import array
import math

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import pose_problem
from ccdmp_ros.core.quaternion import unit_scalar

__all__ = [
    "Float64ArrayEncoder",
    "PoseStampedEncoder",
    "TwistStampedEncoder",
    "diagnostic_array",
    "poses_to_path",
    "text_message",
    "accept_pose_stamped",
    "accept_pose_stamped_in",
    "decode_pose_stamped",
    "check_pose",
    "pose_refusal",
    "fill_float64_multi_array",
    "fill_pose_stamped",
    "pose_stamped_to_array",
    "pose_to_pose_stamped",
    "seconds_to_stamp",
    "stamp_to_seconds",
]

_INT32_MIN = -(2**31)
_INT32_MAX = 2**31 - 1


def stamp_to_seconds(stamp) -> float:
    """
    Convert a ``builtin_interfaces/msg/Time`` (or ``Duration``) to seconds.

    Parameters
    ----------
    stamp : builtin_interfaces.msg.Time or rclpy.time.Time
        Anything with ``sec`` and ``nanosec`` fields, or an ``rclpy`` time
        object with a ``nanoseconds`` attribute.

    Returns
    -------
    float
        ``sec + nanosec * 1e-9``.

    """
    if hasattr(stamp, "sec"):
        return stamp.sec + stamp.nanosec * 1e-9
    return stamp.nanoseconds * 1e-9


def seconds_to_stamp(s: float, out=None):
    """
    Convert seconds to a ``builtin_interfaces/msg/Time``.

    Parameters
    ----------
    s : float
        Time in seconds. Must be finite and fit into a signed 32-bit ``sec``.
    out : builtin_interfaces.msg.Time, optional
        Message to fill in place (no allocation). A new one is made if None.

    Returns
    -------
    builtin_interfaces.msg.Time
        ``out`` (or the new message), with ``0 <= nanosec < 1e9`` and
        ``sec = floor(s)``, so negative times are represented as ROS does.

    Raises
    ------
    CCDMPError
        If ``s`` is NaN, infinite or out of the int32 range of ``sec``.

    """
    s = float(s)
    if not math.isfinite(s):
        raise CCDMPError(f"time stamp {s!r} is not finite")
    sec = math.floor(s)
    nanosec = int(round((s - sec) * 1e9))
    if nanosec >= 1_000_000_000:
        sec += 1
        nanosec -= 1_000_000_000
    if sec < _INT32_MIN or sec > _INT32_MAX:
        raise CCDMPError(f"time stamp {s!r} s does not fit into a ROS time (int32 seconds)")
    if out is None:
        from builtin_interfaces.msg import Time

        out = Time()
    out.sec = sec
    out.nanosec = nanosec
    return out


def pose_stamped_to_array(msg, out=None):
    """
    Read a ``geometry_msgs/msg/PoseStamped`` into a pose array.

    Parameters
    ----------
    msg : geometry_msgs.msg.PoseStamped
        The message. A plain ``geometry_msgs/msg/Pose`` is accepted too (its
        stamp is then 0.0).
    out : numpy.ndarray, optional
        Float64 array of shape (7,) to fill in place (no allocation).

    Returns
    -------
    stamp_s : float
        Header stamp in seconds.
    pose : numpy.ndarray
        Shape (7,): ``x, y, z, qx, qy, qz, qw``. The quaternion is
        normalised when it is usable
        (:func:`ccdmp_ros.core.quaternion.unit_scalar`); otherwise it is
        returned as received, so that :func:`check_pose` reports it. NaN and
        Inf are passed through unchanged.

    """
    if hasattr(msg, "header"):
        stamp_s = stamp_to_seconds(msg.header.stamp)
        p = msg.pose
    else:
        stamp_s = 0.0
        p = msg
    if out is None:
        out = np.empty(7)
    pos = p.position
    q = p.orientation
    qx, qy, qz, qw = q.x, q.y, q.z, q.w
    out[0] = pos.x
    out[1] = pos.y
    out[2] = pos.z
    unit = unit_scalar(qx, qy, qz, qw)
    if unit is not None:
        qx, qy, qz, qw = unit
    out[3] = qx
    out[4] = qy
    out[5] = qz
    out[6] = qw
    return stamp_s, out


def fill_pose_stamped(msg, pose, stamp_s: float, frame_id: str) -> None:
    """
    Write a pose array into a ``geometry_msgs/msg/PoseStamped`` in place.

    Allocation-free (no numpy arrays are made); meant for 1 kHz loops that
    reuse one message.

    Parameters
    ----------
    msg : geometry_msgs.msg.PoseStamped
        Message to overwrite.
    pose : array_like
        Shape (7,): ``x, y, z, qx, qy, qz, qw``, written as given.
    stamp_s : float
        Header stamp in seconds.
    frame_id : str
        Header frame id.

    Raises
    ------
    CCDMPError
        If ``stamp_s`` is not a representable ROS time.

    """
    header = msg.header
    seconds_to_stamp(stamp_s, out=header.stamp)
    if header.frame_id != frame_id:
        header.frame_id = frame_id
    p = msg.pose
    pos = p.position
    pos.x = float(pose[0])
    pos.y = float(pose[1])
    pos.z = float(pose[2])
    q = p.orientation
    q.x = float(pose[3])
    q.y = float(pose[4])
    q.z = float(pose[5])
    q.w = float(pose[6])


def pose_to_pose_stamped(pose, stamp_s: float, frame_id: str):
    """
    Make a new ``geometry_msgs/msg/PoseStamped`` from a pose array.

    Parameters
    ----------
    pose : array_like
        Shape (7,): ``x, y, z, qx, qy, qz, qw``.
    stamp_s : float
        Header stamp in seconds.
    frame_id : str
        Header frame id.

    Returns
    -------
    geometry_msgs.msg.PoseStamped
        The new message.

    Raises
    ------
    CCDMPError
        If ``pose`` does not have shape (7,) or the stamp is not representable.

    """
    from geometry_msgs.msg import PoseStamped

    arr = np.asarray(pose, dtype=float)
    if arr.shape != (7,):
        raise CCDMPError(f"pose has shape {arr.shape}, expected (7,)")
    msg = PoseStamped()
    fill_pose_stamped(msg, arr, stamp_s, frame_id)
    return msg


def check_pose(pose) -> str | None:
    """
    Tell why a pose must be refused, if it must.

    Parameters
    ----------
    pose : array_like
        Expected shape (7,): ``x, y, z, qx, qy, qz, qw``.

    Returns
    -------
    str or None
        A one-line reason (wrong shape, not numbers, or ``"pose "`` and the
        reason of :func:`ccdmp_ros.core.poses.pose_problem`: NaN or Inf, a
        zero quaternion, a quaternion whose norm overflows, a coordinate
        beyond :data:`ccdmp_ros.core.poses.MAX_POSITION_M`), or None when the
        pose is usable.

    """
    shape = getattr(pose, "shape", None)
    if shape is None:
        try:
            pose = np.asarray(pose, dtype=float)
        except (TypeError, ValueError):
            return "pose is not a numeric array"
        shape = pose.shape
    if shape != (7,):
        return f"pose has shape {tuple(shape)}, expected (7,)"
    try:
        vals = [float(v) for v in pose]
    except (TypeError, ValueError):
        return "pose is not a numeric array"
    problem = pose_problem(vals)
    return None if problem is None else f"pose {problem}"


def pose_refusal(pose):
    """
    Tell why a received pose is dropped, as ``(kind, reason)``, or ``(None, None)`` when it is usable.

    Parameters
    ----------
    pose : array_like
        Shape (7,), as read by :func:`pose_stamped_to_array` or :func:`decode_pose_stamped`.

    Returns
    -------
    kind : str or None
        ``non_finite`` (NaN, Inf, not numbers), ``zero_quaternion`` or ``out_of_range`` (a
        quaternion whose norm overflows, a coordinate beyond
        :data:`ccdmp_ros.core.poses.MAX_POSITION_M`): the nodes count drops by kind.
    reason : str or None
        The one-line reason of :func:`check_pose`.

    """
    reason = check_pose(pose)
    if reason is None:
        return None, None
    if "zero quaternion" in reason:
        return "zero_quaternion", reason
    if "overflows" in reason or "beyond" in reason:
        return "out_of_range", reason
    return "non_finite", reason


def fill_float64_multi_array(msg, values, label: str | None = None) -> None:
    """
    Write values into a ``std_msgs/msg/Float64MultiArray`` in place.

    When the message already holds as many values, they are overwritten one
    by one (no allocation); otherwise the data array is replaced.

    Parameters
    ----------
    msg : std_msgs.msg.Float64MultiArray
        Message to fill.
    values : array_like
        1-D values.
    label : str, optional
        If given, the layout gets one dimension with this label, the size and
        the stride of ``values`` (set only when it changes).

    """
    n = len(values)
    data = msg.data
    if isinstance(data, array.array) and len(data) == n:
        for i in range(n):
            data[i] = float(values[i])
    else:
        msg.data = array.array("d", (float(v) for v in values))
    if label is not None:
        dims = msg.layout.dim
        if len(dims) != 1 or dims[0].label != label or dims[0].size != n:
            from std_msgs.msg import MultiArrayDimension

            msg.layout.dim = [MultiArrayDimension(label=label, size=n, stride=n)]
            msg.layout.data_offset = 0


def poses_to_path(poses, stamp_s: float, frame_id: str, dt: float = 0.0):
    """
    Return a ``nav_msgs/msg/Path`` of ``poses`` (n, 7) in ``frame_id``.

    The path's stamp is ``stamp_s``; pose ``i`` is stamped ``stamp_s + i * dt`` (when it is
    planned to be reached), as RViz and planners read a path.
    """
    from nav_msgs.msg import Path

    path = Path()
    seconds_to_stamp(stamp_s, path.header.stamp)
    path.header.frame_id = frame_id
    path.poses = [pose_to_pose_stamped(p, stamp_s + i * dt, frame_id) for i, p in enumerate(np.asarray(poses))]
    return path


#: ``diagnostic_msgs/msg/DiagnosticStatus`` levels by name.
DIAGNOSTIC_LEVELS = {"ok": 0, "warn": 1, "error": 2, "stale": 3}


def diagnostic_array(stamp_s: float, statuses):
    """
    Return a ``diagnostic_msgs/msg/DiagnosticArray`` stamped ``stamp_s``.

    Parameters
    ----------
    stamp_s : float
        Stamp (s).
    statuses : iterable of (level, name, message, hardware_id, values)
        ``level`` one of ``ok``, ``warn``, ``error``, ``stale``; ``values`` a dict whose items
        become the status's key/value pairs (values written with ``str``; floats with ``%g``).

    """
    from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

    msg = DiagnosticArray()
    seconds_to_stamp(stamp_s, msg.header.stamp)
    for level, name, message, hardware_id, values in statuses:
        status = DiagnosticStatus(level=bytes([DIAGNOSTIC_LEVELS[level]]), name=name, message=message,
                                  hardware_id=hardware_id)
        status.values = [KeyValue(key=str(k), value=(f"{v:g}" if isinstance(v, float) else str(v)))
                         for k, v in values.items()]
        msg.status.append(status)
    return msg


def text_message(text: str):
    """Return a ``std_msgs/msg/String`` holding ``text``."""
    from std_msgs.msg import String

    return String(data=str(text))


# serialized messages for the high-rate streams (see msg_adapters.cdr)
from msg_adapters.cdr import (accept_pose_stamped, accept_pose_stamped_in, decode_pose_stamped,  # noqa: E402
                              Float64ArrayEncoder, PoseStampedEncoder, TwistStampedEncoder)
