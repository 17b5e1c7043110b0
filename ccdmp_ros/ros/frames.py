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
Poses of other frames in the world frame: tf2 where it is installed, static poses everywhere.

The nodes work in ``world_frame``. A goal wanted in the robot's base frame, or a partner pose
published in a camera's frame, needs the pose of that frame in ``world_frame``. On a full ROS 2
install the pose is looked up with tf2 (``tf2_ros`` imports: a buffer and a listener on the node);
on a PyPI-wheel install there is no tf2, and the pose is given statically by a parameter (7
numbers ``x y z qx qy qz qw``). A static pose, where given, wins over tf2: it is what the user
wrote for this node.
"""

from __future__ import annotations

import math

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import IDENTITY, normalized_scalar

__all__ = ["FrameLookup", "parse_static_frame", "tf2_available"]


def tf2_available() -> bool:
    """Return True where ``tf2_ros`` imports (a full ROS 2 install)."""
    try:
        import tf2_ros  # noqa: F401
    except ImportError:
        return False
    return True


def parse_static_frame(entry: str) -> tuple[str, np.ndarray]:
    """
    Read one static frame ``"FRAME x y z qx qy qz qw"`` (the frame's pose in the world frame).

    Returns
    -------
    (str, ndarray (7,))
        The frame id and its pose with a unit quaternion.

    Raises
    ------
    CCDMPError
        Naming what is wrong with the entry.

    """
    parts = str(entry).split()
    if len(parts) != 8:
        raise CCDMPError(f"static frame {entry!r}: expected 'FRAME x y z qx qy qz qw'")
    try:
        values = [float(v) for v in parts[1:]]
    except ValueError as exc:
        raise CCDMPError(f"static frame {entry!r}: the 7 numbers are not all numbers") from exc
    return parts[0], np.array(normalized_scalar(values, f"static frame {parts[0]!r}"))


class FrameLookup:
    """
    Poses of frames in ``world_frame``: static ones first, then tf2 if it is installed.

    Parameters
    ----------
    node : rclpy.node.Node
        Node the tf2 listener (if any) subscribes on.
    world_frame : str
    static : dict[str, array (7,)]
        Poses of frames in ``world_frame``.
    use_tf2 : bool
        Create a tf2 buffer and listener when ``tf2_ros`` imports.

    """

    def __init__(self, node, world_frame: str, static=None, use_tf2: bool = True):
        self.world_frame = world_frame
        self.static = {k: np.asarray(v, dtype=float) for k, v in (static or {}).items()}
        self._buffer = None
        if use_tf2 and tf2_available():
            import tf2_ros

            self._buffer = tf2_ros.Buffer()
            self._listener = tf2_ros.TransformListener(self._buffer, node)

    @property
    def uses_tf2(self) -> bool:
        """Return True when tf2 is looked up for frames without a static pose."""
        return self._buffer is not None

    def pose_of(self, frame: str) -> np.ndarray | None:
        """Return the pose (7,) of ``frame`` in the world frame, or None if it is not known (yet)."""
        if frame == self.world_frame:
            return IDENTITY.copy()
        if frame in self.static:
            return self.static[frame]
        if self._buffer is None:
            return None
        return self._tf2_pose(frame)

    def _tf2_pose(self, frame: str) -> np.ndarray | None:
        import rclpy.time

        try:
            tf = self._buffer.lookup_transform(self.world_frame, frame, rclpy.time.Time())
        except Exception:  # noqa: B902 - tf2 raises several lookup errors: the frame is not known yet
            return None
        t, r = tf.transform.translation, tf.transform.rotation
        pose = np.array([t.x, t.y, t.z, r.x, r.y, r.z, r.w])
        return pose if all(math.isfinite(v) for v in pose) else None
