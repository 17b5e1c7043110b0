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
``ccdmp convert INPUT -o OUTPUT [import options]``: a motion-capture recording as a pose CSV or a bag.

INPUT is a CSV table or ``BAG:TOPIC`` (:mod:`ccdmp_ros.io.sources`); OUTPUT is a ``*.csv`` file
(the package's pose CSV, ``t,x,y,z,qx,qy,qz,qw``, :func:`ccdmp_ros.io.pose_csv.write_pose_csv`) or
``BAG:TOPIC`` or ``BAG`` (a folder name without a suffix; the topic is ``--topic``, default the
input bag's topic, else ``/pose``), a new rosbag2 folder with one ``geometry_msgs/msg/PoseStamped``
topic (:func:`ccdmp_ros.io.bags.write_pose_bag`) in the frame ``--frame`` (default: the input
bag's frame, ``world`` for a CSV). The import options (:func:`add_import_arguments`, shared with
``ccdmp learn``) are those of :class:`ccdmp_ros.io.recordings.ImportOptions`; any one of them, or
``--clean``, reads the input as a motion-capture recording and cleans it (dropouts, repeated frames,
tracking jumps, gaps). Prints one JSON line: the import report, ``output`` (absolute path), ``topic``
for a bag, ``duration_s``.

A position-only stream is written with the identity quaternion, and its JSON says
``position_only: true``: the written file cannot say so, so learn from the recording itself (with
``--columns``) for the flag to reach the model.

Refused (one line ``ccdmp convert: error: ...``, exit 2, nothing written): what the reader refuses,
an OUTPUT that is neither ``*.csv`` nor ``BAG:TOPIC`` nor a name without a suffix, an invalid topic
name, ``--topic`` with a CSV or a ``BAG:TOPIC`` OUTPUT, an OUTPUT that
is the input (or inside the input bag), an existing bag folder, a folder that does not exist, times
before 0 for a bag (ROS stamps start at 0).
"""
from __future__ import annotations

import argparse
import json
import os

from ccdmp_ros.io.pose_csv import POSE_COLUMNS
from ccdmp_ros.io.recordings import DEFAULT_MAX_GAP_S, DEFAULT_MAX_SPEED_M_S, DEFAULT_MAX_TURN_RATE_DEG_S, UNITS

__all__ = ["add_arguments", "add_import_arguments", "import_options", "convert", "main"]

_IMPORT_FLAGS = ("columns", "rate", "units", "max_gap", "max_speed", "max_turn_rate")


def add_import_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the options that read a motion-capture recording (``learn`` and ``convert``); return the parser."""
    g = parser.add_argument_group("importing recordings (any of these, or --clean, cleans the input)")
    g.add_argument("--columns", metavar="T,X,Y,Z,QX,QY,QZ,QW",
                   help="the file's own names of these eight columns, '-' for one it lacks (no T: give --rate; "
                        "no quaternion: a position-only stream), e.g. -,x,y,z,q0,q1,q2,q3 "
                        f"(default {','.join(POSE_COLUMNS)})")
    g.add_argument("--rate", type=float, metavar="HZ",
                   help="the rate of a file without a time column: row k is at k / HZ s")
    g.add_argument("--units", choices=tuple(UNITS), help="the positions' unit (default m; mm: divided by 1000)")
    g.add_argument("--max-gap", type=float, metavar="S",
                   help=f"longest dropout filled by interpolation, in seconds (default {DEFAULT_MAX_GAP_S:g})")
    g.add_argument("--max-speed", type=float, metavar="M_S",
                   help=f"faster than this (m/s) is a tracking jump (default {DEFAULT_MAX_SPEED_M_S:g})")
    g.add_argument("--max-turn-rate", type=float, metavar="DEG_S",
                   help=f"turning faster (deg/s) is a tracking jump (default {DEFAULT_MAX_TURN_RATE_DEG_S:g})")
    g.add_argument("--clean", action="store_true",
                   help="clean the input (dropouts, repeated frames, jumps, gaps) with the default bounds")
    return parser


def import_options(args: argparse.Namespace):
    """Return the :class:`~ccdmp_ros.io.recordings.ImportOptions` of parsed arguments, None when none was given."""
    from ccdmp_ros.io.recordings import ImportOptions

    given = {k: getattr(args, k) for k in _IMPORT_FLAGS if getattr(args, k, None) is not None}
    if not given and not getattr(args, "clean", False):
        return None
    return ImportOptions(columns=given.get("columns", POSE_COLUMNS), rate_hz=given.get("rate"),
                         units=given.get("units", "m"), clean=True,
                         max_gap_s=given.get("max_gap", DEFAULT_MAX_GAP_S),
                         max_speed_m_s=given.get("max_speed", DEFAULT_MAX_SPEED_M_S),
                         max_turn_rate_deg_s=given.get("max_turn_rate", DEFAULT_MAX_TURN_RATE_DEG_S))


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``convert`` options to ``parser`` (an argparse (sub)parser); return it."""
    parser.add_argument("input", metavar="INPUT", help="the recording: a CSV table or BAG:TOPIC")
    parser.add_argument("-o", "--output", required=True, metavar="OUTPUT",
                        help="a pose CSV (*.csv), or BAG:TOPIC or BAG (a new rosbag2 folder, PoseStamped)")
    parser.add_argument("--topic", metavar="TOPIC",
                        help="the topic of an OUTPUT BAG given without one (default: the input bag's, else /pose)")
    parser.add_argument("--frame", metavar="FRAME",
                        help="frame_id of a bag's messages (default: the input bag's, else world)")
    parser.add_argument("--storage", choices=("sqlite3", "mcap"), default="sqlite3",
                        help="storage of an output bag (default sqlite3)")
    return add_import_arguments(parser)


def convert(source, output, options=None, frame=None, storage="sqlite3", topic=None) -> dict:
    """
    Read ``source`` with ``options`` and write it to ``output``; return the JSON object ``ccdmp convert`` prints.

    Parameters
    ----------
    source : str
        A CSV table or ``BAG:TOPIC``.
    output : str
        ``*.csv`` or ``BAG:TOPIC`` (a new bag folder).
    options : ImportOptions, optional
        How to read and clean the input (None: as ``ccdmp learn`` reads a source).
    frame : str, optional
        The bag's frame_id (default: the input bag's, else ``world``).
    storage : str
        ``sqlite3`` or ``mcap``, for a bag.
    topic : str, optional
        The topic of an ``output`` bag named without one (default: the input bag's, else ``/pose``).

    """
    from ccdmp_ros.core.errors import CCDMPError
    from ccdmp_ros.io.files import check_not_an_input, check_parent_folder
    from ccdmp_ros.io.sources import parse_source, read_source_report, valid_topic_name

    parsed = parse_source(source)
    kind, path, topic = _output(output, topic, parsed[2] if parsed[0] == "bag" else "/pose", valid_topic_name,
                                CCDMPError)
    check_parent_folder(path)
    check_not_an_input(path, [("recording", parsed[1])], what="-o")
    t, poses, report = read_source_report(source, options)
    out = dict(report)
    if kind == "csv":
        from ccdmp_ros.io.pose_csv import write_pose_csv

        write_pose_csv(path, t, poses)
    else:
        from ccdmp_ros.io.bags import write_pose_bag

        frame_id = frame or report.get("frame_id") or "world"
        write_pose_bag(path, {topic: (t, poses, frame_id)}, storage=storage)
        out.update(topic=topic, frame_id=frame_id)
    out.update(output=os.path.abspath(path), duration_s=float(t[-1] - t[0]))
    return out


def _output(output: str, topic: str | None, default_topic: str, valid_topic_name,
            error) -> tuple[str, str, str | None]:
    """Return ``("csv", path, None)`` or ``("bag", folder, topic)`` of ``-o``, refused unless one of them."""
    output = str(output)
    kind, path, topic_given = _output_kind(output, error)
    if topic is not None and (kind == "csv" or topic_given is not None):
        raise error(f"--topic names the topic of an OUTPUT bag given without one; -o is {output}")
    if kind == "csv":
        return kind, path, None
    topic = topic_given or topic or default_topic
    if not valid_topic_name(topic):
        raise error(f"-o {output}: {topic!r} is not a valid ROS topic name")
    return kind, path, topic


def _output_kind(output: str, error) -> tuple[str, str, str | None]:
    """Return ``(kind, path, topic or None)`` of ``-o``: ``BAG:/TOPIC``, ``*.csv``, or a bag named without a suffix."""
    head, sep, tail = output.rpartition(":")
    if sep and head and tail.startswith("/"):
        return "bag", head, tail
    if output.lower().endswith(".csv"):
        return "csv", output, None
    if output.rstrip("/") and not os.path.splitext(output.rstrip("/"))[1]:
        return "bag", output.rstrip("/"), None
    raise error(f"-o {output}: give a pose CSV file (*.csv), or BAG:/TOPIC or BAG (a new bag folder, a name "
                "without a suffix)")


def main(args: argparse.Namespace) -> int:
    """Run :func:`convert` and print its JSON line; return 0 (the argparse adapter)."""
    result = convert(args.input, args.output, options=import_options(args), frame=args.frame, storage=args.storage,
                     topic=args.topic)
    print(json.dumps(result))
    return 0
