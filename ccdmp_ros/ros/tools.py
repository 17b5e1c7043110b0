"""``ccdmp play``, ``ccdmp record`` and ``ccdmp call``: small stand-ins for the ``ros2`` CLI.

The ROS 2 wheels on PyPI have no ``ros2`` command line and no ``rosbag2_py``;
these three tools give a user what ``ros2 bag play``, ``ros2 bag record``,
``ros2 param set`` and ``ros2 service call`` give on a full install, built on
rclpy and :mod:`ccdmp_ros.io.bags`.

* ``play BAG [--rate R] [--clock]`` publishes the bag's serialized messages on
  their topics at their recorded (log-time) spacing divided by ``R``; with
  ``--clock`` it also publishes ``rosgraph_msgs/msg/Clock`` on ``/clock``
  (the bag's time, at ``--clock-rate`` Hz and just before each message).
  Before starting it waits up to ``--wait`` seconds for every topic to have a
  subscriber. Messages keep their recorded header stamps.
* ``record -o BAG TOPIC...`` subscribes (raw) to the topics as soon as their
  types are known from the graph and writes what arrives, stamped with the
  receive time, until SIGINT/SIGTERM (or ``--duration``), then closes the bag.
* ``call SERVICE [--set NODE:NAME=VALUE ...]`` sets parameters through
  ``NODE/set_parameters`` (VALUE is YAML: bool, int, float, string or list),
  then calls the ``std_srvs/srv/Trigger`` SERVICE and prints
  ``{"success": ..., "message": ...}``.

Exit status: 0 success, 1 the Trigger answered ``success: false``, 2 bad input,
refused parameters or timeouts, 130 interrupted (play, call). Errors are one
line on stderr, never a traceback.

Run standalone with ``python -m ccdmp_ros.ros.tools {play,record,call} ...``.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time

from ccdmp_ros.io import bags as bagio
from ccdmp_ros.core.errors import CCDMPError

__all__ = [
    "RosSession",
    "add_call_arguments",
    "add_play_arguments",
    "add_record_arguments",
    "call_main",
    "get_message_class",
    "main",
    "play_main",
    "record_main",
]

TRIGGER = "std_srvs/srv/Trigger"
_NAME_COUNTER = itertools.count()


def _err(msg) -> None:
    print(f"error: {msg}", file=sys.stderr, flush=True)


def _info(msg) -> None:
    print(msg, file=sys.stderr, flush=True)


def _unique_name(base: str) -> str:
    return f"{base}_{os.getpid()}_{next(_NAME_COUNTER)}"


# --------------------------------------------------------------------------- session helper


class RosSession:
    """rclpy context + one node + one executor, spun by ``spin_once`` loops.

    Parameters
    ----------
    node_name : str
        Name of the node to create.
    use_events_executor : bool
        Use ``rclpy.experimental.EventsExecutor`` when importable (default),
        else ``SingleThreadedExecutor``.

    Notes
    -----
    The context is private (other rclpy users in the process are not
    affected) and rclpy's signal handlers are not installed: the tools handle
    SIGINT/SIGTERM themselves. ``spin()`` is never used (``EventsExecutor.spin``
    hangs with timers in these wheels); :meth:`spin_once`,
    :meth:`spin_until` or :meth:`start_thread` are. :meth:`close` shuts the
    executor down before joining its thread, then the node and the context.
    Use as a context manager.
    """

    def __init__(self, node_name: str, use_events_executor: bool = True):
        import rclpy
        from rclpy.context import Context
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        try:
            rclpy.init(args=[], context=self.context, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:
            raise CCDMPError(
                f"could not start ROS 2 (is ROS_LOG_DIR or HOME writable?): {bagio._first_line(exc)}"
            ) from None
        try:
            self.node = rclpy.create_node(node_name, context=self.context)
            self.executor = _make_executor(self.context, use_events_executor)
            self.executor.add_node(self.node)
        except BaseException:
            self.context.try_shutdown()
            raise
        self._thread = None
        self._running = threading.Event()

    def spin_once(self, timeout_sec: float = 0.05) -> None:
        """Execute ready callbacks, waiting up to ``timeout_sec`` for work."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def spin_until(self, predicate, timeout_sec: float, step: float = 0.02, stop=None) -> bool:
        """Spin until ``predicate()`` is true.

        Parameters
        ----------
        predicate : callable
            Checked before each spin.
        timeout_sec : float
            Give up after this many seconds.
        step : float
            Longest single ``spin_once`` wait.
        stop : threading.Event, optional
            Give up early when set.

        Returns
        -------
        bool
            Whether the predicate became true.
        """
        end = time.monotonic() + timeout_sec
        while True:
            if predicate():
                return True
            left = end - time.monotonic()
            if left <= 0 or (stop is not None and stop.is_set()):
                return False
            self.spin_once(min(step, left))

    def start_thread(self, step: float = 0.05) -> None:
        """Spin in a background thread until :meth:`close`."""
        if self._thread is not None:
            return
        self._running.set()

        def run():
            from rclpy.executors import ExternalShutdownException

            while self._running.is_set():
                try:
                    self.executor.spin_once(timeout_sec=step)
                except (ExternalShutdownException, RuntimeError):
                    if not self._running.is_set():
                        break
                    raise

        self._thread = threading.Thread(target=run, name="ros-session-spin", daemon=True)
        self._thread.start()

    def close(self) -> None:
        """Shut down the executor, join the spin thread, destroy node and context."""
        self._running.clear()
        with contextlib.suppress(Exception):
            self.executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=2.0)
            self._thread = None
        with contextlib.suppress(Exception):
            self.node.destroy_node()
        with contextlib.suppress(Exception):
            self.context.try_shutdown()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False


