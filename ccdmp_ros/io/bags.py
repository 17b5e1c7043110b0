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
rosbag2 input and output without rclpy, with the ``rosbags`` library.

Bags are read from a rosbag2 folder (with ``metadata.yaml``), or from a single
``.db3`` (sqlite3) or ``.mcap`` storage file, and written as rosbag2 folders
(metadata version 9, what ROS 2 Jazzy's ``ros2 bag`` writes and reads) in
sqlite3 or mcap storage, with the modes of the user's new files and folders (umask).

Pose topics
-----------
:func:`read_pose_topic` reads one ``geometry_msgs/msg/PoseStamped`` topic:

* time is the header stamp of each message; if every stamp on the topic is
  zero (a publisher that leaves stamps empty), the bag's log (receive) time is
  used instead;
* messages are sorted by that time (stable, so equal times keep bag order);
* **duplicate rule**: after sorting, a message whose time equals the time of
  the message kept before it is dropped (the first one is kept), so the
  returned times are strictly increasing; out-of-order messages are therefore
  reordered, never refused;
* every message must have the frame id of the first one and a usable pose
  (:mod:`ccdmp_ros.core.poses`: a finite position, a finite quaternion of norm
  at least ``MIN_QUATERNION_NORM``); otherwise the read is refused with the
  reason, naming the message index (0-based, in bag order on that topic);
* quaternions are normalised.

Raw messages
------------
:func:`iter_raw_messages`, :func:`bag_topics` and :class:`RawBagWriter` move
serialized CDR messages with their type names; ``ccdmp play`` and
``ccdmp record`` (:mod:`ccdmp_ros.ros.bag_player`, :mod:`ccdmp_ros.ros.recorder`) are built on them.

Every problem is raised as :class:`ccdmp_ros.core.errors.CCDMPError` with a one-line
message that names the bag and the problem.

"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
import heapq
import os
from pathlib import Path
import shutil
from typing import NamedTuple, TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.core.poses import first_pose_problem, normalize_poses
from ccdmp_ros.io.files import apply_user_modes

if TYPE_CHECKING:  # rosbags is imported when a bag is opened
    from rosbags.interfaces import Qos
    from rosbags.typesys.store import Typestore

__all__ = [
    "BAG_FILE_SUFFIXES",
    "POSE_STAMPED",
    "STORAGES",
    "TopicInfo",
    "TopicSummary",
    "BagInfo",
    "RawBagWriter",
    "bag_info",
    "bag_topics",
    "default_qos",
    "get_typestore",
    "iter_raw_messages",
    "read_pose_topic",
    "write_pose_bag",
]

POSE_STAMPED = "geometry_msgs/msg/PoseStamped"
#: Storage plugins that :func:`write_pose_bag` and :class:`RawBagWriter` accept.
STORAGES = ("sqlite3", "mcap")
#: Single-file bag storages (sqlite3, mcap); a folder holds ``metadata.yaml`` and storage files.
BAG_FILE_SUFFIXES = (".db3", ".mcap")
#: rosbag2 metadata version written (ROS 2 Jazzy writes 9).
BAG_VERSION = 9
_INFINITE = (9223372036, 854775807)  # rosbag2's "infinite" duration

_TYPESTORE = None


class TopicInfo(NamedTuple):
    """
    What a bag holds on one topic (:func:`bag_topics`).

    Attributes
    ----------
    msgtype : str
        Message type, e.g. ``geometry_msgs/msg/PoseStamped``.
    count : int
        Number of messages.
    qos : list
        Offered QoS profiles recorded for it (``rosbags.interfaces.Qos``).

    """

    msgtype: str
    count: int
    qos: list


class TopicSummary(NamedTuple):
    """
    One topic of :class:`BagInfo`: a :class:`TopicInfo` and how its messages are serialized.

    Attributes
    ----------
    msgtype : str
    count : int
    qos : list
    serialization_format : str
        ``cdr`` for every rosbag2 bag written by ROS 2.

    """

    msgtype: str
    count: int
    qos: list
    serialization_format: str


class BagInfo(NamedTuple):
    """
    What ``ccdmp bag info`` (``ros2 bag info``) reports about a bag: :func:`bag_info`.

    Attributes
    ----------
    path : str
        The bag as given.
    storage : str
        Storage plugin: ``sqlite3`` or ``mcap``.
    files : list of (str, int)
        The storage files (names relative to the bag folder) and their sizes in bytes.
    size : int
        Bytes of all storage files.
    message_count : int
    start_ns, end_ns : int or None
        Log times of the first and the last message (None in an empty bag).
    topics : dict of str to TopicSummary
        In the bag's order.
    ros_distro : str
        Recorded in the metadata (empty when unknown).
    compression : str
        ``"<format> (<mode>)"`` or empty.

    """

    path: str
    storage: str
    files: list
    size: int
    message_count: int
    start_ns: int | None
    end_ns: int | None
    topics: dict
    ros_distro: str = ""
    compression: str = ""

    @property
    def duration_ns(self) -> int:
        """Nanoseconds from the first to the last message (0 in an empty bag)."""
        return 0 if self.start_ns is None else self.end_ns - self.start_ns


def get_typestore() -> Typestore:
    """
    Return the shared ``rosbags`` type store for ROS 2 Jazzy.

    Returns
    -------
    rosbags.typesys.store.Typestore
        The ROS 2 Jazzy store (ROS 2 Humble when the installed ``rosbags`` has
        no Jazzy store). Types found later (see :class:`RawBagWriter`) are
        registered into it.

    """
    global _TYPESTORE
    if _TYPESTORE is None:
        from rosbags.typesys import get_typestore as _get
        from rosbags.typesys import Stores

        store = getattr(Stores, "ROS2_JAZZY", None) or Stores.ROS2_HUMBLE
        _TYPESTORE = _get(store)
    return _TYPESTORE


def default_qos(depth: int = 10, transient_local: bool = False, best_effort: bool = False) -> Qos:
    """
    Make a rosbags QoS profile to store as a topic's offered profile.

    Parameters
    ----------
    depth : int
        Keep-last history depth.
    transient_local : bool
        Durability transient local instead of volatile.
    best_effort : bool
        Reliability best effort instead of reliable.

    Returns
    -------
    rosbags.interfaces.Qos
        The profile, with infinite deadline, lifespan and lease duration.

    """
    from rosbags.interfaces import Qos, QosDurability, QosHistory, QosLiveliness, QosReliability, QosTime

    inf = QosTime(*_INFINITE)
    return Qos(
        history=QosHistory.KEEP_LAST,
        depth=int(depth),
        reliability=QosReliability.BEST_EFFORT if best_effort else QosReliability.RELIABLE,
        durability=QosDurability.TRANSIENT_LOCAL if transient_local else QosDurability.VOLATILE,
        deadline=inf,
        lifespan=inf,
        liveliness=QosLiveliness.AUTOMATIC,
        liveliness_lease_duration=inf,
        avoid_ros_namespace_conventions=False,
    )


# --------------------------------------------------------------------------- reading


def _resolve_bag_path(bag_path: str | os.PathLike) -> Path:
    """Check that ``bag_path`` can be a bag and return what to open."""
    path = Path(os.fspath(bag_path))
    if not path.exists():
        raise CCDMPError(f"bag {str(path)!r} does not exist")
    if path.is_dir():
        if (path / "metadata.yaml").exists():
            return path
        files = sorted(p for p in path.iterdir() if p.suffix in BAG_FILE_SUFFIXES)
        if len(files) == 1:
            return files[0]
        raise CCDMPError(
            f"bag {str(path)!r} is not a rosbag2 bag: the folder has no metadata.yaml"
            + (" and several storage files" if files else "")
        )
    if path.suffix not in BAG_FILE_SUFFIXES:
        raise CCDMPError(
            f"bag {str(path)!r} is not a rosbag2 bag: expected a folder with metadata.yaml, "
            "a .db3 or a .mcap file"
        )
    return path


def _reason(exc: BaseException) -> str:
    """Return the one-line reason of a storage library's error (a bare KeyError's message is only the key)."""
    if isinstance(exc, KeyError):
        return f"missing entry {first_line(exc)}"
    return first_line(exc)


class _OpenBag:
    """Context manager opening a rosbags Reader with one-line errors."""

    def __init__(self, bag_path: str | os.PathLike) -> None:
        self.display = str(os.fspath(bag_path))
        self.path = _resolve_bag_path(bag_path)
        self.reader = None

    def __enter__(self):
        from rosbags.rosbag2 import Reader

        try:
            reader = Reader(self.path)
            reader.open()
        except Exception as exc:  # noqa: B902 - rosbags, sqlite3 and mcap errors alike become a CCDMPError
            raise CCDMPError(
                f"bag {self.display!r} is not a readable rosbag2 bag: {_reason(exc)}"
            ) from exc
        self.reader = reader
        return reader

    def __exit__(self, *exc):
        try:
            self.reader.close()
        except Exception:  # noqa: B902 - a failed close must not hide the block's own outcome
            pass
        return False


def bag_topics(bag_path: str | os.PathLike) -> dict[str, TopicInfo]:
    """
    List the topics of a bag.

    Parameters
    ----------
    bag_path : str or os.PathLike
        rosbag2 folder, ``.db3`` or ``.mcap`` file.

    Returns
    -------
    dict of str to TopicInfo
        Topic name -> (msgtype, message count, offered QoS profiles), in the
        bag's order.

    Raises
    ------
    CCDMPError
        If the path is missing or not a readable bag.

    """
    bag = _OpenBag(bag_path)
    with bag as reader:
        return _topics_of(reader)


def _topics_of(reader, summary: bool = False) -> dict:
    """Return ``{topic: TopicInfo}`` of an open reader (``TopicSummary`` with the format when ``summary``)."""
    out: dict = {}
    for conn in reader.connections:
        qos = list(getattr(conn.ext, "offered_qos_profiles", []) or [])
        fmt = getattr(conn.ext, "serialization_format", "cdr") or "cdr"
        prev = out.get(conn.topic)
        msgtype, count = (conn.msgtype, conn.msgcount) if prev is None else (prev.msgtype, prev.count + conn.msgcount)
        qos = qos if prev is None else prev.qos + qos
        out[conn.topic] = TopicSummary(msgtype, count, qos, fmt) if summary else TopicInfo(msgtype, count, qos)
    return out


def _storage_files(path: Path) -> tuple[str, list[tuple[str, int]], str]:
    """Return the storage plugin, the storage files with their sizes, and the ROS distro of a bag path."""
    if path.is_dir():
        import yaml

        try:
            meta = yaml.safe_load((path / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
            names = [Path(p).name for p in meta["relative_file_paths"]]
            storage = str(meta["storage_identifier"])
        except (OSError, yaml.YAMLError, KeyError, TypeError) as exc:
            raise CCDMPError(f"bag {str(path)!r}: unreadable metadata.yaml: {first_line(exc)}") from exc
        files = [(n, (path / n).stat().st_size if (path / n).exists() else 0) for n in names]
        return storage, files, str(meta.get("ros_distro") or "")
    storage = "mcap" if path.suffix == ".mcap" else "sqlite3"
    return storage, [(path.name, path.stat().st_size)], ""


def bag_info(bag_path: str | os.PathLike) -> BagInfo:
    """
    Describe a bag as ``ros2 bag info`` does: storage, files, size, duration, start and end, topics.

    Parameters
    ----------
    bag_path : str or os.PathLike
        rosbag2 folder, ``.db3`` or ``.mcap`` file.

    Raises
    ------
    CCDMPError
        If the path is missing or not a readable bag.

    """
    bag = _OpenBag(bag_path)
    with bag as reader:
        count = int(reader.message_count)
        # rosbags' end time is one nanosecond after the last message
        start, end = (int(reader.start_time), int(reader.end_time) - 1) if count else (None, None)
        topics = _topics_of(reader, summary=True)
        mode = reader.compression_mode or ""
        compression = f"{reader.compression_format} ({mode})" if mode else ""
    storage, files, distro = _storage_files(bag.path)
    return BagInfo(bag.display, storage, files, sum(size for _, size in files), count, start, end, topics,
                   distro, compression)


def iter_raw_messages(bag_path: str | os.PathLike,
                      topics: Iterable[str] | None = None) -> Iterator[tuple[str, str, int, bytes]]:
    """
    Iterate over the serialized messages of a bag in log-time order.

    The messages are read and sorted when iteration starts (bags of a
    demonstration fit in memory); equal log times keep the bag's order.

    Parameters
    ----------
    bag_path : str or os.PathLike
        rosbag2 folder, ``.db3`` or ``.mcap`` file.
    topics : iterable of str, optional
        Only these topics (all if None). Topics the bag lacks are refused.

    Yields
    ------
    topic : str
    msgtype : str
    timestamp_ns : int
        Log (receive) time in nanoseconds.
    rawdata : bytes
        The CDR-serialized message, as ``rclpy.serialization`` takes it.

    Raises
    ------
    CCDMPError
        If the path is missing or not a readable bag, or a topic is missing.

    """
    bag = _OpenBag(bag_path)
    with bag as reader:
        conns = reader.connections
        if topics is not None:
            wanted = set(topics)
            present = {c.topic for c in conns}
            missing = sorted(wanted - present)
            if missing:
                raise CCDMPError(
                    f"bag {bag.display!r} has no topic {missing[0]!r}; "
                    f"topics: {', '.join(sorted(present)) or 'none'}"
                )
            conns = [c for c in conns if c.topic in wanted]
        if not conns:
            return
        try:
            stream = reader.messages(connections=conns)
            # rosbags yields per storage file; merge so the order is global log time.
            items = sorted(
                ((ts, i, c.topic, c.msgtype, bytes(raw)) for i, (c, ts, raw) in enumerate(stream)),
                key=lambda item: (item[0], item[1]),
            )
        except CCDMPError:
            raise
        except Exception as exc:  # noqa: B902 - any rosbags/storage error becomes a CCDMPError, chained
            raise CCDMPError(
                f"bag {bag.display!r} could not be read: {_reason(exc)}"
            ) from exc
    for ts, _, topic, msgtype, raw in items:
        yield topic, msgtype, ts, raw


def read_pose_topic(bag_path: str | os.PathLike,
                    topic: str) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """
    Read a ``geometry_msgs/msg/PoseStamped`` topic from a bag.

    Parameters
    ----------
    bag_path : str or os.PathLike
        rosbag2 folder (sqlite3 or mcap storage), ``.db3`` or ``.mcap`` file.
    topic : str
        Topic name, e.g. ``/partner/pose``.

    Returns
    -------
    t : numpy.ndarray
        Shape (N,), seconds, strictly increasing (header stamps, or log time
        when all stamps are zero; see the module docstring for the sorting and
        duplicate rule).
    poses : numpy.ndarray
        Shape (N, 7): ``x, y, z, qx, qy, qz, qw`` with unit quaternions.
    frame_id : str
        The frame id of the messages.

    Raises
    ------
    CCDMPError
        If the path is missing or not a bag, the topic is missing (the message
        lists the topics there are), has another type, has no messages, or a
        message has NaN/Inf, a zero quaternion or another frame id (the
        message names its index).

    """
    bag = _OpenBag(bag_path)
    where = f"bag {bag.display!r}: topic {topic!r}"
    with bag as reader:
        conns = _pose_connections(bag, reader, topic)
        messages = _read_pose_messages(where, reader, conns)
    if not messages.rows:
        raise CCDMPError(f"{where} has no messages")
    return _pose_series(where, messages)


class _PoseMessages(NamedTuple):
    """The fields of a topic's PoseStamped messages, in the order the bag returned them."""

    stamps: list[int]     # header stamps (ns)
    logtimes: list[int]   # log (receive) times (ns)
    rows: list[tuple]     # x, y, z, qx, qy, qz, qw as received
    frames: list[str]


def _pose_connections(bag: _OpenBag, reader, topic: str) -> list:
    """Return the reader's connections of ``topic``, refused unless they exist and are all PoseStamped."""
    infos = _topics_of(reader)
    if topic not in infos:
        listing = ", ".join(f"{k} ({v.msgtype})" for k, v in infos.items()) or "none"
        raise CCDMPError(f"bag {bag.display!r} has no topic {topic!r}; topics: {listing}")
    conns = [c for c in reader.connections if c.topic == topic]
    types = sorted({c.msgtype for c in conns})
    if types != [POSE_STAMPED]:
        raise CCDMPError(
            f"bag {bag.display!r}: topic {topic!r} has type {', '.join(types)}, "
            f"expected {POSE_STAMPED}"
        )
    return conns


def _read_pose_messages(where: str, reader, conns: list) -> _PoseMessages:
    store = get_typestore()
    out = _PoseMessages([], [], [], [])
    try:
        for _, ts, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, POSE_STAMPED)
            st = msg.header.stamp
            out.stamps.append(st.sec * 1_000_000_000 + st.nanosec)
            out.logtimes.append(ts)
            p = msg.pose.position
            q = msg.pose.orientation
            out.rows.append((p.x, p.y, p.z, q.x, q.y, q.z, q.w))
            out.frames.append(msg.header.frame_id)
    except Exception as exc:  # noqa: B902 - any deserialization error becomes a CCDMPError, chained
        raise CCDMPError(f"{where} could not be read: {_reason(exc)}") from exc
    return out


def _pose_series(where: str, m: _PoseMessages) -> tuple[NDArray[np.float64], NDArray[np.float64], str]:
    """
    Return the times (s), unit-quaternion poses and the frame id of a topic's messages.

    See the module docstring: bag order, one frame, usable poses, header stamps or log times,
    sorted, no duplicates.
    """
    # Bag order is log-time order (several storage files are merged here).
    logtimes = np.asarray(m.logtimes, dtype=np.int64)
    order = np.argsort(logtimes, kind="stable")
    frame_id = _one_frame(where, [m.frames[i] for i in order])
    poses = np.asarray(m.rows, dtype=float)[order]
    found = first_pose_problem(poses)
    if found is not None:
        raise CCDMPError(f"{where} message {found[0]} {found[1]}")
    stamps = np.asarray(m.stamps, dtype=np.int64)[order]
    times_ns = logtimes[order] if not stamps.any() else stamps
    order = np.argsort(times_ns, kind="stable")
    times_ns, poses = times_ns[order], normalize_poses(poses[order])
    keep = np.ones(len(times_ns), dtype=bool)
    keep[1:] = times_ns[1:] != times_ns[:-1]
    times_ns = times_ns[keep]
    t = (times_ns // 1_000_000_000).astype(float) + (times_ns % 1_000_000_000) * 1e-9
    return t, np.ascontiguousarray(poses[keep]), frame_id


def _one_frame(where: str, frames: list[str]) -> str:
    """Return the frame id of every message, refused when one differs from message 0's."""
    for i, f in enumerate(frames):
        if f != frames[0]:
            raise CCDMPError(f"{where} message {i} has frame_id {f!r}, message 0 has {frames[0]!r}")
    return frames[0]


# --------------------------------------------------------------------------- writing


def _check_storage(storage: str):
    from rosbags.rosbag2 import StoragePlugin

    if storage not in STORAGES:
        raise CCDMPError(f"storage {storage!r} is not one of {', '.join(STORAGES)}")
    return StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3


def _check_new_bag_path(bag_path: str | os.PathLike) -> Path:
    path = Path(os.fspath(bag_path))
    if path.exists():
        raise CCDMPError(f"bag {str(path)!r} exists already; not overwriting it")
    if not path.parent.exists():
        raise CCDMPError(f"bag {str(path)!r}: folder {str(path.parent)!r} does not exist")
    return path


def _stamp_ns(t: float) -> int:
    return int(round(float(t) * 1e9))


def _validate_pose_series(topic: str, series: object) -> tuple[np.ndarray, np.ndarray, str]:
    """``(t, poses, frame_id)`` checked for writing: stamps (ns), poses (N, 7) and the frame id."""
    if not isinstance(topic, str) or not topic.startswith("/"):
        raise CCDMPError(f"topic {topic!r} must be a string starting with '/'")
    t, poses, frame_id = _unpacked_series(topic, series)
    _check_write_times(topic, t)
    found = first_pose_problem(poses)
    if found is not None:
        raise CCDMPError(f"topic {topic!r}: pose {found[0]} {found[1]}")
    ns = np.array([_stamp_ns(x) for x in t], dtype=np.int64)
    if ns.size > 1 and not (np.diff(ns) > 0).all():
        i = int(np.argmax(np.diff(ns) <= 0)) + 1
        raise CCDMPError(f"topic {topic!r}: times {i - 1} and {i} are equal at nanosecond resolution")
    return ns, poses, frame_id


def _unpacked_series(topic: str, series: object) -> tuple[np.ndarray, np.ndarray, str]:
    try:
        t, poses, frame_id = series
    except (TypeError, ValueError) as exc:
        raise CCDMPError(f"topic {topic!r}: expected a tuple (t, poses, frame_id)") from exc
    t = np.asarray(t, dtype=float)
    poses = np.asarray(poses, dtype=float)
    if t.ndim != 1 or poses.shape != (t.shape[0], 7):
        raise CCDMPError(
            f"topic {topic!r}: t has shape {t.shape} and poses {poses.shape}, "
            "expected (N,) and (N, 7)"
        )
    if t.size == 0:
        raise CCDMPError(f"topic {topic!r}: no samples to write")
    if not isinstance(frame_id, str):
        raise CCDMPError(f"topic {topic!r}: frame_id {frame_id!r} is not a string")
    return t, poses, frame_id


def _check_write_times(topic: str, t: np.ndarray) -> None:
    if not np.isfinite(t).all() or (t < 0).any():
        i = int(np.argmax(~np.isfinite(t) | (t < 0)))
        raise CCDMPError(f"topic {topic!r}: time {i} ({float(t[i])!r}) is not a finite time >= 0")
    if t.size > 1 and not (np.diff(t) > 0).all():
        i = int(np.argmax(np.diff(t) <= 0)) + 1
        raise CCDMPError(f"topic {topic!r}: time {i} ({float(t[i])!r}) is not after the one before it")


def write_pose_bag(bag_path: str | os.PathLike, topics: dict, storage: str = "sqlite3") -> Path:
    """
    Write ``geometry_msgs/msg/PoseStamped`` topics into a new rosbag2 bag.

    Parameters
    ----------
    bag_path : str or os.PathLike
        Folder to create (must not exist; its parent must).
    topics : dict
        ``{topic: (t, poses, frame_id)}`` with ``t`` (N,) seconds >= 0,
        strictly increasing, and ``poses`` (N, 7) ``x, y, z, qx, qy, qz, qw``.
        Each message's header stamp and log time are both ``t``; poses are
        written as given (not normalised).
    storage : {'sqlite3', 'mcap'}
        Storage plugin.

    Returns
    -------
    pathlib.Path
        The bag folder.

    Raises
    ------
    CCDMPError
        On bad input (checked before anything is written) or a write failure
        (the partial bag is removed).

    """
    plugin = _check_storage(storage)
    path = _check_new_bag_path(bag_path)
    if not isinstance(topics, dict) or not topics:
        raise CCDMPError("write_pose_bag needs a non-empty dict {topic: (t, poses, frame_id)}")
    checked = {topic: _validate_pose_series(topic, series) for topic, series in topics.items()}

    from rosbags.rosbag2 import Writer

    store = get_typestore()
    PoseStamped = store.types[POSE_STAMPED]
    Header = store.types["std_msgs/msg/Header"]
    Time = store.types["builtin_interfaces/msg/Time"]
    Pose = store.types["geometry_msgs/msg/Pose"]
    Point = store.types["geometry_msgs/msg/Point"]
    Quaternion = store.types["geometry_msgs/msg/Quaternion"]

    def messages(topic, ns, poses, frame_id):
        for k in range(len(ns)):
            p = poses[k]
            msg = PoseStamped(
                header=Header(
                    stamp=Time(sec=int(ns[k] // 1_000_000_000), nanosec=int(ns[k] % 1_000_000_000)),
                    frame_id=frame_id,
                ),
                pose=Pose(
                    position=Point(x=float(p[0]), y=float(p[1]), z=float(p[2])),
                    orientation=Quaternion(x=float(p[3]), y=float(p[4]), z=float(p[5]), w=float(p[6])),
                ),
            )
            yield int(ns[k]), topic, msg

    try:
        writer = Writer(path, version=BAG_VERSION, storage_plugin=plugin)
        writer.open()
        try:
            conns = {
                topic: writer.add_connection(
                    topic, POSE_STAMPED, typestore=store, offered_qos_profiles=[default_qos()]
                )
                for topic in checked
            }
            streams = [messages(topic, *vals) for topic, vals in checked.items()]
            for ts, topic, msg in heapq.merge(*streams, key=lambda item: item[0]):
                writer.write(conns[topic], ts, store.serialize_cdr(msg, POSE_STAMPED))
        finally:
            writer.close()
        apply_user_modes(path)
    except Exception as exc:  # noqa: B902 - no partial bag is left; any error becomes a CCDMPError, chained
        shutil.rmtree(path, ignore_errors=True)
        raise CCDMPError(f"bag {str(path)!r} could not be written: {first_line(exc)}") from exc
    return path


def _write_metadata_so_far(writer) -> None:
    """
    Write ``metadata.yaml`` (rosbag2 version :data:`BAG_VERSION`) for what the open rosbags ``writer`` holds.

    The fields rosbags' own ``Writer.close`` writes (its counts, times, connections and offered QoS),
    for a sqlite3 bag still being written; written to a temporary file and renamed over the last one.
    """
    import yaml
    from rosbags.rosbag2.metadata import dump_qos_v9

    storage_file = writer.storage.path.name
    count = sum(writer.counts.values())
    start = writer.min_timestamp if count else 0
    duration = max(0, writer.max_timestamp - writer.min_timestamp) if count else 0
    info = {
        "version": writer.version,
        "storage_identifier": "sqlite3",
        "relative_file_paths": [storage_file],
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": count,
        "topics_with_message_count": [
            {"topic_metadata": {"name": c.topic, "type": c.msgtype,
                                "serialization_format": c.ext.serialization_format,
                                "offered_qos_profiles": dump_qos_v9(c.ext.offered_qos_profiles),
                                "type_description_hash": c.digest},
             "message_count": writer.counts[c.id]}
            for c in writer.connections],
        "compression_format": "",
        "compression_mode": "",
        "files": [{"path": storage_file, "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration}, "message_count": count}],
        "custom_data": writer.custom_data or None,
        "ros_distro": "rosbags",
    }
    tmp = writer.metapath.with_suffix(".yaml.tmp")
    tmp.write_text(yaml.safe_dump({"rosbag2_bagfile_information": info}, default_flow_style=False), "utf-8")
    tmp.replace(writer.metapath)


def _find_msg_definition(msgtype: str) -> str | None:
    """Find the .msg text of a message type in the ament prefixes."""
    pkg, _, name = msgtype.partition("/msg/")
    if not name:
        return None
    prefixes = [p for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p]
    import sys

    prefixes.append(sys.prefix)
    for prefix in prefixes:
        candidate = Path(prefix) / "share" / pkg / "msg" / f"{name}.msg"
        if candidate.is_file():
            return candidate.read_text()
    return None


def _ensure_type(store, msgtype: str, _seen=None) -> None:
    """Register ``msgtype`` (and what it uses) into ``store`` from the installed .msg files."""
    if msgtype in store.types:
        return
    seen = set() if _seen is None else _seen
    if msgtype in seen:
        return
    seen.add(msgtype)
    text = _find_msg_definition(msgtype)
    if text is None:
        raise CCDMPError(f"message type {msgtype!r} is unknown: no definition found")
    from rosbags.typesys import get_types_from_msg

    types = get_types_from_msg(text, msgtype)

    def names(obj):
        if isinstance(obj, str):
            if "/msg/" in obj:
                yield obj
        elif isinstance(obj, (tuple, list)):
            for item in obj:
                yield from names(item)
        elif hasattr(obj, "__iter__") and not isinstance(obj, (bytes, dict)):
            for item in obj:
                yield from names(item)

    for dep in set(names(list(types.values()))):
        if dep != msgtype:
            _ensure_type(store, dep, seen)
    store.register(types)


class RawBagWriter:
    """
    Write serialized (CDR) messages of any type into a new rosbag2 bag.

    Parameters
    ----------
    bag_path : str or os.PathLike
        Folder to create (must not exist; its parent must).
    storage : {'sqlite3', 'mcap'}
        Storage plugin.

    Notes
    -----
    Use as a context manager, or call :meth:`close` (which writes the final
    ``metadata.yaml``; each :meth:`flush` of a sqlite3 bag writes one for what it
    committed) when done. Topics are added with :meth:`add_topic` before their
    first :meth:`write`.

    """

    def __init__(self, bag_path: str | os.PathLike, storage: str = "sqlite3") -> None:
        from rosbags.rosbag2 import Writer

        plugin = _check_storage(storage)
        self.path = _check_new_bag_path(bag_path)
        self._store = get_typestore()
        self._writer = Writer(self.path, version=BAG_VERSION, storage_plugin=plugin)
        try:
            self._writer.open()
        except Exception as exc:  # noqa: B902 - any rosbags/storage error becomes a CCDMPError, chained
            raise CCDMPError(f"bag {str(self.path)!r} could not be created: {first_line(exc)}") from exc
        self._conns: dict[str, object] = {}
        #: Messages written per topic.
        self.counts: dict[str, int] = {}
        self._closed = False

    def add_topic(self, topic: str, msgtype: str, qos: Iterable | None = None) -> None:
        """
        Declare a topic and its message type.

        Parameters
        ----------
        topic : str
            Topic name.
        msgtype : str
            Message type, e.g. ``std_msgs/msg/String``. Its definition comes
            from the Jazzy type store or the installed ``.msg`` files.
        qos : list of rosbags.interfaces.Qos, optional
            Offered QoS profiles to store (default: one reliable, volatile,
            keep-last 10 profile).

        Raises
        ------
        CCDMPError
            If the topic was added already or the type is unknown.

        """
        if topic in self._conns:
            raise CCDMPError(f"topic {topic!r} was added to bag {str(self.path)!r} already")
        _ensure_type(self._store, msgtype)
        try:
            conn = self._writer.add_connection(
                topic,
                msgtype,
                typestore=self._store,
                offered_qos_profiles=list(qos) if qos else [default_qos()],
            )
        except Exception as exc:  # noqa: B902 - any rosbags error becomes a CCDMPError, chained
            raise CCDMPError(f"topic {topic!r} could not be added: {first_line(exc)}") from exc
        self._conns[topic] = conn
        self.counts[topic] = 0

    def write(self, topic: str, timestamp_ns: int, rawdata: bytes) -> None:
        """
        Write one serialized message.

        Parameters
        ----------
        topic : str
            A topic declared with :meth:`add_topic`.
        timestamp_ns : int
            Log time in nanoseconds.
        rawdata : bytes
            CDR-serialized message.

        """
        conn = self._conns.get(topic)
        if conn is None:
            raise CCDMPError(f"topic {topic!r} was not added to bag {str(self.path)!r}")
        self._writer.write(conn, int(timestamp_ns), bytes(rawdata))
        self.counts[topic] += 1

    def flush(self) -> None:
        """
        Make the messages written so far outlive the process: a bag whose writer dies after this reads up to here.

        sqlite3 storage commits its transaction, then ``metadata.yaml`` is written (replaced at once) for
        what was committed: a recording killed after this is a whole rosbag2 bag, which rosbags, ``ros2
        bag`` and every ``ccdmp`` verb open as it is, up to this flush (messages written after it and
        committed by a later transaction are in the ``.db3`` too; the metadata's counts are those of
        the flush). :meth:`close` writes the final one. mcap storage has its index written at
        :meth:`close` only: there is nothing to do.
        """
        conn = getattr(self._writer.storage, "conn", None) if not self._closed else None
        if conn is not None:
            try:
                conn.commit()
                _write_metadata_so_far(self._writer)
            except Exception as exc:  # noqa: B902 - sqlite3 and file errors (a full disk) become a CCDMPError
                raise CCDMPError(f"bag {str(self.path)!r}: cannot write its messages ({first_line(exc)})") from exc

    def close(self) -> None:
        """Finish the bag (writes ``metadata.yaml``, gives it the user's file modes); safe to call twice."""
        if not self._closed:
            self._closed = True
            self._writer.close()
            try:
                apply_user_modes(self.path)
            except OSError as exc:
                raise CCDMPError(f"bag {str(self.path)!r}: cannot set its file modes ({exc.strerror})") from exc

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False
