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
Listening to and feeding topics from a helper node: :class:`TopicLog`, :class:`PosePublisher`.

Both are made by :class:`ccdmp_ros.ros.session.RosSession` (``session.log``, ``session.poses``,
``session.pose_publisher``) for the tests, the demo and the experiments: a log keeps every
message that arrives with its arrival time, a pose publisher stamps and publishes poses.
:func:`message_to_yaml` writes any message as YAML, field by field (what ``ccdmp topic echo``
prints, as ``ros2 topic echo`` does).
"""

from __future__ import annotations

import threading
import time
from typing import Callable

from geometry_msgs.msg import PoseStamped

from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS

__all__ = ["TopicLog", "PosePublisher", "pose_fields", "pose_fields_with_frame", "message_to_plain",
           "message_to_yaml"]


def pose_fields(msg) -> tuple:
    """``(stamp s, pose (7,))`` of a PoseStamped (the pose is a new array)."""
    from msg_adapters import pose_stamped_to_array

    stamp, pose = pose_stamped_to_array(msg)
    return stamp, pose.copy()


def pose_fields_with_frame(msg) -> tuple:
    """``(stamp s, pose (7,), frame_id)`` of a PoseStamped."""
    return (*pose_fields(msg), msg.header.frame_id)


class TopicLog:
    """
    Every message received on a topic, as ``(arrival, *fields(msg))`` rows.

    Parameters
    ----------
    node : rclpy.node.Node
        The node that subscribes.
    topic : str
    msg_type : type
        Message class.
    fields : callable, optional
        ``fields(msg) -> tuple`` of what to keep (default: ``(msg,)``).
    qos : QoSProfile or int
        Default :data:`~ccdmp_ros.ros.qos.STREAM_SUB_QOS` (matches every publisher).
    clock : callable
        ``clock()`` gives the arrival time (default ``time.monotonic``; pass
        ``lambda: node.get_clock().now().nanoseconds`` for ROS time in ns).

    Notes
    -----
    Rows are appended in the executor's thread and read in any thread: the methods below take a
    lock; ``len(log)``, ``log[i]``, slices and iteration work on a consistent copy.

    """

    def __init__(self, node, topic: str, msg_type, fields: Callable | None = None,
                 qos=STREAM_SUB_QOS, clock: Callable[[], float] = time.monotonic):
        self.topic = topic
        self.items: list[tuple] = []
        self.lock = threading.Lock()
        self._fields = fields or (lambda msg: (msg,))
        self._clock = clock
        self.subscription = node.create_subscription(msg_type, topic, self._on_msg, qos)

    def _on_msg(self, msg) -> None:
        row = (self._clock(), *self._fields(msg))
        with self.lock:
            self.items.append(row)

    def snapshot(self) -> list[tuple]:
        """Return a copy of the rows so far."""
        with self.lock:
            return list(self.items)

    def since(self, t0) -> list[tuple]:
        """Return the rows that arrived at ``t0`` or later (same clock as ``clock``)."""
        with self.lock:
            return [row for row in self.items if row[0] >= t0]

    def last(self):
        """Return the newest row, or None."""
        with self.lock:
            return self.items[-1] if self.items else None

    def count(self) -> int:
        """How many rows so far."""
        with self.lock:
            return len(self.items)

    def clear(self) -> None:
        """Forget the rows so far."""
        with self.lock:
            self.items.clear()

    __len__ = count

    def __getitem__(self, index):
        with self.lock:
            return self.items[index]

    def __iter__(self):
        return iter(self.snapshot())


class PosePublisher:
    """
    Publishes poses as PoseStamped in one frame, stamped with the node's ROS time by default.

    Parameters
    ----------
    node : rclpy.node.Node
    topic : str
    frame : str
        ``header.frame_id`` of every message.
    qos : QoSProfile or int
        Default :data:`~ccdmp_ros.ros.qos.STREAM_PUB_QOS`.

    Attributes
    ----------
    publisher : rclpy.publisher.Publisher
    msg : PoseStamped
        The message reused by :meth:`publish` (so publish from one thread at a time).

    """

    def __init__(self, node, topic: str, frame: str = "world", qos=STREAM_PUB_QOS):
        self.publisher = node.create_publisher(PoseStamped, topic, qos)
        self.frame = frame
        self.msg = PoseStamped()
        self._clock = node.get_clock()

    def publish(self, pose, stamp: float | None = None) -> float:
        """Publish ``pose`` (7,) with ``stamp`` (s; default: now on the node's clock); return the stamp."""
        from msg_adapters import fill_pose_stamped

        if stamp is None:
            stamp = self._clock.now().nanoseconds * 1e-9
        fill_pose_stamped(self.msg, pose, stamp, self.frame)
        self.publisher.publish(self.msg)
        return stamp

    def subscription_count(self) -> int:
        """Readers matched so far."""
        return self.publisher.get_subscription_count()


def message_to_plain(msg):
    """
    Return a message as plain Python: a dict per message (fields in order), lists, numbers, strings.

    Works for any generated rclpy message class (``get_fields_and_field_types``); arrays (``array``,
    numpy) become lists, ``bytes`` lists of integers.
    """
    if hasattr(msg, "get_fields_and_field_types"):
        return {name: message_to_plain(getattr(msg, name)) for name in msg.get_fields_and_field_types()}
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if hasattr(msg, "tolist") and not hasattr(msg, "__len__"):
        return msg.tolist()  # a numpy scalar (numpy.float64 is a float too, and YAML cannot write it)
    if isinstance(msg, (str, bool, int, float)) or msg is None:
        return msg
    if hasattr(msg, "__iter__"):
        return [message_to_plain(v) for v in msg]
    return msg.item() if hasattr(msg, "item") else str(msg)


def message_to_yaml(msg) -> str:
    """Return ``msg`` as a YAML document (block style, fields in their order), without the ``---``."""
    import yaml

    return yaml.safe_dump(message_to_plain(msg), sort_keys=False, default_flow_style=False, width=120,
                          allow_unicode=True)