def _make_executor(context, use_events_executor: bool = True):
    if use_events_executor:
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except Exception:  # not in this rclpy build
            pass
    from rclpy.executors import SingleThreadedExecutor

    return SingleThreadedExecutor(context=context)


@contextlib.contextmanager
def _stop_on_signals(stop: threading.Event):
    """Set ``stop`` on SIGINT/SIGTERM while inside (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    old = {}

    def handler(signum, frame):
        stop.set()

    for sig in (signal.SIGINT, signal.SIGTERM):
        old[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, h in old.items():
            signal.signal(sig, h)


def get_message_class(msgtype: str):
    """Import the Python class of a ROS interface type.

    Parameters
    ----------
    msgtype : str
        ``pkg/msg/Name`` (or ``pkg/srv/Name``).

    Returns
    -------
    type
        The generated message class.

    Raises
    ------
    CCDMPError
        If the type name is malformed or its package is not installed.

    Notes
    -----
    Uses ``rosidl_runtime_py.utilities.get_message`` where installed; the PyPI
    wheels do not ship it, so the same import is done here otherwise.
    """
    parts = msgtype.split("/")
    if len(parts) != 3 or not all(parts):
        raise CCDMPError(f"{msgtype!r} is not a ROS type name (pkg/msg/Name)")
    try:
        from rosidl_runtime_py.utilities import get_message

        return get_message(msgtype)
    except ImportError:
        pass
    except (AttributeError, ModuleNotFoundError, ValueError):
        raise CCDMPError(f"message type {msgtype} is not installed") from None
    import importlib

    pkg, kind, name = parts
    try:
        module = importlib.import_module(f"{pkg}.{kind}")
        cls = getattr(module, name)
    except (ImportError, AttributeError):
        raise CCDMPError(f"message type {msgtype} is not installed") from None
    return cls


def _normalise_name(name: str, what: str) -> str:
    """Make ``name`` absolute and check it is a valid ROS name."""
    name = name.strip()
    if not name:
        raise CCDMPError(f"empty {what} name")
    if not name.startswith("/"):
        name = "/" + name
    if not bagio._valid_topic_name(name):
        raise CCDMPError(f"{name!r} is not a valid ROS {what} name")
    return name


# --------------------------------------------------------------------------- QoS conversion


def _rclpy_qos_from_bag(profiles, default_depth: int = 10):
    """An rclpy QoS profile for publishing what was recorded with ``profiles``."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    depth = default_depth
    best_effort = bool(profiles)
    transient = False
    for q in profiles:
        name_r = getattr(q.reliability, "name", "")
        name_d = getattr(q.durability, "name", "")
        if name_r != "BEST_EFFORT":
            best_effort = False
        if name_d == "TRANSIENT_LOCAL":
            transient = True
        if getattr(q.history, "name", "") == "KEEP_LAST" and 0 < q.depth < 100000:
            depth = max(depth, int(q.depth))
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def _subscription_qos(publisher_infos):
    """A subscription QoS that matches every publisher (as ``ros2 bag record`` does)."""
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

    profiles = [i.qos_profile for i in publisher_infos]
    best_effort = any(p.reliability == ReliabilityPolicy.BEST_EFFORT for p in profiles)
    transient = bool(profiles) and all(
        p.durability == DurabilityPolicy.TRANSIENT_LOCAL for p in profiles
    )
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=1000,
        reliability=ReliabilityPolicy.BEST_EFFORT if best_effort else ReliabilityPolicy.RELIABLE,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if transient else DurabilityPolicy.VOLATILE,
    )


