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
QoS profiles of the pose streams, of recording and of playing bags back.

The pose streams (partner poses, tracked leader, follower goals) run at 100 Hz to 1 kHz. Only
the newest sample matters to a control loop, and a retransmitted old pose is worth nothing:

* :data:`STREAM_PUB_QOS` -- publishers: RELIABLE, KEEP_LAST 10, VOLATILE. A reliable writer
  matches both reliable and best-effort readers, so ``ros2 topic echo``, ``ros2 bag record``
  and any controller can subscribe.
* :data:`STREAM_SUB_QOS` -- subscribers: BEST_EFFORT, KEEP_LAST 10, VOLATILE. A best-effort
  reader matches every writer (a motion-capture driver publishing with the sensor-data profile
  as well as a reliable one) and never waits for retransmissions. On localhost, where these nodes
  run, a reader that keeps up loses nothing; what the streams achieve is measured by
  ``benchmarks/bench_ros.py`` (``benchmarks/ros_results.md``), not stated here.
* :func:`recording_qos` -- the learner's recorder adapts to the publishers it finds, as ``ros2
  bag record`` does: reliable when every current publisher is reliable, else best effort; deep
  history so that nothing is dropped while the recorder is busy.
* :func:`matching_qos`, :func:`bag_qos_of_publishers`, :func:`playback_qos` -- ``ccdmp record``
  subscribes so as to match every publisher and stores their profiles in the bag; ``ccdmp play``
  publishes with what was stored.
* :data:`LATCHED_QOS` -- state a late subscriber must still get (the ``ccdmp`` node's ``~/state``
  and ``~/planned_path``): RELIABLE, KEEP_LAST 1, TRANSIENT_LOCAL, as ``/robot_description`` is
  published; a subscriber asks for TRANSIENT_LOCAL to get the last message on joining (RViz:
  Durability "Transient Local").
* Services use the rclpy defaults (reliable, services profile).
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = [
    "STREAM_PUB_QOS",
    "STREAM_SUB_QOS",
    "MEASUREMENT_SUB_QOS",
    "LATCHED_QOS",
    "recording_qos",
    "matching_qos",
    "bag_qos_of_publishers",
    "playback_qos",
]


def _profile(reliable: bool, transient: bool, depth: int) -> QoSProfile:
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


#: Publishers of the pose streams (see the module docstring).
STREAM_PUB_QOS = _profile(reliable=True, transient=False, depth=10)

#: Subscribers of the pose streams (see the module docstring).
STREAM_SUB_QOS = _profile(reliable=False, transient=False, depth=10)

#: A probe that measures a stream (the demo's, the experiments'): reliable (a sample lost on the way
#: is sent again: the nodes' streams are published reliable), with a queue deep enough that what
#: arrived while its process was held up (a busy machine stalls a Python process for tens of ms) is
#: still there when it takes it; ten samples went in 100 ms at 100 Hz.
MEASUREMENT_SUB_QOS = _profile(reliable=True, transient=False, depth=1000)

#: Latched state: the last message is given to every subscriber that joins later.
LATCHED_QOS = _profile(reliable=True, transient=True, depth=1)

#: A reader of a latched topic that must see every change after it subscribed (``ccdmp run`` following
#: ``~/state``: ``running`` and ``reached`` can come one tick apart), the current value first.
LATCHED_SUB_QOS = _profile(reliable=True, transient=True, depth=100)


def recording_qos(node, topic: str, depth: int = 1000) -> QoSProfile:
    """
    Return the QoS for recording ``topic``, adapted to its current publishers.

    Parameters
    ----------
    node : rclpy.node.Node
        Node used to query the graph.
    topic : str
        Fully qualified topic name.
    depth : int
        History depth (KEEP_LAST).

    Returns
    -------
    rclpy.qos.QoSProfile
        RELIABLE when there are publishers and all of them are reliable, else BEST_EFFORT
        (which matches every publisher, including ones that appear later).

    """
    infos = node.get_publishers_info_by_topic(topic)
    reliable = bool(infos) and all(
        i.qos_profile.reliability == ReliabilityPolicy.RELIABLE for i in infos
    )
    return _profile(reliable, transient=False, depth=depth)


def matching_qos(publisher_infos, depth: int = 1000) -> QoSProfile:
    """
    Return a subscription QoS that matches every publisher (as ``ros2 bag record`` does).

    Best effort if any publisher is, transient local only if all of them are.
    """
    profiles = [i.qos_profile for i in publisher_infos]
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles)
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return _profile(not best_effort, transient, depth)


def bag_qos_of_publishers(publisher_infos) -> list:
    """Return rosbags QoS profiles describing the publishers (stored in a bag as offered profiles)."""
    from ccdmp_ros.io.bags import default_qos

    out = []
    for info in publisher_infos:
        p = info.qos_profile
        out.append(default_qos(
            depth=p.depth if p.depth > 0 else 10,
            transient_local=p.durability == DurabilityPolicy.TRANSIENT_LOCAL,
            best_effort=p.reliability == ReliabilityPolicy.BEST_EFFORT,
        ))
    return out


def playback_qos(profiles, default_depth: int = 10) -> QoSProfile:
    """
    Return an rclpy QoS for publishing what was recorded with ``profiles`` (rosbags profiles of a bag's topic).

    Best effort only if every recorded publisher was, transient local if any was, the deepest KEEP_LAST depth.
    """
    depth = default_depth
    best_effort = bool(profiles)
    transient = False
    for q in profiles:
        if getattr(q.reliability, "name", "") != "BEST_EFFORT":
            best_effort = False
        if getattr(q.durability, "name", "") == "TRANSIENT_LOCAL":
            transient = True
        if getattr(q.history, "name", "") == "KEEP_LAST" and 0 < q.depth < 100000:
            depth = max(depth, int(q.depth))
    return _profile(not best_effort, transient, depth)
