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
``ccdmp record -o BAG TOPIC [TOPIC ...]``: ``ros2 bag record`` on a machine without it.

Subscribes (serialized) to the topics as soon as their types are known from the graph and
writes what arrives, stamped with the receive time, until SIGINT/SIGTERM (or ``--duration``),
then closes the bag (:mod:`ccdmp_ros.ros.recorder`) and prints one JSON line: bag, messages
per topic.

Exit status: 0 after a clean stop (the bag is closed and readable), 2 bad input (one line on
stderr).
"""

from __future__ import annotations

import argparse
import json
import threading

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.bags import STORAGES

__all__ = ["add_arguments", "record", "main"]


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``record`` arguments to ``parser`` (a subparser); return it."""
    parser.add_argument("-o", "--output", required=True, metavar="BAG",
                        help="bag folder to create (must not exist; the folder it goes into must)")
    parser.add_argument("topics", nargs="+", metavar="TOPIC", help="topics to record")
    parser.add_argument("-s", "--storage", choices=STORAGES, default="sqlite3",
                        help="storage plugin (default sqlite3)")
    parser.add_argument("--duration", type=float, default=None, metavar="S",
                        help="stop after S seconds (default: until SIGINT/SIGTERM)")
    return parser


def record(output, topics, storage: str = "sqlite3", duration: float | None = None,
           stop_event: threading.Event | None = None,
           ready_event: threading.Event | None = None) -> int:
    """
    Record topics into a new rosbag2 bag until stopped.

    Parameters
    ----------
    output : str
        Bag folder to create: it must not exist, the folder it goes into must (no folders are made up).
    topics : list of str
        Topics to record (relative names are made absolute).
    storage : {"sqlite3", "mcap"}
        Storage plugin of the bag.
    duration : float, optional
        Stop after this many seconds (> 0); default: until stopped.
    stop_event : threading.Event, optional
        Ends recording when set (SIGINT/SIGTERM set it too): for in-process use.
    ready_event : threading.Event, optional
        Set once every topic is subscribed.

    Returns
    -------
    int
        0 after a clean stop, 2 on bad input.

    """
    from ccdmp_ros.io.bags import RawBagWriter
    from ccdmp_ros.io.files import check_parent_folder
    from ccdmp_ros.ros.names import normalise_name, unique_name
    from ccdmp_ros.ros.recorder import TopicRecorder
    from ccdmp_ros.ros.session import RosSession
    from ccdmp_ros.ros.tool_support import error, info, positive_option, stop_on_signals

    stop = stop_event or threading.Event()
    try:
        topics = list(dict.fromkeys(normalise_name(t, "topic") for t in topics))
        if not topics:
            raise CCDMPError("no topics to record")
        if duration is not None:
            duration = positive_option("--duration", duration)
        check_parent_folder(output, f"-o {output}")
        writer = RawBagWriter(output, storage=storage or "sqlite3")
    except CCDMPError as exc:
        error(exc, "record")
        return 2
    try:
        with stop_on_signals(stop), RosSession(unique_name("ccdmp_record"), stop=stop) as session:
            recorder = TopicRecorder(session, writer, topics)
            recorder.run(stop, duration, ready_event)
    except CCDMPError as exc:
        error(exc, "record")
        return 2
    finally:
        writer.close()
    for topic in recorder.never_appeared():
        info(f"warning: {topic} never appeared; nothing recorded for it")
    print(json.dumps({"bag": str(writer.path), "messages": dict(writer.counts)}), flush=True)
    return 0


def main(args: argparse.Namespace) -> int:
    """``ccdmp record``: :func:`record` with the parsed arguments."""
    return record(args.output, args.topics, storage=args.storage, duration=args.duration)