def _bag_qos_from_publishers(publisher_infos):
    """rosbags QoS profiles describing the publishers (stored as offered profiles)."""
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    out = []
    for info in publisher_infos:
        p = info.qos_profile
        out.append(
            bagio.default_qos(
                depth=p.depth if p.depth > 0 else 10,
                transient_local=p.durability == DurabilityPolicy.TRANSIENT_LOCAL,
                best_effort=p.reliability == ReliabilityPolicy.BEST_EFFORT,
            )
        )
    return out


# --------------------------------------------------------------------------- play


def add_play_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``play`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A (sub)parser.

    Returns
    -------
    argparse.ArgumentParser
        ``parser``.
    """
    parser.add_argument("bag", help="rosbag2 folder, .db3 or .mcap file")
    parser.add_argument("--rate", type=float, default=1.0, help="playback speed factor (default 1.0)")
    parser.add_argument("--clock", action="store_true", help="also publish rosgraph_msgs/Clock on /clock")
    parser.add_argument(
        "--clock-rate", type=float, default=100.0, help="/clock publishing rate in Hz (default 100)"
    )
    parser.add_argument("--topics", nargs="+", default=None, metavar="TOPIC", help="play only these topics")
    parser.add_argument(
        "--wait",
        type=float,
        default=1.0,
        metavar="S",
        help="wait up to S seconds for every topic to have a subscriber (default 1.0)",
    )
    return parser


def play_main(args) -> int:
    """Publish a bag's messages with their recorded timing.

    Parameters
    ----------
    args : argparse.Namespace
        ``bag`` (str), ``rate`` (float, default 1.0), ``clock`` (bool); optional
        ``clock_rate`` (Hz, 100), ``topics`` (list or None), ``wait`` (s, 1.0),
        ``stop_event`` (threading.Event that ends playback early).

    Returns
    -------
    int
        0 when everything was published, 2 on bad input, 130 if interrupted.
    """
    rate = float(getattr(args, "rate", 1.0))
    clock = bool(getattr(args, "clock", False))
    clock_rate = float(getattr(args, "clock_rate", 100.0) or 100.0)
    wait = float(getattr(args, "wait", 1.0))
    stop = getattr(args, "stop_event", None) or threading.Event()
    if not (math.isfinite(rate) and rate > 0):
        _err(f"--rate {rate!r} must be a positive number")
        return 2
    if clock and not (math.isfinite(clock_rate) and clock_rate > 0):
        _err(f"--clock-rate {clock_rate!r} must be a positive number")
        return 2
    try:
        topics = getattr(args, "topics", None)
        topics = [_normalise_name(t, "topic") for t in topics] if topics else None
        infos = bagio.bag_topics(args.bag)
        if topics is not None:
            missing = [t for t in topics if t not in infos]
            if missing:
                raise CCDMPError(
                    f"bag {args.bag!r} has no topic {missing[0]!r}; topics: {', '.join(infos) or 'none'}"
                )
        selected = [t for t in infos if topics is None or t in topics]
        if clock and "/clock" in selected:
            _info("note: the bag's own /clock is not played because --clock publishes /clock")
            selected.remove("/clock")
        items = [m for m in bagio.iter_raw_messages(args.bag, selected)] if selected else []
    except CCDMPError as exc:
        _err(exc)
        return 2
    if not items:
        _err(f"bag {args.bag!r} has no messages to play")
        return 2

    try:
        return _play(args, infos, selected, items, rate, clock, clock_rate, wait, stop)
    except CCDMPError as exc:
        _err(exc)
        return 2


def _play(args, infos, selected, items, rate, clock, clock_rate, wait, stop) -> int:
    from rclpy.duration import Duration
    from rclpy.qos import QoSProfile

    with _stop_on_signals(stop), RosSession(_unique_name("ccdmp_play")) as session:
        node = session.node
        pubs = {}
        for topic in selected:
            info = infos[topic]
            try:
                cls = get_message_class(info.msgtype)
            except CCDMPError as exc:
                _info(f"warning: skipping {topic}: {exc}")
                continue
            pubs[topic] = node.create_publisher(cls, topic, _rclpy_qos_from_bag(info.qos))
        if not pubs:
            _err("no topic of the bag has an installed message type")
            return 2
        clock_pub = None
        clock_msg = None
        if clock:
            from rosgraph_msgs.msg import Clock

            clock_pub = node.create_publisher(Clock, "/clock", QoSProfile(depth=10))
            clock_msg = Clock()

        session.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in pubs.values()), wait, stop=stop
        )

        bag_t0 = items[0][2]
        scale = 1.0 / (rate * 1e9)
        wall_t0 = time.monotonic()

        def publish_clock(bag_ns: int) -> None:
            clock_msg.clock.sec = bag_ns // 1_000_000_000
            clock_msg.clock.nanosec = bag_ns % 1_000_000_000
            clock_pub.publish(clock_msg)

        next_clock = wall_t0
        clock_period = 1.0 / clock_rate
        sent = 0
        for topic, _msgtype, ts, raw in items:
            pub = pubs.get(topic)
            if pub is None:
                continue
            target = wall_t0 + (ts - bag_t0) * scale
            while True:
                now = time.monotonic()
                if clock_pub is not None and next_clock <= min(now, target):
                    bag_now = bag_t0 + int(round((next_clock - wall_t0) * rate * 1e9))
                    publish_clock(min(bag_now, ts))
                    next_clock += clock_period
                    continue
                wake = target if clock_pub is None else min(target, next_clock)
                if wake - now <= 0:
                    break
                if stop.wait(wake - now):
                    break
            if stop.is_set():
                break
            if clock_pub is not None:
                publish_clock(ts)
            pub.publish(raw)
            sent += 1
        interrupted = stop.is_set()
        for pub in pubs.values():
            with contextlib.suppress(Exception):
                pub.wait_for_all_acked(Duration(seconds=1.0))
        elapsed = time.monotonic() - wall_t0
    print(
        json.dumps(
            {
                "bag": str(args.bag),
                "messages": sent,
                "topics": sorted(pubs),
                "duration_s": round(elapsed, 3),
                "interrupted": interrupted,
            }
        ),
        flush=True,
    )
    return 130 if interrupted else 0


# --------------------------------------------------------------------------- record


def add_record_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``record`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A (sub)parser.

    Returns
    -------
    argparse.ArgumentParser
        ``parser``.
    """
    parser.add_argument("-o", "--output", required=True, help="bag folder to create (must not exist)")
    parser.add_argument("topics", nargs="+", metavar="TOPIC", help="topics to record")
    parser.add_argument(
        "-s", "--storage", choices=bagio.STORAGES, default="sqlite3", help="storage plugin (default sqlite3)"
    )
    parser.add_argument(
        "--duration", type=float, default=None, metavar="S", help="stop after S seconds (default: until SIGINT/SIGTERM)"
    )
    return parser


def record_main(args) -> int:
    """Record topics into a new rosbag2 bag until interrupted.

    Parameters
    ----------
    args : argparse.Namespace
        ``output`` (str), ``topics`` (list of str); optional ``storage``
        ('sqlite3' | 'mcap'), ``duration`` (s or None), ``stop_event``
        (threading.Event that ends recording, for in-process use), ``ready_event``
        (threading.Event set once every topic is subscribed).

    Returns
    -------
    int
        0 after a clean stop (the bag is closed and readable), 2 on bad input.

    Notes
    -----
    A topic is subscribed as soon as the graph knows its type (checked every
    0.1 s), with a QoS that matches its publishers. Each message is stored
    with its receive time as log time. On stop, one JSON line with the
    message counts is printed.
    """
    stop = getattr(args, "stop_event", None) or threading.Event()
    ready = getattr(args, "ready_event", None)
    duration = getattr(args, "duration", None)
    storage = getattr(args, "storage", "sqlite3") or "sqlite3"
    try:
        topics = list(dict.fromkeys(_normalise_name(t, "topic") for t in args.topics))
        if not topics:
            raise CCDMPError("no topics to record")
        if duration is not None and not (math.isfinite(duration) and duration > 0):
            raise CCDMPError(f"--duration {duration!r} must be a positive number")
        writer = bagio.RawBagWriter(args.output, storage=storage)
    except CCDMPError as exc:
        _err(exc)
        return 2

    subs = {}
    skipped = {}
    try:
        with _stop_on_signals(stop), RosSession(_unique_name("ccdmp_record")) as session:
            node = session.node
            clock = node.get_clock()
            pending = list(topics)
            start = time.monotonic()
            next_check = start

            def make_callback(topic):
                def callback(raw):
                    writer.write(topic, clock.now().nanoseconds, raw)

                return callback

            while not stop.is_set():
                now = time.monotonic()
                if duration is not None and now - start >= duration:
                    break
                if pending and now >= next_check:
                    next_check = now + 0.1
                    known = dict(node.get_topic_names_and_types())
                    for topic in list(pending):
                        types = known.get(topic)
                        if not types:
                            continue
                        msgtype = types[0]
                        if len(types) > 1:
                            _info(f"warning: {topic} has several types {types}; recording {msgtype}")
                        pub_infos = node.get_publishers_info_by_topic(topic)
                        try:
                            cls = get_message_class(msgtype)
                            writer.add_topic(topic, msgtype, qos=_bag_qos_from_publishers(pub_infos))
                        except CCDMPError as exc:
                            _info(f"warning: not recording {topic}: {exc}")
                            skipped[topic] = str(exc)
                            pending.remove(topic)
                            continue
                        subs[topic] = node.create_subscription(
                            cls, topic, make_callback(topic), _subscription_qos(pub_infos), raw=True
                        )
                        pending.remove(topic)
                        _info(f"recording {topic} ({msgtype})")
                    if not pending and ready is not None:
                        ready.set()
                session.spin_once(0.02)
            # Drain what has already arrived.
            for _ in range(5):
                session.spin_once(0.01)
            never = [t for t in pending if t not in skipped]
    except CCDMPError as exc:
        _err(exc)
        return 2
    finally:
        writer.close()
    for topic in never:
        _info(f"warning: {topic} never appeared; nothing recorded for it")
    print(json.dumps({"bag": str(writer.path), "messages": dict(writer.counts)}), flush=True)
    return 0


# --------------------------------------------------------------------------- call


def add_call_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``call`` arguments to ``parser``.

    Parameters
    ----------
    parser : argparse.ArgumentParser
        A (sub)parser.

    Returns
    -------
    argparse.ArgumentParser
        ``parser``.
    """
    parser.add_argument("service", help="std_srvs/srv/Trigger service to call, e.g. /ccdmp/reload")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NODE:NAME=VALUE",
        help="set a parameter first (VALUE is YAML: true, 3, 2.5, text, [a, b]); repeatable",
    )
    parser.add_argument(
        "--timeout", type=float, default=10.0, metavar="S", help="seconds to wait for each service (default 10)"
    )
    return parser


