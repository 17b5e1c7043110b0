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
``ccdmp topic list [-t]`` and ``ccdmp topic echo TOPIC [--count N] [--timeout S]``: ``ros2 topic``.

``list`` watches the graph for ``--wait`` seconds (there is no daemon that has been watching it
all along) and prints every topic name, with ``-t`` its types in brackets.

``echo`` waits up to ``--wait`` seconds for TOPIC to appear (an unknown topic is one line and
exit 2), takes its type from the graph, imports the message class (any installed message
package), subscribes with a QoS that matches every publisher (best effort if one is, transient
local if all are: a latched ``~/state`` is echoed too) and prints each message as a YAML document
followed by ``---``, as ``ros2 topic echo`` does, until ``--count`` messages, SIGINT/SIGTERM, or
``--timeout`` seconds without a message (exit 2).

:func:`topic_list` and :func:`echo` are the jobs (keyword arguments); :func:`main` is the
argparse adapter. Errors are one line ``ccdmp topic: error: ...``, exit 2.
"""

from __future__ import annotations

import argparse
import sys
import threading
import time

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["add_arguments", "topic_list", "echo", "main"]

DEFAULT_WAIT = 2.0
#: ``list`` goes on past ``--wait`` while the graph still changed within this long (s).
SETTLE_S = 0.5
DEFAULT_APPEAR_WAIT = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``topic`` sub-commands to ``parser`` (a subparser); return it."""
    sub = parser.add_subparsers(dest="topic_command", required=True, metavar="{list,echo}")
    ls = sub.add_parser("list", help="list the topics of the graph", description="list the topics of the graph")
    ls.add_argument("-t", "--show-types", action="store_true", help="also print each topic's types")
    ls.add_argument("--wait", type=float, default=DEFAULT_WAIT, metavar="S",
                    help=f"seconds to watch the graph before listing (default {DEFAULT_WAIT:g})")
    ec = sub.add_parser("echo", help="print the messages of a topic as YAML",
                        description="print the messages of a topic as YAML, each followed by ---")
    ec.add_argument("topic", metavar="TOPIC", help="topic name, e.g. /ccdmp/follower_goal")
    ec.add_argument("--count", type=int, default=None, metavar="N", help="exit after N messages (default: until "
                    "interrupted)")
    ec.add_argument("--wait", type=float, default=DEFAULT_APPEAR_WAIT, metavar="S",
                    help=f"seconds to wait for the topic to appear in the graph; an unknown topic then exits 2 "
                         f"(default {DEFAULT_APPEAR_WAIT:g})")
    ec.add_argument("--timeout", type=float, default=None, metavar="S",
                    help="give up (exit 2) if no message arrived within S seconds (default: wait forever)")
    return parser


def _session(stop: threading.Event):
    from ccdmp_ros.ros.names import unique_name
    from ccdmp_ros.ros.session import RosSession

    return RosSession(unique_name("ccdmp_topic"), stop=stop)


def topic_list(wait: float = DEFAULT_WAIT, stop_event: threading.Event | None = None) -> dict[str, list[str]]:
    """Return ``{topic: [type, ...]}`` of every topic seen in ``wait`` seconds (sorted by name)."""
    from ccdmp_ros.ros.tool_support import positive_option, stop_on_signals

    wait = positive_option("--wait", wait)
    stop = stop_event or threading.Event()
    with stop_on_signals(stop), _session(stop) as session:
        # at least `wait`, and on while the graph still grows (discovery is not instantaneous): until
        # nothing new for SETTLE_S, at most three times `wait`
        start = time.monotonic()
        seen, changed = {}, start
        while not stop.is_set():
            now = time.monotonic()
            if now - start >= wait and (now - changed >= SETTLE_S or now - start >= 3 * wait):
                break
            session.wait_for(lambda: False, 0.1)
            names = session.topic_names_and_types()
            if names != seen:
                seen, changed = names, time.monotonic()
        if stop.is_set():
            raise KeyboardInterrupt
        return seen


def _topic_type(session, topic: str, wait: float) -> str:
    """Wait up to ``wait`` seconds for ``topic`` in the graph; return its one type."""
    found = session.wait_for(lambda: bool(session.topic_types(topic)), wait, period=0.05)
    if not found:
        if session.stop.is_set():
            raise KeyboardInterrupt
        raise CCDMPError(f"topic {topic} not found (not in the graph after {wait:g} s)")
    types = session.topic_types(topic)
    if len(types) != 1:
        raise CCDMPError(f"topic {topic} has several types ({', '.join(types)}): cannot echo it")
    return types[0]


def _checked_options(topic: str, count, timeout, wait) -> str:
    from ccdmp_ros.ros.names import normalise_name
    from ccdmp_ros.ros.tool_support import positive_option

    if count is not None and (isinstance(count, bool) or int(count) != count or count < 1):
        raise CCDMPError(f"--count must be a positive integer, got {count!r}")
    if timeout is not None:
        positive_option("--timeout", timeout)
    positive_option("--wait", wait)
    return normalise_name(topic, "topic")


def echo(topic: str, count: int | None = None, timeout: float | None = None, out=None,
         stop_event: threading.Event | None = None, wait: float = DEFAULT_APPEAR_WAIT) -> int:
    """
    Print the messages of ``topic`` as YAML documents (each followed by ``---``) on ``out``.

    Parameters
    ----------
    topic : str
        The topic; its type comes from the graph.
    count : int, optional
        Stop after this many messages.
    timeout : float, optional
        Seconds to wait for the first message; None: forever.
    out : file, optional
        Where to print (default ``sys.stdout``).
    stop_event : threading.Event, optional
        Ends the echo when set (SIGINT/SIGTERM set it too).
    wait : float
        Seconds to wait for the topic to appear in the graph.

    Returns
    -------
    int
        The number of messages printed.

    Raises
    ------
    CCDMPError
        A bad option, a topic that did not appear within ``wait`` or sent nothing within
        ``timeout``, a type that is not installed or not unique.

    """
    from ccdmp_ros.ros.names import get_message_class
    from ccdmp_ros.ros.qos import matching_qos, STREAM_SUB_QOS
    from ccdmp_ros.ros.streams import message_to_yaml
    from ccdmp_ros.ros.tool_support import stop_on_signals

    topic = _checked_options(topic, count, timeout, wait)
    out = out or sys.stdout
    stop = stop_event or threading.Event()
    printed = []

    def on_msg(msg) -> None:
        if count is None or len(printed) < count:
            out.write(message_to_yaml(msg) + "---\n")
            out.flush()
            printed.append(time.monotonic())

    with stop_on_signals(stop), _session(stop) as session:
        msg_class = get_message_class(_topic_type(session, topic, wait))
        publishers = session.node.get_publishers_info_by_topic(topic)
        qos = matching_qos(publishers, depth=100) if publishers else STREAM_SUB_QOS  # best effort: matches any
        session.node.create_subscription(msg_class, topic, on_msg, qos)
        if timeout is not None and not session.wait_for(lambda: bool(printed), timeout, period=0.02):
            if not stop.is_set():
                raise CCDMPError(f"no message on {topic} within {timeout:g} s")
        session.wait_for(lambda: count is not None and len(printed) >= count, 1e9, period=0.02)
    return len(printed)


def main(args: argparse.Namespace) -> int:
    """``ccdmp topic``: run the sub-command and print its result; return 0."""
    if args.topic_command == "list":
        for name, types in topic_list(wait=args.wait).items():
            print(f"{name} [{', '.join(types)}]" if args.show_types else name, flush=True)
        return 0
    echo(args.topic, count=args.count, timeout=args.timeout, wait=args.wait)
    return 0
