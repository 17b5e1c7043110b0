"""Plumbing shared by the ccdmp_ros nodes: parameters, QoS, warnings, the spin loop.

Parameters
----------
Every node parameter is declared from a :class:`ParamSpec` with a
``rcl_interfaces/msg/ParameterDescriptor`` (description, constraints, read-only flag) and is
validated in an ``add_on_set_parameters_callback``: a bad value -- at start-up from
``--ros-args -p`` or at run time through the parameter services -- is refused with
``SetParametersResult(successful=False, reason='<name> must be ..., got ...')``. Accepted
changes are handed to the node after they are stored (``add_post_set_parameters_callback``),
so validation has no side effects. Floating-point parameters accept integers too
(``-p rate_hz:=200`` works); they are read back as ``float``.

QoS
---
The pose streams (partner poses, tracked leader, follower goals) run at 100 Hz to 1 kHz. Only
the newest sample matters to a control loop, and a retransmitted old pose is worth nothing:

* :data:`STREAM_PUB_QOS` -- publishers: RELIABLE, KEEP_LAST 10, VOLATILE. A reliable writer
  matches both reliable and best-effort readers, so ``ros2 topic echo``, ``ros2 bag record``
  and any controller can subscribe.
* :data:`STREAM_SUB_QOS` -- subscribers: BEST_EFFORT, KEEP_LAST 10, VOLATILE. A best-effort
  reader matches every writer (a motion-capture driver publishing with the sensor-data profile
  as well as a reliable one) and never waits for retransmissions. On localhost, where these nodes
  run, nothing is lost in practice (measured: no loss at 1 kHz).
* :func:`recording_qos` -- the recorder adapts to the publishers it finds, as ``ros2 bag
  record`` does: reliable when every current publisher is reliable, else best effort; deep
  history so that nothing is dropped while the recorder is busy.
* Services use the rclpy defaults (reliable, services profile).

Spinning
--------
:func:`run_node` spins with ``rclpy.experimental.EventsExecutor`` (falls back to
``SingleThreadedExecutor``) in a ``while context.ok(): executor.spin_once(timeout_sec=...)``
loop: ``EventsExecutor.spin()`` hangs once a timer exists in these wheels, and
``MultiThreadedExecutor`` collapses at 1 kHz on two cores. ``rclpy.init`` installs the rclpy
SIGINT and SIGTERM handlers, which shut the context down; the loop then ends, the executor is
shut down and the node destroyed, and the process exits with status 0.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from ccdmp_ros.core.errors import CCDMPError

__all__ = [
    "STREAM_PUB_QOS",
    "STREAM_SUB_QOS",
    "ParamSpec",
    "DescribedParameters",
    "Throttle",
    "check_positive",
    "check_non_negative",
    "check_one_of",
    "check_non_empty",
    "check_topic",
    "check_topic_list",
    "check_int_range",
    "make_executor",
    "spin_loop",
    "run_node",
    "node_main",
    "recording_qos",
    "ros_now_s",
]

#: Publishers of the pose streams (see the module docstring).
STREAM_PUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Subscribers of the pose streams (see the module docstring).
STREAM_SUB_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


def recording_qos(node, topic: str, depth: int = 1000) -> QoSProfile:
    """QoS for recording ``topic``, adapted to its current publishers.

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
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.VOLATILE,
    )