def _parse_set(item: str):
    """Split ``NODE:NAME=VALUE`` into (node, name, parsed value, raw text)."""
    import yaml

    node, sep, rest = item.partition(":")
    name, sep2, text = rest.partition("=")
    if not sep or not sep2 or not node.strip() or not name.strip():
        raise CCDMPError(f"--set {item!r}: expected NODE:NAME=VALUE")
    node = _normalise_name(node, "node")
    name = name.strip()
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        value = text
    if value is None:
        raise CCDMPError(f"--set {item!r}: VALUE must not be empty or null")
    return node, name, value, text


def parameter_msg(name: str, value, text: str, current_type: int):
    """Make an ``rcl_interfaces/msg/Parameter``, matching the declared type where it helps."""
    from rcl_interfaces.msg import ParameterType
    from rclpy.parameter import Parameter

    T = ParameterType

    def is_int(v):
        return isinstance(v, int) and not isinstance(v, bool)

    if isinstance(value, dict):
        raise CCDMPError(f"parameter {name}: a mapping is not a parameter value")
    if current_type == T.PARAMETER_DOUBLE and is_int(value):
        value = float(value)
    elif current_type == T.PARAMETER_STRING and not isinstance(value, str):
        value = text.strip()
    elif isinstance(value, list):
        if any(isinstance(v, (list, dict)) or v is None for v in value):
            raise CCDMPError(f"parameter {name}: lists must hold plain values")
        if current_type == T.PARAMETER_DOUBLE_ARRAY and all(
            is_int(v) or isinstance(v, float) for v in value
        ):
            value = [float(v) for v in value]
        elif current_type == T.PARAMETER_STRING_ARRAY:
            value = [v if isinstance(v, str) else str(v) for v in value]
        elif value and all(is_int(v) or isinstance(v, float) for v in value) and any(
            isinstance(v, float) for v in value
        ):
            value = [float(v) for v in value]
        if not value:
            by_type = {
                T.PARAMETER_BOOL_ARRAY: Parameter.Type.BOOL_ARRAY,
                T.PARAMETER_INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
                T.PARAMETER_DOUBLE_ARRAY: Parameter.Type.DOUBLE_ARRAY,
                T.PARAMETER_STRING_ARRAY: Parameter.Type.STRING_ARRAY,
            }
            ptype = by_type.get(current_type, Parameter.Type.STRING_ARRAY)
            return Parameter(name, ptype, []).to_parameter_msg()
    try:
        return Parameter(name, value=value).to_parameter_msg()
    except (TypeError, ValueError, AssertionError) as exc:
        raise CCDMPError(f"parameter {name}: {value!r} is not a parameter value ({exc})") from None


