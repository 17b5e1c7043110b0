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
``ccdmp bag info BAG``: ``ros2 bag info`` on a machine without it (no ROS needed).

Prints the bag's files and size, storage id, duration, start and end (local time, and seconds
since the epoch in parentheses), message count and, per topic, type, count and serialization
format, in the layout of ``ros2 bag info``. BAG is a rosbag2 folder, a ``.db3`` or a ``.mcap``
file (:func:`ccdmp_ros.io.bags.bag_info`).

:func:`info` is the job (returns the :class:`~ccdmp_ros.io.bags.BagInfo`), :func:`info_lines` the
text; :func:`main` is the argparse adapter. A missing or unreadable bag is one line
``ccdmp bag: error: ...``, exit 2.
"""

from __future__ import annotations

import argparse
import time

__all__ = ["add_arguments", "info", "info_lines", "main"]

_LABEL = 19  # width of the labels, as ros2 bag info aligns them


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``bag`` sub-commands to ``parser`` (a subparser); return it."""
    sub = parser.add_subparsers(dest="bag_command", required=True, metavar="{info}")
    sp = sub.add_parser("info", help="print a bag's storage, duration, start and end, and its topics",
                        description="print a bag's storage, duration, start and end, and its topics")
    sp.add_argument("bag", metavar="BAG", help="rosbag2 folder, .db3 or .mcap file")
    return parser


def info(bag):
    """Return the :class:`~ccdmp_ros.io.bags.BagInfo` of ``bag`` (CCDMPError if it is not a readable bag)."""
    from ccdmp_ros.io.bags import bag_info

    return bag_info(bag)


def _size(n: int) -> str:
    for unit in ("B", "KiB", "MiB", "GiB"):
        if n < 1024 or unit == "GiB":
            return f"{n} {unit}" if unit == "B" else f"{n:.1f} {unit}"
        n /= 1024.0
    return f"{n:.1f} TiB"  # pragma: no cover


def _stamp(ns: int | None) -> str:
    if ns is None:
        return "(no messages)"
    sec, nsec = divmod(ns, 1_000_000_000)
    return f"{time.strftime('%b %d %Y %H:%M:%S', time.localtime(sec))}.{nsec:09d} ({sec}.{nsec:09d})"


def _row(label: str, value: str) -> str:
    return f"{label + ':':<{_LABEL}}{value}"


def info_lines(bag_info) -> list[str]:
    """Return the lines ``ccdmp bag info`` prints for a :class:`~ccdmp_ros.io.bags.BagInfo`."""
    files = [name for name, _ in bag_info.files]
    lines = [_row("Files", files[0] if files else "")]
    lines += [" " * _LABEL + name for name in files[1:]]
    sec, nsec = divmod(bag_info.duration_ns, 1_000_000_000)
    lines += [_row("Bag size", _size(bag_info.size)), _row("Storage id", bag_info.storage)]
    if bag_info.ros_distro:
        lines.append(_row("ROS Distro", bag_info.ros_distro))
    if bag_info.compression:
        lines.append(_row("Compression", bag_info.compression))
    lines += [_row("Duration", f"{sec}.{nsec:09d}s"), _row("Start", _stamp(bag_info.start_ns)),
              _row("End", _stamp(bag_info.end_ns)), _row("Messages", str(bag_info.message_count))]
    topics = [f"Topic: {name} | Type: {t.msgtype} | Count: {t.count} | Serialization Format: {t.serialization_format}"
              for name, t in bag_info.topics.items()]
    lines.append(_row("Topic information", topics[0] if topics else ""))
    lines += [" " * _LABEL + row for row in topics[1:]]
    return lines


def main(args: argparse.Namespace) -> int:
    """``ccdmp bag``: print the bag's information; return 0."""
    for line in info_lines(info(args.bag)):
        print(line)
    return 0
