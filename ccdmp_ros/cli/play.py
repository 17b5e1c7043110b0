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
``ccdmp play BAG [--rate R] [--clock]``: ``ros2 bag play`` on a machine without it.

Publishes the bag's serialized messages on their topics at their recorded (log-time) spacing
divided by ``R`` (:mod:`ccdmp_ros.ros.bag_player`); with ``--clock`` also
``rosgraph_msgs/msg/Clock`` on ``/clock`` (the bag's time, at ``--clock-rate`` Hz and just
before each message). Before starting it waits up to ``--wait`` seconds for every topic to
have a subscriber (``--subscribers N``: N of them, for a script that knows its readers; a reader
not discovered yet is not counted otherwise), then ``--settle`` seconds more (a best-effort reader
may not have matched the player yet when the player has matched it). Prints one JSON line: bag, messages, topics,
duration_s, interrupted.

Exit status: 0 done, 2 bad input (one line on stderr), 130 interrupted.
"""

from __future__ import annotations

import argparse
import json
import threading

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["add_arguments", "play", "main", "SETTLE_S"]

#: Seconds between the player matching its readers and the first message (see ``--settle``).
SETTLE_S = 0.5


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``play`` arguments to ``parser`` (a subparser); return it."""
    parser.add_argument("bag", help="rosbag2 folder, .db3 or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1.0)")
    parser.add_argument("--clock", action="store_true", help="also publish rosgraph_msgs/Clock on /clock")
    parser.add_argument("--clock-rate", type=float, default=100.0,
                        help="/clock publishing rate in Hz (default 100)")
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics")
    parser.add_argument("--wait", type=float, default=1.0, metavar="S",
                        help="wait up to S seconds for every topic to have a subscriber (default 1.0)")
    parser.add_argument("--subscribers", type=int, default=1, metavar="N",
                        help="wait for N subscribers of every topic instead (default 1)")
    parser.add_argument("--settle", type=float, default=SETTLE_S, metavar="S",
                        help="once every topic has its subscribers, wait S seconds more before the first "
                             f"message: matching is one-sided (default {SETTLE_S:g})")
    return parser


def play(bag, rate: float = 1.0, clock: bool = False, clock_rate: float = 100.0, topics=None,
         wait: float = 1.0, stop_event: threading.Event | None = None, subscribers=1,
         settle: float = SETTLE_S) -> int:
    """
    Publish a bag's messages with their recorded timing.

    Parameters
    ----------
    bag : str
        rosbag2 folder, .db3 or .mcap file.
    rate : float
        Speed factor (> 0).
    clock : bool
        Also publish ``/clock`` at ``clock_rate`` Hz.
    clock_rate : float
        Rate of ``/clock`` in Hz (> 0).
    topics : list of str, optional
        Play only these topics.
    wait : float
        Seconds to wait for every topic to have ``subscribers`` subscribers (then it plays anyway).
    stop_event : threading.Event, optional
        Ends playback early when set (SIGINT/SIGTERM set it too).
    subscribers : int
        Subscribers every topic must have before the wait ends early (a whole number >= 1).
    settle : float
        Seconds (>= 0, finite) to wait once every topic has its subscribers: the player matching a
        reader does not mean the reader has matched the player, and a best-effort reader drops
        what comes before.

    Returns
    -------
    int
        0 when everything was published, 2 on bad input, 130 if interrupted.

    """
    from ccdmp_ros.ros.bag_player import BagPlayer, load_playlist
    from ccdmp_ros.ros.names import unique_name
    from ccdmp_ros.ros.session import RosSession
    from ccdmp_ros.ros.tool_support import (
        count_option, error, positive_option, seconds_option, stop_on_signals)

    stop = stop_event or threading.Event()
    try:
        rate = positive_option("--rate", rate)
        subscribers = count_option("--subscribers", subscribers)
        settle = seconds_option("--settle", settle)
        clock_rate = positive_option("--clock-rate", clock_rate) if clock else None
        playlist = load_playlist(bag, topics, without_clock=clock)
        with stop_on_signals(stop), RosSession(unique_name("ccdmp_play"), stop=stop) as session:
            player = BagPlayer(session, playlist, rate, clock_rate, subscribers=subscribers)
            player.wait_for_subscribers(wait, settle)
            result = player.play(stop)
    except CCDMPError as exc:
        error(exc, "play")
        return 2
    print(json.dumps(result.summary()), flush=True)
    return 130 if result.interrupted else 0


def main(args: argparse.Namespace) -> int:
    """``ccdmp play``: :func:`play` with the parsed arguments."""
    return play(args.bag, rate=args.rate, clock=args.clock, clock_rate=args.clock_rate,
                topics=args.topics, wait=args.wait, subscribers=args.subscribers,
                settle=args.settle)
