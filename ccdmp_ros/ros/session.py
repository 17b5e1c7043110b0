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
One helper node for everything that talks to the nodes from outside: :class:`RosSession`.

The command-line tools (``ccdmp play``, ``record``, ``call``), the demo, the experiments and
the tests all use it: a node on a private rclpy context with its own executor, spun either by
the caller (:meth:`RosSession.spin_once`, or any wait) or by a thread of its own
(:meth:`RosSession.start_thread`), with what they need to drive the nodes:

* waiting: :meth:`~RosSession.wait_for` (a predicate, with a timeout), :meth:`~RosSession.spin_until_time`;
* services: :meth:`~RosSession.wait_for_service`, :meth:`~RosSession.call`, :meth:`~RosSession.trigger`;
* another node's parameters: :meth:`~RosSession.set_params`, :meth:`~RosSession.set_param`
  (converted to the declared type), :meth:`~RosSession.set_parameters_atomically`,
  :meth:`~RosSession.get_params`, :meth:`~RosSession.list_parameter_names`,
  :meth:`~RosSession.describe_parameter_msgs`, :meth:`~RosSession.get_parameter_types`; requests
  that get no answer are sent again (see :data:`PARAMETER_RESEND_S`);
* the graph: :meth:`~RosSession.topic_names_and_types`, :meth:`~RosSession.topic_types`;
* topics: :meth:`~RosSession.log` / :meth:`~RosSession.poses` (a :class:`~ccdmp_ros.ros.streams.TopicLog`
  of what arrives), :meth:`~RosSession.pose_publisher`.