#: Parameter requests unanswered for this long are sent again (setting a value twice is harmless).
PARAMETER_RESEND_S = 2.0


def call_service(session, client, request, timeout: float, what: str, stop, resend_s: float | None = None):
    """Call a service through ``session`` (a :class:`RosSession`): wait for it, send ``request``
    and spin until the answer, ``timeout`` s each; a failure is a one-line CCDMPError naming
    ``what``; ``stop`` (a threading.Event) set turns into KeyboardInterrupt.

    ``resend_s``: for idempotent services (parameters), send the request again when it has not
    been answered after that many seconds. A service can be discovered before its request reader
    has matched the client, and a request sent in that window is lost.
    """
    if not client.wait_for_service(timeout_sec=timeout):
        raise CCDMPError(f"{what}: service {client.srv_name} not available within {timeout:g} s")
    end = time.monotonic() + timeout
    while True:
        future = client.call_async(request)
        left = end - time.monotonic()
        wait = left if resend_s is None else min(resend_s, left)
        if session.spin_until(future.done, wait, stop=stop):
            break
        client.remove_pending_request(future)
        if stop.is_set():
            raise KeyboardInterrupt
        if time.monotonic() >= end:
            raise CCDMPError(f"{what}: no answer from {client.srv_name} within {timeout:g} s")
    exc = future.exception()
    if exc is not None:
        raise CCDMPError(f"{what}: call to {client.srv_name} failed: {exc}")
    return future.result()


