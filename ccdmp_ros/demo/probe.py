"""The demo's own node (:class:`Probe`) and the in-process recorder (:class:`Recorder`).

The probe publishes the partner stream, records what arrives on the tracker's and the node's
topics (arrival time, stamp, pose) and calls the nodes' parameter and Trigger services, all on
one executor spun from its own loops. rclpy is imported only when one is created.
"""
from __future__ import annotations

import contextlib
import io
import threading
import time
from pathlib import Path

import numpy as np

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.demo.processes import stop_all
from ccdmp_ros.demo.scenario import FRAME, GOAL_TOPIC, LEADER_TOPIC, PARTNER_TOPIC


class Probe:
    """The demo's own node: partner publisher, goal/leader listeners, service clients."""

    def __init__(self, session):
        from geometry_msgs.msg import PoseStamped

        from ccdmp_ros.ros.qos import STREAM_PUB_QOS, STREAM_SUB_QOS

        self.session = session
        self.children = ()
        self.node = session.node
        self.clock = self.node.get_clock()
        self.msg = PoseStamped()
        self.partner_pub = self.node.create_publisher(PoseStamped, PARTNER_TOPIC, STREAM_PUB_QOS)
        self.leader = []  # (arrival ns, stamp s, pose)
        self.goals = []
        self.node.create_subscription(PoseStamped, LEADER_TOPIC, self._cb(self.leader),
                                      STREAM_SUB_QOS)
        self.node.create_subscription(PoseStamped, GOAL_TOPIC, self._cb(self.goals),
                                      STREAM_SUB_QOS)

    def _cb(self, store):
        from msg_adapters import pose_stamped_to_array

        clock = self.clock

        def cb(msg):
            now = clock.now().nanoseconds
            stamp, pose = pose_stamped_to_array(msg)
            store.append((now, stamp, np.array(pose, dtype=float)))
        return cb

    def now_s(self) -> float:
        return self.clock.now().nanoseconds * 1e-9

    def publish(self, pose) -> float:
        from msg_adapters import fill_pose_stamped

        stamp = self.now_s()
        fill_pose_stamped(self.msg, pose, stamp, FRAME)
        self.partner_pub.publish(self.msg)
        return stamp

    def spin_until_time(self, deadline: float) -> None:
        """Spin (serving callbacks) until ``time.monotonic()`` reaches ``deadline``."""
        while (left := deadline - time.monotonic()) > 0:
            self.session.spin_once(min(left, 0.005))

    def wait(self, predicate, timeout: float, what: str, children=()) -> None:
        end = time.monotonic() + timeout
        while not predicate():
            for c in children:
                c.check_alive()
            if time.monotonic() > end:
                raise CCDMPError(f"timed out after {timeout:g} s waiting for {what}")
            self.session.spin_once(0.02)

    def _call(self, client, request, timeout: float, what: str, resend_s=None):
        """Wait for the service, send ``request``, spin until the answer (``timeout`` s each)."""
        if not client.wait_for_service(timeout_sec=timeout):
            raise CCDMPError(f"{what}: service {client.srv_name} not available within {timeout:g} s")
        return self.session.call(client, request, timeout, what, resend_s=resend_s)

    def set_params(self, node_name: str, values: dict, timeout: float = 10.0) -> None:
        from rcl_interfaces.srv import SetParameters

        from ccdmp_ros.ros.remote_parameters import parameter_msg
        from ccdmp_ros.ros.session import PARAMETER_RESEND_S

        client = self.node.create_client(SetParameters, f"/{node_name}/set_parameters")
        try:
            req = SetParameters.Request(parameters=[parameter_msg(k, v, str(v), 0) for k, v in values.items()])
            resp = self._call(client, req, timeout, f"setting parameters of {node_name}",
                              resend_s=PARAMETER_RESEND_S)
        finally:
            self.node.destroy_client(client)
        for (k, v), r in zip(values.items(), resp.results):
            if not r.successful:
                raise CCDMPError(f"{node_name} refused {k}={v!r}: {' '.join(r.reason.split())}")

    def trigger(self, service: str, timeout: float = 10.0):
        try:
            return self._trigger(service, timeout)
        except CCDMPError:
            for c in self.children:  # a dead node is the better reason
                c.check_alive()
            raise

    def _trigger(self, service: str, timeout: float):
        from std_srvs.srv import Trigger

        client = self.node.create_client(Trigger, service)
        try:
            resp = self._call(client, Trigger.Request(), timeout, f"service {service}")
        finally:
            self.node.destroy_client(client)
        if not resp.success:
            raise CCDMPError(f"{service} failed: {' '.join(resp.message.split())}")
        return resp.message


class Recorder:
    """``ccdmp record`` (:func:`ccdmp_ros.cli.record.record`) in a thread, stopped with an event."""

    def __init__(self, path: Path, topics):
        from ccdmp_ros.cli.record import record

        self.stop_event = threading.Event()
        self.ready = threading.Event()
        self.rc = None
        self.output = ""
        self._stdout = io.StringIO()
        topics = list(topics)

        def run():
            self.rc = record(str(path), topics, storage="sqlite3", duration=None, stop_event=self.stop_event,
                             ready_event=self.ready)

        self._run = run
        self.thread = None

    def start(self):
        self.thread = threading.Thread(target=self._run, name="ccdmp-demo-record", daemon=True)
        self.thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        if self.thread is None:
            return
        self.stop_event.set()
        # record() prints one JSON line on stdout when it closes the bag: keep it out of
        # the demo's own JSON output (nothing else prints while this waits).
        with contextlib.redirect_stdout(self._stdout):
            self.thread.join(timeout)
        self.output = self._stdout.getvalue().strip()
        if self.thread.is_alive():
            raise CCDMPError(f"the recorder did not stop within {timeout:g} s")
        self.thread = None


def close_all(recorder, session, children) -> dict:
    """Stop ``recorder`` (if any; its errors are dropped: a failure is on its way already), close
    ``session`` (if any), stop the children; returns their exit statuses ``{name: status}``."""
    if recorder is not None:
        with contextlib.suppress(Exception):
            recorder.stop()
    if session is not None:
        session.close()
    return stop_all(children)
