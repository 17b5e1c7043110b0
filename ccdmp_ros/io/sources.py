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
Sources of pose trajectories: what ``--leader`` / ``--follower`` and the learner's topics name.

A source is a pose CSV path (:mod:`ccdmp_ros.io.pose_csv`), a ``BAG:TOPIC`` string (a rosbag2
folder or ``.db3``/``.mcap`` file, a colon, a ``geometry_msgs/msg/PoseStamped`` topic;
:mod:`ccdmp_ros.io.bags`), or a ``(t, poses)`` tuple already in memory.

:class:`~ccdmp_ros.io.recordings.ImportOptions` (``--columns``, ``--rate``, ``--units``, the cleaning
of motion-capture recordings) apply to CSV files; bag topics and poses in memory have the package's
fields, times and units, so only the cleaning (dropouts, repeated frames, tracking jumps, gaps)
applies to them. Without options every source is read as it always was.
"""
from __future__ import annotations

import os
from typing import Union

from numpy.typing import ArrayLike

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.bags import BAG_FILE_SUFFIXES, read_pose_topic
from ccdmp_ros.io.pose_csv import read_pose_csv
from ccdmp_ros.io.recordings import clean_samples, ImportOptions, read_recording, Recording, strict_report

__all__ = ["Source", "parse_source", "read_source", "read_source_report", "valid_topic_name"]

#: A pose CSV path or ``BAG:TOPIC``, or ``(t (n,), poses (n, 7))`` in memory.
Source = Union[str, tuple[ArrayLike, ArrayLike]]


def valid_topic_name(topic: str) -> bool:
    """
    Return True for an absolute ROS 2 topic name.

    ``/`` then tokens of letters, digits and ``_``, not starting with a digit, separated by single ``/``, no trailing
    ``/``.
    """
    if not topic.startswith("/") or topic.endswith("/") or "//" in topic:
        return False
    for token in topic[1:].split("/"):
        if not token or token[0].isdigit():
            return False
        if not all(c.isalnum() or c == "_" for c in token) or not token.isascii():
            return False
    return True


def parse_source(spec: str) -> tuple[str, str] | tuple[str, str, str]:
    """
    Tell a pose CSV path from a ``BAG:TOPIC`` source.

    Parameters
    ----------
    spec : str
        ``BAG:TOPIC`` (a rosbag2 folder or ``.db3``/``.mcap`` file, a colon, a
        topic starting with ``/``; split at the last colon), or a CSV path.
        An existing file that is not a ``.db3``/``.mcap`` is a CSV file,
        whatever its name; so is any path ending in ``.csv``.

    Returns
    -------
    tuple
        ``('csv', path)`` or ``('bag', bag_path, topic)``.

    Raises
    ------
    CCDMPError
        If the spec is empty, names a bag without a topic, has an invalid topic
        name, or is neither form.

    """
    if not isinstance(spec, str) or not spec.strip():
        raise CCDMPError("empty source: expected a pose CSV file or BAG:/TOPIC")
    if os.path.isfile(spec):
        if spec.endswith(BAG_FILE_SUFFIXES):
            raise CCDMPError(f"source {spec!r} is a bag: name the topic as {spec}:/TOPIC")
        return ("csv", spec)
    head, sep, tail = spec.rpartition(":")
    if sep and head and tail.startswith("/"):
        if not valid_topic_name(tail):
            raise CCDMPError(f"source {spec!r}: {tail!r} is not a valid ROS topic name")
        return ("bag", head, tail)
    if spec.lower().endswith(".csv"):
        return ("csv", spec)
    if os.path.isdir(spec) or spec.endswith(BAG_FILE_SUFFIXES):
        raise CCDMPError(f"source {spec!r} is a bag: name the topic as {spec}:/TOPIC")
    raise CCDMPError(f"source {spec!r} is neither a pose CSV file (.csv) nor BAG:/TOPIC")


def read_source(source: Source, options: ImportOptions | None = None) -> tuple[ArrayLike, ArrayLike]:
    """
    Return the poses of a source: ``t`` (n,) and ``poses`` (n, 7).

    Without ``options`` a ``(t, poses)`` tuple is returned as it is (the learner checks it); a CSV
    file is read with :func:`ccdmp_ros.io.pose_csv.read_pose_csv` (unit quaternions), a bag topic
    with :func:`ccdmp_ros.io.bags.read_pose_topic`. With ``options`` see :func:`read_source_report`.
    Raises :class:`CCDMPError` naming the file and the problem.
    """
    if options is None:
        if isinstance(source, tuple):
            return source
        parsed = parse_source(source)
        if parsed[0] == "csv":
            return read_pose_csv(parsed[1])
        t, poses, _frame = read_pose_topic(parsed[1], parsed[2])
        return t, poses
    t, poses, _report = read_source_report(source, options)
    return t, poses


def read_source_report(source: Source, options: ImportOptions | None = None) -> Recording:
    """
    Return the poses of a source and the import report (:mod:`ccdmp_ros.io.recordings`).

    A CSV file is read with :func:`ccdmp_ros.io.recordings.read_recording` and ``options``; a bag
    topic (the report adds its ``frame_id``) and poses in memory are cleaned when
    ``options.clean``, their columns, rate and units being the package's. Without cleaning the
    report's counts are None. Raises :class:`CCDMPError` naming the source and the problem.
    """
    options = options or ImportOptions()
    if isinstance(source, tuple):
        if len(source) != 2:
            raise CCDMPError(f"poses in memory: expected a tuple (t, poses), got {len(source)} items")
        if not options.clean:
            return Recording(*source, strict_report(_length(source[0])))
        return clean_samples(*source, options, where="poses in memory", noun="sample")
    parsed = parse_source(source)
    if parsed[0] == "csv":
        return read_recording(parsed[1], options)
    t, poses, frame = read_pose_topic(parsed[1], parsed[2])
    if options.clean:
        rec = clean_samples(t, poses, options, where=f"bag {parsed[1]!r}: topic {parsed[2]!r}", noun="message")
    else:
        rec = Recording(t, poses, strict_report(len(t)))
    rec.report["frame_id"] = frame
    return rec


def _length(t: ArrayLike) -> int | None:
    try:
        return len(t)
    except TypeError:
        return None