def call_main(args) -> int:
    """Set parameters, then call a ``std_srvs/srv/Trigger`` service.

    Parameters
    ----------
    args : argparse.Namespace
        ``service`` (str), ``set`` (list of ``NODE:NAME=VALUE`` str),
        ``timeout`` (float s, default 10).

    Returns
    -------
    int
        0 if the service answered ``success: true``, 1 if ``false``; 2 on bad
        input, a refused parameter (the reason is printed), an unknown or
        wrongly typed service, or a timeout; 130 if interrupted.

    Notes
    -----
    The response is printed on stdout as ``{"success": ..., "message": ...}``.
    VALUE is parsed as YAML; when the parameter already has a type, an integer
    given for a double (``rate_hz=200``), any value given for a string, and an
    empty list given for an array are converted to that type.
    """
    from rcl_interfaces.srv import GetParameters, SetParameters
    from std_srvs.srv import Trigger

    timeout = float(getattr(args, "timeout", 10.0) or 10.0)
    stop = getattr(args, "stop_event", None) or threading.Event()
    try:
        if not (math.isfinite(timeout) and timeout > 0):
            raise CCDMPError(f"--timeout {timeout!r} must be a positive number")
        service = _normalise_name(args.service, "service")
        sets = [_parse_set(item) for item in (getattr(args, "set", None) or [])]
    except CCDMPError as exc:
        _err(exc)
        return 2
    try:
        with _stop_on_signals(stop), RosSession(_unique_name("ccdmp_call")) as session:
            node = session.node
            for node_name, name, value, text in sets:
                what = f"--set {node_name.lstrip('/')}:{name}"
                get_client = node.create_client(GetParameters, f"{node_name}/get_parameters")
                set_client = node.create_client(SetParameters, f"{node_name}/set_parameters")
                if not set_client.wait_for_service(timeout_sec=timeout):
                    raise CCDMPError(f"{what}: node {node_name} not found (no {node_name}/set_parameters)")
                current = call_service(
                    session, get_client, GetParameters.Request(names=[name]), timeout, what, stop,
                    resend_s=PARAMETER_RESEND_S,
                )
                current_type = current.values[0].type if current.values else 0
                request = SetParameters.Request(
                    parameters=[parameter_msg(name, value, text, current_type)]
                )
                response = call_service(session, set_client, request, timeout, what, stop,
                                        resend_s=PARAMETER_RESEND_S)
                result = response.results[0] if response.results else None
                if result is None or not result.successful:
                    reason = (result.reason if result is not None else "") or "no reason given"
                    raise CCDMPError(f"{what} refused: {' '.join(reason.split())}")
                _info(f"set {node_name.lstrip('/')}:{name} = {value!r}")
                node.destroy_client(get_client)
                node.destroy_client(set_client)

            def service_types():
                return dict(node.get_service_names_and_types()).get(service, [])

            end = time.monotonic() + timeout
            if not session.spin_until(lambda: bool(service_types()), timeout, stop=stop):
                if stop.is_set():
                    raise KeyboardInterrupt
                raise CCDMPError(f"service {service} not available within {timeout:g} s")
            types = service_types()
            if TRIGGER not in types:
                raise CCDMPError(f"service {service} has type {', '.join(types)}, not {TRIGGER}")
            client = node.create_client(Trigger, service)
            if not client.wait_for_service(timeout_sec=max(end - time.monotonic(), 0.1)):
                raise CCDMPError(f"service {service} not available within {timeout:g} s")
            response = call_service(session, client, Trigger.Request(), timeout, f"service {service}", stop)
    except CCDMPError as exc:
        _err(exc)
        return 2
    except KeyboardInterrupt:
        _err("interrupted")
        return 130
    print(json.dumps({"success": bool(response.success), "message": response.message}), flush=True)
    return 0 if response.success else 1


# --------------------------------------------------------------------------- standalone entry


def build_parser() -> argparse.ArgumentParser:
    """The standalone parser with subcommands ``play``, ``record`` and ``call``.

    Returns
    -------
    argparse.ArgumentParser
        The parser; each subparser's ``func`` default is its ``*_main``.
    """
    parser = argparse.ArgumentParser(
        prog="python -m ccdmp_ros.ros.tools", description="play / record rosbag2 bags, set parameters and call Trigger services"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    add_play_arguments(sub.add_parser("play", help="publish a bag's messages with their recorded timing")).set_defaults(
        func=play_main
    )
    add_record_arguments(sub.add_parser("record", help="record topics into a bag until interrupted")).set_defaults(
        func=record_main
    )
    add_call_arguments(sub.add_parser("call", help="set parameters, then call a std_srvs/Trigger service")).set_defaults(
        func=call_main
    )
    return parser


def main(argv=None) -> int:
    """Run ``play``, ``record`` or ``call`` from the command line.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit status of the subcommand.
    """
    args = build_parser().parse_args(argv)
    return args.func(args)


if __name__ == "__main__":
    sys.exit(main())