Failures raise :attr:`RosSession.error_type` (:class:`~ccdmp_ros.core.errors.CCDMPError`, one line;
the tests' subclass makes it ``AssertionError``). rclpy's signal handlers are not installed: the
tools handle SIGINT/SIGTERM themselves (``stop``). ``spin()`` is never used
(``EventsExecutor.spin`` hangs with timers in these wheels).
"""

from __future__ import annotations

import contextlib
import threading
import time
import traceback

from ccdmp_ros.core.errors import CCDMPError, first_line
from ccdmp_ros.ros.executor import make_executor
from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS
from ccdmp_ros.ros.remote_parameters import parameter_msg, parameter_value
from ccdmp_ros.ros.streams import pose_fields, pose_fields_with_frame, PosePublisher, TopicLog

__all__ = ["RosSession", "PARAMETER_RESEND_S", "SETTLE_S"]

#: Parameter requests unanswered for this long are sent again (setting a value twice is
#: harmless, and one client's requests arrive in order): a service can be discovered before its
#: request reader has matched the client, and a request sent in that window is lost. A node
#: answers in milliseconds, so a lost request costs about this long.
PARAMETER_RESEND_S = 0.5
#: A new client waits this long after its service appears before it is used, for the same
#: reason (Trigger services are not always idempotent, so they are not sent twice).
SETTLE_S = 0.2
#: A node's parameter services: the service name's last part and its ``rcl_interfaces/srv`` type.
PARAMETER_SERVICES = {"get_parameters": "GetParameters", "set_parameters": "SetParameters",
                      "list_parameters": "ListParameters", "describe_parameters": "DescribeParameters",
                      "get_parameter_types": "GetParameterTypes",
                      "set_parameters_atomically": "SetParametersAtomically"}
#: How often a wait for a service looks at the graph (rclpy's own ``wait_for_service`` sleeps
#: 0.25 s between looks: most of a command-line call's time once discovery took 50-200 ms).
SERVICE_POLL_S = 0.01


def _new_context(domain_id):
    import rclpy
    from rclpy.context import Context
    from rclpy.signals import SignalHandlerOptions

    context = Context()
    try:
        rclpy.init(args=[], context=context, domain_id=domain_id,
                   signal_handler_options=SignalHandlerOptions.NO)
    except Exception as exc:  # noqa: B902 - any rclpy.init failure becomes a CCDMPError, chained
        raise CCDMPError(
            f"could not start ROS 2 (is ROS_LOG_DIR or HOME writable?): {first_line(exc)}"
        ) from exc
    return context


class RosSession:
    """
    A helper node on a private context, with its executor, for talking to nodes from outside.

    Parameters
    ----------
    node_name : str
        Name of the node (see :func:`ccdmp_ros.ros.names.unique_name`).
    domain_id : int, optional
        ROS_DOMAIN_ID of the context (default: the environment's).
    executor : {"events", "single"}
        See :func:`ccdmp_ros.ros.executor.make_executor`; the tests use ``single``.
    spin_thread : bool
        Spin in a thread of its own from the start (:meth:`start_thread`).
    stop : threading.Event, optional
        When set, waits give up (:meth:`call` raises KeyboardInterrupt); default a new event.

    Attributes
    ----------
    context, node, executor, clock
        The rclpy objects (``clock`` is the node's ROS clock).
    stop : threading.Event
    children : list
        Objects with ``check_alive()`` (node processes): checked while waiting, so that a node
        that died is the reason given rather than a timeout.
    error : Exception or None
        What ended the spin thread (a callback raised), reported by the waits and :meth:`close`.

    Use as a context manager, or call :meth:`close`.

    """

    #: The exception raised for failures (timeouts, unavailable services, refusals).
    error_type: type[Exception] = CCDMPError

    def __init__(self, node_name: str = "ccdmp_session", *, domain_id: int | None = None,
                 executor: str = "events", spin_thread: bool = False, stop=None):
        import rclpy

        self.context = _new_context(domain_id)
        try:
            self.node = rclpy.create_node(node_name, context=self.context)
            self.executor = make_executor(executor, context=self.context)
            self.executor.add_node(self.node)
        except BaseException:  # noqa: B902 - re-raised after the cleanup
            self.context.try_shutdown()
            raise
        self.domain_id = self.context.get_domain_id()
        self.clock = self.node.get_clock()
        self.stop = stop if stop is not None else threading.Event()
        self.children: list = []
        self.error: Exception | None = None
        self._nodes = [self.node]
        self._clients: dict = {}
        self._thread: threading.Thread | None = None
        self._running = threading.Event()
        if spin_thread:
            self.start_thread()

    # ------------------------------------------------------------------ life cycle
    def add_node(self, node):
        """
        Spin ``node`` too (it must use this session's context); it is closed and destroyed by :meth:`close`.

        Returns ``node``.
        """
        self.executor.add_node(node)
        self._nodes.append(node)
        return node

    def start_thread(self, step: float = 0.05) -> None:
        """Spin in a background thread (waits up to ``step`` s each) until :meth:`close`."""
        if self._thread is not None:
            return
        self._running.set()
        self._thread = threading.Thread(target=self._spin, args=(step,), name="ros-session-spin",
                                        daemon=True)
        self._thread.start()

    def _spin(self, step: float) -> None:
        try:
            while self._running.is_set() and self.context.ok():
                self.executor.spin_once(timeout_sec=step)
        except Exception as exc:  # noqa: B902 - reported by the waits and close()
            if self._running.is_set():
                self.error = exc
                traceback.print_exc()

    def close(self) -> None:
        """
        Shut the executor down, join the spin thread, close and destroy the nodes, shut the context down.

        Raises :attr:`error_type` if a callback ended the spin thread.
        """
        self._running.clear()
        with contextlib.suppress(Exception):
            self.executor.shutdown(timeout_sec=1.0)
        if self._thread is not None:
            self._thread.join(timeout=5.0)
            self._thread = None
        try:
            for n in self._nodes[1:]:
                close = getattr(n, "close", None)
                if close is not None:
                    close()
                n.destroy_node()
        finally:
            with contextlib.suppress(Exception):
                self.node.destroy_node()
            with contextlib.suppress(Exception):
                self.context.try_shutdown()
        if self.error is not None:
            raise self.error_type(f"a callback raised in the spin thread: {self.error!r}") from self.error

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()
        return False

    # ------------------------------------------------------------------ spinning and waiting
    def spin_once(self, timeout_sec: float = 0.05) -> None:
        """Execute ready callbacks, waiting up to ``timeout_sec`` for work (no spin thread)."""
        self.executor.spin_once(timeout_sec=timeout_sec)

    def _pause(self, seconds: float) -> None:
        if self._thread is not None:
            time.sleep(seconds)
        else:
            self.executor.spin_once(timeout_sec=seconds)

    def _check_health(self, children=()) -> None:
        if self.error is not None:
            raise self.error_type(f"a callback raised in the spin thread: {self.error!r}") from self.error
        for c in (*self.children, *children):
            c.check_alive()

    def now_s(self) -> float:
        """Return the session node's ROS time in seconds."""
        return self.clock.now().nanoseconds * 1e-9

    def wait_for(self, predicate, timeout: float = 10.0, what: str | None = None,
                 period: float = 0.01, stop=None, children=()) -> bool:
        """
        Spin (or, with a spin thread, sleep) until ``predicate()`` is true.

        Parameters
        ----------
        predicate : callable
            Called without arguments; a true result ends the wait.
        timeout : float
            Seconds.
        what : str, optional
            Given: a timeout raises :attr:`error_type` ``"timed out after T s waiting for <what>"``.
        period : float
            Longest single wait between checks.
        stop : threading.Event, optional
            Give up early when it (or :attr:`stop`) is set.
        children : iterable
            Checked with ``check_alive()`` like :attr:`children`.

        Returns
        -------
        bool
            Whether the predicate became true (without ``what``).

        """
        stops = [s for s in (stop, self.stop) if s is not None]
        end = time.monotonic() + timeout
        while True:
            self._check_health(children)
            if predicate():
                return True
            left = end - time.monotonic()
            if left <= 0 or any(s.is_set() for s in stops):
                break
            self._pause(min(period, left))
        if predicate():
            return True
        if what is not None and not any(s.is_set() for s in stops):
            raise self.error_type(f"timed out after {timeout:g} s waiting for {what}")
        return False

    def spin_until(self, predicate, timeout_sec: float, step: float = 0.02, stop=None) -> bool:
        """:meth:`wait_for` without a failure message: whether ``predicate()`` became true."""
        return self.wait_for(predicate, timeout_sec, period=step, stop=stop)

    def wait(self, predicate, timeout: float, what: str, children=()) -> None:
        """:meth:`wait_for` that raises on a timeout (the demo's ``Probe.wait``)."""
        self.wait_for(predicate, timeout, what=what, period=0.02, children=children)

    def spin_until_time(self, deadline: float) -> None:
        """Serve callbacks until ``time.monotonic()`` reaches ``deadline``."""
        while (left := deadline - time.monotonic()) > 0:
            self._pause(min(left, 0.005))

    # ------------------------------------------------------------------ services
    def service_types(self, name: str) -> list[str]:
        """Return the types the graph knows for service ``name`` (empty: not there)."""
        return dict(self.node.get_service_names_and_types()).get(name, [])

    def wait_for_service(self, name: str, srv_type=None, timeout: float = 15.0,
                         missing: str | None = None):
        """
        Return a client of service ``name`` once the service is available.

        Clients are kept and reused: each new client is a new discovery; a new one also waits
        :data:`SETTLE_S` after the service appears. ``missing`` replaces the message of the
        error raised when the service does not appear within ``timeout`` s.
        """
        if srv_type is None:
            from std_srvs.srv import Trigger as srv_type
        return self.wait_for_services([(name, srv_type)], timeout, missing)[0]

    def wait_for_services(self, services, timeout: float = 15.0, missing: str | None = None) -> list:
        """
        Return clients of ``(name, srv_type)`` pairs once every service is available, made together.

        What :meth:`wait_for_service` does for one, with one :data:`SETTLE_S` for all the new
        clients instead of one each (their readers match side by side): a verb that calls several
        services of a node (``ccdmp param set``: five) waits once.
        """
        fresh = False
        clients = []
        for name, srv_type in services:
            client = self._clients.get((name, srv_type))
            if client is None:
                client = self._clients[(name, srv_type)] = self.node.create_client(srv_type, name)
                fresh = True
            clients.append(client)
        end = time.monotonic() + timeout
        for (name, _), client in zip(services, clients):
            if not self._wait_for_server(client, max(0.0, end - time.monotonic())):
                self._check_health()
                raise self.error_type(missing or f"service {name} not available within {timeout:g} s")
        if fresh:
            self.spin_until_time(time.monotonic() + SETTLE_S)
        return clients

    def _wait_for_server(self, client, timeout: float) -> bool:
        """Poll ``client.service_is_ready()`` every :data:`SERVICE_POLL_S` until true or ``timeout`` s passed."""
        end = time.monotonic() + timeout
        while self.context.ok() and not client.service_is_ready():
            left = end - time.monotonic()
            if left <= 0.0 or self.stop.wait(min(SERVICE_POLL_S, left)):
                break
        return client.service_is_ready()

    def call(self, client, request, timeout: float, what: str, stop=None,
             resend_s: float | None = None):
        """
        Send ``request`` and wait up to ``timeout`` s for the answer; return the response.

        ``resend_s``: for idempotent services (parameters), send the request again when it has
        not been answered after that many seconds. A stop event set raises KeyboardInterrupt; no
        answer raises :attr:`error_type` naming ``what``.
        """
        stop = stop or self.stop
        end = time.monotonic() + timeout
        while True:
            future = client.call_async(request)
            left = max(0.0, end - time.monotonic())
            if self.spin_until(future.done, left if resend_s is None else min(resend_s, left),
                               stop=stop):
                break
            client.remove_pending_request(future)
            if stop.is_set():
                raise KeyboardInterrupt
            if time.monotonic() >= end:
                self._check_health()
                raise self.error_type(f"{what}: no answer from {client.srv_name} within {timeout:g} s")
        exc = future.exception()
        if exc is not None:
            raise self.error_type(f"{what}: call to {client.srv_name} failed: {exc}") from exc
        return future.result()

    def trigger(self, service: str, timeout: float = 60.0, check: bool = False,
                what: str | None = None):
        """
        Call the ``std_srvs/srv/Trigger`` service ``service``; return the response.

        ``timeout`` bounds the wait for the service and the wait for the answer. ``check``: a
        ``success: false`` answer raises :attr:`error_type` ``"<service> failed: <message>"``.
        """
        from std_srvs.srv import Trigger

        client = self.wait_for_service(service, Trigger, timeout)
        response = self.call(client, Trigger.Request(), timeout, what or f"service {service}")
        if check and not response.success:
            raise self.error_type(f"{service} failed: {' '.join(response.message.split())}")
        return response

    # ------------------------------------------------------------------ another node's parameters
    def prepare_parameter_services(self, node_name: str, suffixes, timeout: float = 15.0,
                                   what: str | None = None) -> list:
        """
        Return the clients of node ``node_name``'s parameter services ``suffixes``, made together (one settle).

        ``suffixes``: names in :data:`PARAMETER_SERVICES` (``"get_parameters"``, ...). The calls
        below make theirs here too, one at a time, and reuse those made before.
        """
        import rcl_interfaces.srv as srv

        node = "/" + node_name.lstrip("/")
        pairs = [(f"{node}/{suffix}", getattr(srv, PARAMETER_SERVICES[suffix])) for suffix in suffixes]
        missing = f"{what or suffixes[0]}: node {node} not found (no {pairs[0][0]})"
        return self.wait_for_services(pairs, timeout, missing=missing)

    def _parameter_call(self, node_name: str, suffix: str, request, timeout: float, what: str | None):
        (client,) = self.prepare_parameter_services(node_name, (suffix,), timeout, what)
        return self.call(client, request, timeout, what or client.srv_name, resend_s=PARAMETER_RESEND_S)

    def get_parameter_values(self, node_name: str, names, timeout: float = 15.0,
                             what: str | None = None) -> list:
        """``rcl_interfaces/msg/ParameterValue`` of ``names`` on node ``node_name``."""
        from rcl_interfaces.srv import GetParameters

        return list(self._parameter_call(node_name, "get_parameters",
                                         GetParameters.Request(names=list(names)), timeout,
                                         what).values)

    def get_params(self, node_name: str, names, timeout: float = 15.0) -> list:
        """Python values of parameters ``names`` of node ``node_name``."""
        names = list(names)
        values = self.get_parameter_values(node_name, names, timeout)
        return [parameter_value(n, v) for n, v in zip(names, values)]

    def set_parameter_msgs(self, node_name: str, msgs, timeout: float = 15.0,
                           what: str | None = None) -> list:
        """
        Set ``rcl_interfaces/msg/Parameter`` messages on node ``node_name``.

        Return the ``SetParametersResult`` of each.
        """
        from rcl_interfaces.srv import SetParameters

        return list(self._parameter_call(node_name, "set_parameters",
                                         SetParameters.Request(parameters=list(msgs)), timeout,
                                         what).results)

    def list_parameter_names(self, node_name: str, timeout: float = 15.0, what: str | None = None) -> list[str]:
        """Return the names of every parameter node ``node_name`` declared (sorted)."""
        from rcl_interfaces.srv import ListParameters

        response = self._parameter_call(node_name, "list_parameters",
                                        ListParameters.Request(depth=ListParameters.Request.DEPTH_RECURSIVE),
                                        timeout, what)
        return sorted(response.result.names)

    def describe_parameter_msgs(self, node_name: str, names, timeout: float = 15.0,
                                what: str | None = None) -> list:
        """
        Return the ``rcl_interfaces/msg/ParameterDescriptor`` of ``names`` on node ``node_name``.

        Empty when one of the names is not declared (that is how the node answers).
        """
        from rcl_interfaces.srv import DescribeParameters

        return list(self._parameter_call(node_name, "describe_parameters",
                                         DescribeParameters.Request(names=list(names)), timeout,
                                         what).descriptors)

    def get_parameter_types(self, node_name: str, names, timeout: float = 15.0,
                            what: str | None = None) -> list[int]:
        """Return the ``ParameterType`` of the current values of ``names`` (empty when one is not declared)."""
        from rcl_interfaces.srv import GetParameterTypes

        return list(self._parameter_call(node_name, "get_parameter_types",
                                         GetParameterTypes.Request(names=list(names)), timeout,
                                         what).types)

    def set_parameters_atomically(self, node_name: str, msgs, timeout: float = 15.0,
                                  what: str | None = None):
        """
        Set ``rcl_interfaces/msg/Parameter`` messages on node ``node_name`` all at once, or none of them.

        Returns the one ``SetParametersResult``: a refusal of any leaves every value as it was.
        """
        from rcl_interfaces.srv import SetParametersAtomically

        return self._parameter_call(node_name, "set_parameters_atomically",
                                    SetParametersAtomically.Request(parameters=list(msgs)), timeout,
                                    what).result

    def set_params(self, node_name: str, values: dict, timeout: float = 15.0,
                   check: bool = False) -> list:
        """
        Set parameters of node ``node_name`` (``{name: value}``); return the results.

        ``check``: a refused value raises :attr:`error_type` ``"<node> refused <name>=<value>: <reason>"``.
        """
        results = self.set_parameter_msgs(node_name, [parameter_msg(k, v) for k, v in values.items()],
                                          timeout)
        if check:
            for (k, v), r in zip(values.items(), results):
                if not r.successful:
                    raise self.error_type(f"{node_name} refused {k}={v!r}: {' '.join(r.reason.split())}")
        return results

    def set_param(self, node_name: str, name: str, value, text: str | None = None,
                  timeout: float = 15.0, what: str | None = None):
        """
        Set one parameter, converted to the type the node declared for it; return its result.

        The conversion is :func:`~ccdmp_ros.ros.remote_parameters.parameter_msg`; the result is None
        if the node gave none. ``text``: the value as typed, for string parameters.
        """
        current = self.get_parameter_values(node_name, [name], timeout, what)
        current_type = current[0].type if current else 0
        results = self.set_parameter_msgs(node_name, [parameter_msg(name, value, text, current_type)],
                                          timeout, what)
        return results[0] if results else None

    # ------------------------------------------------------------------ topics
    def topic_names_and_types(self) -> dict[str, list[str]]:
        """Return every topic the graph knows so far, with its types (``{name: [type, ...]}``, sorted)."""
        return dict(sorted(self.node.get_topic_names_and_types()))

    def topic_types(self, name: str) -> list[str]:
        """Return the types the graph knows for topic ``name`` (empty: not there)."""
        return self.topic_names_and_types().get(name, [])

    def log(self, topic: str, msg_type, fields=None, qos=STREAM_SUB_QOS, clock=time.monotonic) -> TopicLog:
        """Return a :class:`~ccdmp_ros.ros.streams.TopicLog` of ``topic`` on this node."""
        return TopicLog(self.node, topic, msg_type, fields, qos, clock)

    def poses(self, topic: str, qos=STREAM_SUB_QOS, clock=time.monotonic,
              frame: bool = False) -> TopicLog:
        """
        Return a log of PoseStamped ``topic``.

        Rows ``(arrival, stamp s, pose (7,))``, with ``frame_id`` last when ``frame``.
        """
        from geometry_msgs.msg import PoseStamped

        return self.log(topic, PoseStamped, pose_fields_with_frame if frame else pose_fields,
                        qos, clock)

    def pose_publisher(self, topic: str, frame: str = "world", qos=STREAM_PUB_QOS) -> PosePublisher:
        """Return a :class:`~ccdmp_ros.ros.streams.PosePublisher` on this node."""
        return PosePublisher(self.node, topic, frame, qos)
