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
Serialized (CDR) messages for the high-rate streams, without Python message objects.

rclpy turns every received message into a tree of Python objects and every published one back
into C structures: work on every message of a 1 kHz stream that does not depend on the message's
few numbers. The leader, partner and goal streams therefore subscribe with ``raw=True`` and
publish ``bytes``, read and written here with :mod:`struct` into preallocated buffers (the node
benchmark, ``benchmarks/bench_ros.py``, measures the streams). The layout is the DDS XCDR1 encoding that rclpy
produces (``rclpy.serialization``): a 4-byte encapsulation header (``00 01`` little endian,
``00 00`` big endian), then the fields, each aligned to its size counted from the byte after the
header. The tests check every function here against ``rclpy.serialization``.
"""

from __future__ import annotations

import math
import struct

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.quaternion import unit_scalar

__all__ = ["PoseStampedEncoder", "TwistStampedEncoder", "accept_pose_stamped", "decode_pose_stamped",
           "Float64ArrayEncoder"]

_HEAD = {1: struct.Struct("<iII"), 0: struct.Struct(">iII")}   # sec, nanosec, frame_id length
_POSE = {1: struct.Struct("<7d"), 0: struct.Struct(">7d")}
_STAMP_LE = struct.Struct("<iI")
_ENCAPSULATION_LE = b"\x00\x01\x00\x00"


def _aligned(offset: int, size: int) -> int:
    """``offset`` (in the buffer) moved up to a multiple of ``size`` counted from byte 4."""
    return 4 + -(-(offset - 4) // size) * size


def _split_ns(stamp_ns: int):
    sec, nsec = divmod(stamp_ns, 1_000_000_000)
    if not -(2**31) <= sec < 2**31:
        raise CCDMPError(f"stamp {stamp_ns} ns does not fit builtin_interfaces/Time")
    return sec, nsec


def decode_pose_stamped(raw, out):
    """
    Read a serialized ``geometry_msgs/msg/PoseStamped``.

    Parameters
    ----------
    raw : bytes
        The CDR bytes (as a ``raw=True`` subscription delivers them).
    out : numpy.ndarray
        Float64 array (7,) filled with ``x, y, z, qx, qy, qz, qw``; the quaternion is normalised
        when it is usable (:func:`ccdmp_ros.core.quaternion.unit_scalar`; otherwise left as
        received, so that :func:`msg_adapters.check_pose` names the problem), as
        :func:`msg_adapters.pose_stamped_to_array` does.

    Returns
    -------
    stamp_ns : int
        Header stamp in nanoseconds (exact; a float of seconds since 1970 resolves only ~0.2 us).
    frame_id : bytes
        The header's frame id, UTF-8 encoded (compare with ``frame.encode()``).

    Raises
    ------
    CCDMPError
        If the bytes are not a PoseStamped (bad header, truncated).

    """
    n = len(raw)
    if n < 16 or raw[0] != 0 or raw[1] > 1:
        raise CCDMPError("PoseStamped: not a CDR-encoded message (bad encapsulation header)")
    order = raw[1]
    sec, nsec, length = _HEAD[order].unpack_from(raw, 4)
    end = 16 + length
    offset = _aligned(end, 8)
    if length < 1 or offset + 56 > n:
        raise CCDMPError(f"PoseStamped: truncated message ({n} bytes)")
    x, y, z, qx, qy, qz, qw = _POSE[order].unpack_from(raw, offset)
    unit = unit_scalar(qx, qy, qz, qw)
    if unit is not None:
        qx, qy, qz, qw = unit
    out[:] = (x, y, z, qx, qy, qz, qw)
    return sec * 1_000_000_000 + nsec, bytes(raw[16:end - 1])


def accept_pose_stamped(raw, out, frame_id: bytes):
    """
    Decode a serialized PoseStamped into ``out`` and apply the rules every node shares.

    Parameters
    ----------
    raw : bytes
        The serialized (CDR) message.
    out : numpy.ndarray
        Float64 array (7,), filled as by :func:`decode_pose_stamped`.
    frame_id : bytes
        The frame the pose must be in (``world_frame.encode()``).

    Returns
    -------
    stamp_ns : int or None
        The header stamp, or None when the message is refused.
    kind : str or None
        Why it is refused: ``malformed``, ``frame``, or the kind of
        :func:`msg_adapters.pose_refusal` (``non_finite``, ``zero_quaternion``, ``out_of_range``).
    reason : str or None
        A one-line reason.

    """
    stamp_ns, _which, kind, reason = accept_pose_stamped_in(raw, out, (frame_id,))
    return stamp_ns, kind, reason


def accept_pose_stamped_in(raw, out, frame_ids: tuple):
    """
    :func:`accept_pose_stamped` for a pose that may be in one of several frames.

    Returns ``(stamp_ns, which, kind, reason)``: ``which`` is the index in ``frame_ids`` (bytes) of
    the pose's frame, None when it is refused.
    """
    from msg_adapters import pose_refusal

    try:
        stamp_ns, frame = decode_pose_stamped(raw, out)
    except CCDMPError as exc:
        return None, None, "malformed", str(exc)
    if frame not in frame_ids:
        names = " or ".join(repr(f.decode("utf-8", "replace")) for f in dict.fromkeys(frame_ids))
        return None, None, "frame", f"frame_id {frame.decode('utf-8', 'replace')!r} is not {names}"
    kind, reason = pose_refusal(out)
    if kind is not None:
        return None, None, kind, reason
    return stamp_ns, frame_ids.index(frame), None, None


class _StampedEncoder:
    """CDR bytes of a message ``header`` + ``n`` float64 (PoseStamped: 7, TwistStamped: 6), one frame id."""

    _values: struct.Struct

    def __init__(self, frame_id: str):
        fb = frame_id.encode("utf-8")
        self.frame_id = frame_id
        self._offset = _aligned(16 + len(fb) + 1, 8)
        self._buf = bytearray(self._offset + self._values.size)
        self._buf[0:4] = _ENCAPSULATION_LE
        struct.pack_into("<I", self._buf, 12, len(fb) + 1)
        self._buf[16:16 + len(fb)] = fb

    def encode(self, values, stamp_s: float) -> bytes:
        """Return the bytes with ``values`` and the stamp ``stamp_s`` (s)."""
        if not math.isfinite(stamp_s):
            raise CCDMPError(f"stamp {stamp_s!r} s is not a finite time")
        return self.encode_ns(values, int(round(stamp_s * 1e9)))

    def encode_ns(self, values, stamp_ns: int) -> bytes:
        """Return the bytes with ``values`` and the stamp ``stamp_ns`` (integer ns)."""
        _STAMP_LE.pack_into(self._buf, 4, *_split_ns(stamp_ns))
        self._values.pack_into(self._buf, self._offset, *(values.tolist() if hasattr(values, "tolist") else values))
        return bytes(self._buf)


class PoseStampedEncoder(_StampedEncoder):
    """
    Writes ``geometry_msgs/msg/PoseStamped`` CDR bytes for one frame id (little endian).

    The buffer is built once; :meth:`encode` packs the stamp and the pose (7,: x, y, z, qx, qy,
    qz, qw) into it and returns the bytes to hand to ``Publisher.publish``.

    Parameters
    ----------
    frame_id : str

    """

    _values = _POSE[1]


class TwistStampedEncoder(_StampedEncoder):
    """
    Writes ``geometry_msgs/msg/TwistStamped`` CDR bytes for one frame id (little endian).

    As :class:`PoseStampedEncoder`, with the twist (6,: vx, vy, vz, wx, wy, wz in m/s, rad/s).

    Parameters
    ----------
    frame_id : str

    """

    _values = struct.Struct("<6d")


class Float64ArrayEncoder:
    """
    Writes serialized ``std_msgs/msg/Float64MultiArray`` messages of a fixed layout.

    The template message (layout and labels) is serialized once with rclpy; :meth:`encode`
    writes new values over its data.

    Parameters
    ----------
    template : std_msgs.msg.Float64MultiArray
        The message with its layout and ``n`` data values.

    """

    def __init__(self, template):
        from rclpy.serialization import serialize_message

        n = len(template.data)
        sentinel = [1.2345678901234567e-299 * (i + 1) for i in range(n)]
        probe = type(template)()
        probe.layout = template.layout
        probe.data = sentinel
        buf = bytearray(serialize_message(probe))
        self._order = "<" if buf[1] == 1 else ">"
        self._data = struct.Struct(f"{self._order}{n}d")
        offset = bytes(buf).find(self._data.pack(*sentinel))
        if offset < 0:
            raise CCDMPError("Float64MultiArray: could not locate the data in its serialization")
        self._buf = buf
        self._offset = offset
        self.size = n

    def encode(self, values) -> bytes:
        """Bytes of the template message with ``values`` (``size`` numbers) as its data."""
        values = values.tolist() if hasattr(values, "tolist") else values
        self._data.pack_into(self._buf, self._offset, *values)
        return bytes(self._buf)
