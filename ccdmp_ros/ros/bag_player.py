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
Publishing a bag's messages with their recorded timing: what ``ccdmp play`` runs.

:func:`load_playlist` reads the messages to play (serialized, in log-time order);
:class:`BagPlayer` publishes them on a :class:`~ccdmp_ros.ros.session.RosSession` at their
recorded spacing divided by the rate, optionally with ``rosgraph_msgs/msg/Clock`` on ``/clock``
(the bag's time, at a fixed rate and just before each message). Messages keep their recorded
header stamps.
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass
import time

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io import bags
from ccdmp_ros.ros.names import get_message_class, normalise_name
from ccdmp_ros.ros.qos import playback_qos
from ccdmp_ros.ros.tool_support import info

__all__ = ["Playlist", "PlayResult", "load_playlist", "BagPlayer"]


@dataclass
class Playlist:
    """
    What to play from a bag.

    Attributes
    ----------
    bag : str
    infos : dict[str, ccdmp_ros.io.bags.TopicInfo]
        Every topic of the bag.
    topics : list[str]
        The topics to play.
    items : list of (topic, msgtype, log time ns, raw bytes)
        Their messages in log-time order.

    """

    bag: str
    infos: dict
    topics: list
    items: list


@dataclass
class PlayResult:
    """What a playback did: ``sent`` messages on ``topics`` in ``duration_s``; ``interrupted``."""

    bag: str
    sent: int
    topics: list
    duration_s: float
    interrupted: bool

    def summary(self) -> dict:
        """Return the JSON object ``ccdmp play`` prints."""
        return {"bag": self.bag, "messages": self.sent, "topics": sorted(self.topics),
                "duration_s": round(self.duration_s, 3), "interrupted": self.interrupted}


def _select(bag, infos: dict, wanted) -> list:
    """Return the bag's topics among ``wanted`` (all if None), in the bag's order."""
    if wanted is None:
        return list(infos)
    missing = [t for t in wanted if t not in infos]
    if missing:
        raise CCDMPError(f"bag {bag!r} has no topic {missing[0]!r}; topics: {', '.join(infos) or 'none'}")
    return [t for t in infos if t in wanted]


def load_playlist(bag, topics=None, without_clock: bool = False, note=info) -> Playlist:
    """
    Return the messages of ``bag`` to play.

    Parameters
    ----------
    bag : str
        rosbag2 folder, .db3 or .mcap file.
    topics : list of str, optional
        Only these topics (default: all).
    without_clock : bool
        Leave out the bag's own ``/clock`` (the player publishes one); ``note`` says so.
    note : callable
        Where the note goes (default: a line on stderr).

    Raises
    ------
    CCDMPError
        A missing bag, an unknown topic, or nothing to play.

    """
    wanted = [normalise_name(t, "topic") for t in topics] if topics else None
    infos = bags.bag_topics(bag)
    selected = _select(bag, infos, wanted)
    if without_clock and "/clock" in selected:
        note("note: the bag's own /clock is not played because --clock publishes /clock")
        selected.remove("/clock")
    items = list(bags.iter_raw_messages(bag, selected)) if selected else []
    if not items:
        raise CCDMPError(f"bag {bag!r} has no messages to play")
    return Playlist(str(bag), infos, selected, items)


class _BagClock:
    """``/clock`` following the playback: the bag's time at ``clock_rate`` Hz of wall time."""

    def __init__(self, node, clock_rate: float, rate: float):
        from rclpy.qos import QoSProfile
        from rosgraph_msgs.msg import Clock

        self.pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
        self.msg = Clock()
        self.period = 1.0 / clock_rate
        self.rate = rate
        self.start(0, time.monotonic())

    def start(self, bag_t0: int, wall_t0: float) -> None:
        """Bag time ``bag_t0`` (ns) is now, wall time ``wall_t0`` (monotonic s); first tick now."""
        self.bag_t0 = bag_t0
        self.wall_t0 = wall_t0
        self.next = wall_t0

    def publish(self, bag_ns: int) -> None:
        self.msg.clock.sec = bag_ns // 1_000_000_000
        self.msg.clock.nanosec = bag_ns % 1_000_000_000
        self.pub.publish(self.msg)

    def tick(self, limit_ns: int) -> None:
        """Publish the bag time of the next due tick, at most ``limit_ns``; schedule the next."""
        bag_now = self.bag_t0 + int(round((self.next - self.wall_t0) * self.rate * 1e9))
        self.publish(min(bag_now, limit_ns))
        self.next += self.period


class BagPlayer:
    """
    Plays a :class:`Playlist` on a session's node.

    Parameters
    ----------
    session : RosSession
    playlist : Playlist
    rate : float
        Speed factor (> 0).
    clock_rate : float, optional
        Publish ``/clock`` at this many Hz (None: no clock).
    note : callable
        Where warnings go (a topic whose type is not installed is skipped).
    subscribers : int
        How many subscribers each topic must have before :meth:`wait_for_subscribers` is done.
        A script that knows its readers says how many: a reader this process has not discovered
        yet is not counted otherwise, and would miss the start of the bag.

    Raises
    ------
    CCDMPError
        If no topic of the playlist has an installed message type.

    """

    def __init__(self, session, playlist: Playlist, rate: float = 1.0,
                 clock_rate: float | None = None, note=info, subscribers: int = 1):
        self.session = session
        self.playlist = playlist
        self.rate = rate
        self.subscribers = subscribers
        self.pubs = {}
        for topic in playlist.topics:
            info_ = playlist.infos[topic]
            try:
                cls = get_message_class(info_.msgtype)
            except CCDMPError as exc:
                note(f"warning: skipping {topic}: {exc}")
                continue
            self.pubs[topic] = session.node.create_publisher(cls, topic, playback_qos(info_.qos))
        if not self.pubs:
            raise CCDMPError("no topic of the bag has an installed message type")
        # made now, so that /clock readers match while the player waits for subscribers
        self._clock = _BagClock(session.node, clock_rate, rate) if clock_rate is not None else None

    def _ready(self) -> bool:
        count = self.session.node.count_subscribers
        pubs = dict(self.pubs)
        if self._clock is not None:
            pubs["/clock"] = self._clock.pub
        return (all(p.get_subscription_count() >= self.subscribers for p in self.pubs.values())
                and all(p.get_subscription_count() >= count(t) for t, p in pubs.items()))

    def wait_for_subscribers(self, timeout: float, settle: float = 0.0) -> bool:
        """
        Wait up to ``timeout`` s for ``subscribers`` matched readers of every topic, and every reader the graph knows.

        Every reader the graph knows (of ``/clock`` too): Fast DDS can block ``publish`` while a
        reader is still being matched, which would stall the start of the stream. Once they are
        matched, wait ``settle`` s more: matching is one-sided, and a best-effort reader that has
        not matched this writer yet drops what comes first (0.3 s of a bag was seen lost so).
        """
        matched = self.session.spin_until(self._ready, timeout)
        if matched and settle > 0:
            self.session.spin_until_time(time.monotonic() + settle)
        return matched

    def play(self, stop) -> PlayResult:
        """Publish every message at its time; ``stop`` (threading.Event) set ends early."""
        items = self.playlist.items
        bag_t0 = items[0][2]
        scale = 1.0 / (self.rate * 1e9)
        wall_t0 = time.monotonic()
        if self._clock is not None:
            self._clock.start(bag_t0, wall_t0)
        sent = 0
        for topic, _msgtype, ts, raw in items:
            pub = self.pubs.get(topic)
            if pub is None:
                continue
            if not self._wait_until(wall_t0 + (ts - bag_t0) * scale, ts, stop):
                break
            if self._clock is not None:
                self._clock.publish(ts)
            pub.publish(raw)
            sent += 1
        interrupted = stop.is_set()
        self._flush()
        return PlayResult(self.playlist.bag, sent, list(self.pubs), time.monotonic() - wall_t0,
                          interrupted)

    def _wait_until(self, target: float, ts: int, stop) -> bool:
        """Sleep until ``target`` (monotonic s), publishing the clock ticks due meanwhile; False if ``stop`` was set."""
        clock = self._clock
        while True:
            now = time.monotonic()
            if clock is not None and clock.next <= min(now, target):
                clock.tick(ts)
                continue
            wake = target if clock is None else min(target, clock.next)
            if wake - now <= 0 or stop.wait(wake - now):
                break
        return not stop.is_set()

    def _flush(self) -> None:
        from rclpy.duration import Duration

        for pub in self.pubs.values():
            with contextlib.suppress(Exception):
                pub.wait_for_all_acked(Duration(seconds=1.0))