def ros_now_s(node) -> float:
    """The node's ROS time (simulated when ``use_sim_time`` is true) in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9


# --------------------------------------------------------------------------- parameter checks
# Each check takes the value and returns None when it is acceptable, else the tail of a
# one-line reason ("must be ..., got ..."); the parameter name is prefixed by the caller.


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def check_positive(maximum: float | None = None) -> Callable[[Any], str | None]:
    """Check: a finite number > 0 (and <= ``maximum`` if given)."""

    def check(v):
        if not _is_number(v) or not math.isfinite(v) or v <= 0:
            return f"must be a finite number > 0, got {v!r}"
        if maximum is not None and v > maximum:
            return f"must be at most {maximum:g}, got {v!r}"
        return None

    return check


def check_non_negative(maximum: float | None = None) -> Callable[[Any], str | None]:
    """Check: a finite number >= 0 (and <= ``maximum`` if given)."""

    def check(v):
        if not _is_number(v) or not math.isfinite(v) or v < 0:
            return f"must be a finite number >= 0, got {v!r}"
        if maximum is not None and v > maximum:
            return f"must be at most {maximum:g}, got {v!r}"
        return None

    return check


def check_int_range(minimum: int, maximum: int) -> Callable[[Any], str | None]:
    """Check: an integer in ``[minimum, maximum]``."""

    def check(v):
        if not isinstance(v, int) or isinstance(v, bool) or not minimum <= v <= maximum:
            return f"must be an integer in [{minimum}, {maximum}], got {v!r}"
        return None

    return check


def check_one_of(*choices: str) -> Callable[[Any], str | None]:
    """Check: one of the given strings."""

    def check(v):
        if v not in choices:
            return f"must be one of {', '.join(choices)}, got {v!r}"
        return None

    return check


def check_non_empty(v) -> str | None:
    """Check: a non-empty string without surrounding white space."""
    if not isinstance(v, str) or not v or v.strip() != v:
        return f"must be a non-empty string without surrounding spaces, got {v!r}"
    return None


def _topic_reason(v) -> str | None:
    from rclpy.exceptions import InvalidTopicNameException
    from rclpy.validate_topic_name import validate_topic_name

    if not isinstance(v, str) or not v:
        return f"must be a topic name, got {v!r}"
    try:
        validate_topic_name(v)
    except InvalidTopicNameException as exc:
        return f"must be a valid topic name, got {v!r} ({str(exc).splitlines()[0]})"
    return None


def check_topic(allow_empty: bool = False) -> Callable[[Any], str | None]:
    """Check: a valid ROS topic name (or the empty string if ``allow_empty``)."""

    def check(v):
        if allow_empty and v == "":
            return None
        return _topic_reason(v)

    return check


def check_topic_list(v) -> str | None:
    """Check: a non-empty list of distinct valid topic names."""
    if not isinstance(v, (list, tuple)) or len(v) == 0:
        return f"must be a non-empty list of topic names, got {v!r}"
    for name in v:
        reason = _topic_reason(name)
        if reason is not None:
            return f"has an entry that {reason}"
    if len(set(v)) != len(v):
        return f"must not list a topic twice, got {list(v)!r}"
    return None


# --------------------------------------------------------------------------- parameters


@dataclass(frozen=True)
class ParamSpec:
    """Declaration of one node parameter.

    Attributes
    ----------
    name : str
        Parameter name.
    default : Any
        Default value; its type is the parameter's type (a float default makes a number
        parameter that also accepts integers).
    description : str
        One sentence for ``ros2 param describe``.
    check : callable, optional
        ``check(value) -> str | None``: the reason the value is refused (without the name).
    read_only : bool
        Settable only at start-up (``--ros-args -p`` or a parameter file).
    constraints : str
        Human-readable constraints for the descriptor; derived from ``check`` when empty.
    """

    name: str
    default: Any
    description: str
    check: Callable[[Any], str | None] | None = None
    read_only: bool = False
    constraints: str = ""

    @property
    def is_number(self) -> bool:
        """True for floating-point parameters (which accept integers)."""
        return isinstance(self.default, float)

    def descriptor(self) -> ParameterDescriptor:
        """The ``ParameterDescriptor`` declared for this parameter."""
        d = ParameterDescriptor(
            name=self.name,
            description=self.description,
            read_only=self.read_only,
            additional_constraints=self.constraints,
        )
        if self.is_number:
            # Dynamic typing so that an integer value is accepted; the check keeps it a number.
            d.dynamic_typing = True
            d.type = ParameterType.PARAMETER_DOUBLE
        return d

    def reason(self, value) -> str | None:
        """One-line reason why ``value`` is refused, or None."""
        if self.is_number and not _is_number(value):
            return f"{self.name} must be a number, got {value!r}"
        if self.check is not None:
            tail = self.check(value)
            if tail is not None:
                return f"{self.name} {tail}"
        return None

    def coerce(self, value):
        """The value as the node uses it (float for number parameters, list for arrays)."""
        if self.is_number:
            return float(value)
        if isinstance(self.default, list):
            return list(value)
        return value


class DescribedParameters:
    """Declares, validates and tracks a node's parameters.

    Parameters
    ----------
    node : rclpy.node.Node
        The node.
    specs : iterable of ParamSpec
        The parameters.
    on_change : callable, optional
        ``on_change(changed: dict[str, Any])`` called after accepted run-time changes (with
        coerced values), in the executor thread. Not called for the initial declaration.

    Raises
    ------
    rclpy.exceptions.InvalidParameterValueException
        At construction, if a start-up override is refused (the reason is in the message).
    """

    def __init__(self, node, specs: Iterable[ParamSpec], on_change=None):
        self._node = node
        self._specs: dict[str, ParamSpec] = {s.name: s for s in specs}
        self._on_change = None
        self.values: dict[str, Any] = {}
        node.add_on_set_parameters_callback(self._validate)
        for spec in self._specs.values():
            p = node.declare_parameter(spec.name, spec.default, spec.descriptor())
            self.values[spec.name] = spec.coerce(p.value)
        node.add_post_set_parameters_callback(self._stored)
        self._on_change = on_change

    def __getitem__(self, name: str):
        return self.values[name]

    def _validate(self, parameters) -> SetParametersResult:
        for p in parameters:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            reason = spec.reason(p.value)
            if reason is not None:
                return SetParametersResult(successful=False, reason=reason)
        return SetParametersResult(successful=True)

    def _stored(self, parameters) -> None:
        changed = {}
        for p in parameters:
            spec = self._specs.get(p.name)
            if spec is None:
                continue
            value = spec.coerce(p.value)
            self.values[p.name] = value
            changed[p.name] = value
        if changed and self._on_change is not None:
            self._on_change(changed)

    def set(self, name: str, value) -> None:
        """Set a parameter from inside the node (validated like any other change).

        Raises
        ------
        CCDMPError
            If the value is refused.
        """
        from rclpy.parameter import Parameter

        result = self._node.set_parameters([Parameter(name, value=value)])[0]
        if not result.successful:
            raise CCDMPError(result.reason)


# --------------------------------------------------------------------------- warnings


class Throttle:
    """Rate-limited warnings that report how many were suppressed.

    Parameters
    ----------
    logger : rclpy logger
        Where warnings go.
    period_s : float
        At most one warning per key per period (wall clock, so it also limits output under
        simulated time).
    """

    def __init__(self, logger, period_s: float = 2.0):
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def warn(self, key: str, message: str) -> None:
        """Count an event of kind ``key`` and log ``message`` unless throttled."""
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self._period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        if n:
            message = f"{message} ({n} more like this in the last {now - last:.1f} s)"
        self._logger.warning(message)


# --------------------------------------------------------------------------- spinning


def make_executor(kind: str = "events", context=None):
    """Create an executor.

    Parameters
    ----------
    kind : {"events", "single"}
        ``events``: ``rclpy.experimental.EventsExecutor`` (a third of the CPU of the
        single-threaded one at 1 kHz), falling back to ``SingleThreadedExecutor`` if it is
        unavailable; ``single``: ``SingleThreadedExecutor``.
    context : rclpy.context.Context, optional
        Context (default: the global one).
    """
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except (ImportError, AttributeError, RuntimeError):
            pass
    return SingleThreadedExecutor(context=context)


class ControlLoop:
    """A fixed-rate callback on a node's ROS clock.

    Until :meth:`take_over` it is an ordinary rclpy timer, so a node spun by any executor (the
    in-process tests, a user's own executor) ticks as usual. :func:`run_node` takes it over when
    the node runs on system time: the spin loop then calls :meth:`poll` between executor waits
    and fires the callback itself at phase-locked deadlines (``k * period`` after the start; a
    late tick fires at once, one more than a period late is skipped, as rcl timers do). Measured
    here with a 1 kHz leader stream, the ccdmp node kept 992-995 Hz at about 35 % of a core this
    way against 979-989 Hz at about 58 % through the EventsExecutor's timer. Under
    ``use_sim_time`` the rclpy timer stays: it follows ``/clock`` jumps.

    Parameters
    ----------
    node : rclpy.node.Node
    rate_hz : float
    callback : callable
        Called without arguments; it reads the clock itself.
    """

    def __init__(self, node, rate_hz: float, callback):
        self.node = node
        self.callback = callback
        self.external = False
        self._timer = None
        self._clock = node.get_clock()
        self.next_ns = None
        self.set_rate(rate_hz)

    def set_rate(self, rate_hz: float) -> None:
        """Change the rate; the next tick is one new period from now."""
        self.period_ns = int(round(1e9 / rate_hz))
        self.next_ns = None
        if not self.external:
            if self._timer is not None:
                self.node.destroy_timer(self._timer)
            self._timer = self.node.create_timer(self.period_ns * 1e-9, self.callback)

    def take_over(self) -> bool:
        """Let the spin loop schedule the callback (not under ``use_sim_time``)."""
        if self.node.get_parameter("use_sim_time").value:
            return False
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None
        self.external = True
        self.next_ns = None
        return True

    def poll(self) -> float:
        """Fire the callback if its deadline has come; return the seconds to the next one."""
        now = self._clock.now().nanoseconds
        nxt = self.next_ns
        if nxt is None:
            self.next_ns = now + self.period_ns
            return self.period_ns * 1e-9
        if now >= nxt:
            self.callback()
            nxt += self.period_ns
            if now - nxt >= self.period_ns:  # more than a period behind: skip, do not burst
                nxt = now + self.period_ns
            self.next_ns = nxt
            now = self._clock.now().nanoseconds
        return max(0.0, (self.next_ns - now) * 1e-9)


def spin_loop(executor, context=None, timeout_sec: float = 0.1, stop=None, loops=()) -> None:
    """Spin ``executor`` with ``spin_once`` until the context shuts down.

    Parameters
    ----------
    executor : rclpy executor
        Executor with the node(s) added.
    context : rclpy.context.Context, optional
        Context to watch (default: the global one).
    timeout_sec : float
        Upper bound of each ``spin_once`` wait; bounds the reaction time to ``stop``.
    stop : threading.Event, optional
        Also ends the loop when set.
    loops : iterable of ControlLoop
        Control loops taken over by this loop (see :class:`ControlLoop`); the executor's waits
        end at their deadlines.
    """
    context = context or rclpy.get_default_context()
    loops = [lp for lp in loops if lp.take_over()]
    try:
        while context.ok() and (stop is None or not stop.is_set()):
            wait = timeout_sec
            for lp in loops:
                wait = min(wait, lp.poll())
            executor.spin_once(timeout_sec=wait)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass


def run_node(node, executor: str = "events", extra_nodes: Iterable = ()) -> None:
    """Spin ``node`` until SIGINT/SIGTERM (or context shutdown), then clean up.

    Parameters
    ----------
    node : rclpy.node.Node
        The node; destroyed on return.
    executor : {"events", "single"}
        See :func:`make_executor`.
    extra_nodes : iterable of Node
        More nodes spun by the same executor (destroyed on return too).
    """
    ex = make_executor(executor, context=node.context)
    nodes = [node, *extra_nodes]
    for n in nodes:
        ex.add_node(n)
    try:
        spin_loop(ex, node.context, loops=[lp for n in nodes for lp in getattr(n, "control_loops", ())])
    finally:
        try:
            ex.shutdown()
        except Exception:  # noqa: BLE001 - already shut down by the signal
            pass
        for n in nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            n.destroy_node()
        rclpy.try_shutdown()


def node_main(factory: Callable[[], Any], args=None, executor: str = "events",
              name: str = "node") -> int:
    """Entry point body of a node executable.

    Parameters
    ----------
    factory : callable
        Creates the node (after ``rclpy.init``).
    args : list of str, optional
        Command line (default ``sys.argv``), with ``--ros-args``.
    executor : {"events", "single"}
        See :func:`make_executor`.
    name : str
        Name used in the start-up error message.

    Returns
    -------
    int
        0 after a clean shutdown, 2 when the node could not start (bad parameter, bad model);
        the reason is printed as one line on stderr.
    """
    node = init_node(factory, args, name)
    if node is None:
        return 2
    run_node(node, executor=executor)
    return 0


def init_node(factory: Callable[[], Any], args=None, name: str = "node"):
    """``rclpy.init`` and create the node; on a bad parameter or model print one line on stderr,
    shut rclpy down and return None (the caller exits with status 2)."""
    from rclpy.exceptions import InvalidParameterTypeException, InvalidParameterValueException

    rclpy.init(args=args)
    try:
        return factory()
    except (CCDMPError, InvalidParameterValueException, InvalidParameterTypeException,
            ValueError) as exc:
        text = exc.args[0] if exc.args and isinstance(exc.args[0], str) else str(exc)
        msg = text.splitlines()[0] if text else type(exc).__name__
        print(f"{name}: cannot start: {msg}", file=sys.stderr)
        rclpy.try_shutdown()
        return None


def changed_keys(changed: Mapping[str, Any], *names: str) -> bool:
    """True if any of ``names`` is in ``changed``."""
    return any(n in changed for n in names)
