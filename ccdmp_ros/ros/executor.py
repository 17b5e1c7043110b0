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
How the node processes spin: the executor, the spin loop, start-up and shutdown.

:func:`run_node` spins with ``rclpy.experimental.EventsExecutor`` (falls back to
``SingleThreadedExecutor``) in a ``while context.ok(): executor.spin_once(timeout_sec=...)``
loop, because in these wheels ``EventsExecutor.spin()`` hangs once a timer exists, and
``MultiThreadedExecutor`` loses most messages of a high-rate stream on a small machine (what
the nodes achieve this way is measured in ``benchmarks/ros_results.md``). ``rclpy.init``
installs the rclpy SIGINT and SIGTERM handlers, which shut the context down; the loop then
ends, the executors are shut down and the nodes destroyed, and the process exits with status 0.

A node may carry two optional attributes that :func:`run_node` honours:

* ``control_loops`` -- :class:`~ccdmp_ros.ros.control_loop.ControlLoop` objects the spin loop
  schedules itself;
* ``background_nodes`` -- more nodes spun by an executor of their own in a second thread (the
  learner's recorder keeps receiving while a fit blocks the learner's own executor);

and a ``close()`` method, called before the node is destroyed.
"""

from __future__ import annotations

import sys
import threading
from typing import Any, Callable, Iterable

import rclpy
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["make_executor", "spin_loop", "run_node", "node_main", "init_node", "ros_now_s"]


def ros_now_s(node) -> float:
    """Return the node's ROS time (simulated when ``use_sim_time`` is true) in seconds."""
    return node.get_clock().now().nanoseconds * 1e-9


def make_executor(kind: str = "events", context=None):
    """
    Create an executor.

    Parameters
    ----------
    kind : {"events", "single"}
        ``events``: ``rclpy.experimental.EventsExecutor`` (less CPU per callback than the
        single-threaded one), falling back to ``SingleThreadedExecutor`` if it is unavailable
        (or cannot start: it enables ``faulthandler``, which needs a real stderr file);
        ``single``: ``SingleThreadedExecutor``.
    context : rclpy.context.Context, optional
        Context (default: the global one).

    """
    if kind == "events":
        try:
            from rclpy.experimental import EventsExecutor

            return EventsExecutor(context=context)
        except Exception:  # noqa: B902 - not in this build, or no stderr file: fall back
            pass
    return SingleThreadedExecutor(context=context)


def spin_loop(executor, context=None, timeout_sec: float = 0.1, stop=None, loops=()) -> None:
    """
    Spin ``executor`` with ``spin_once`` until the context shuts down.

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
        Control loops taken over by this loop; the executor's waits end at their deadlines.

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


class _Background:
    """Nodes spun by an executor of their own in a thread, until :meth:`stop`."""

    def __init__(self, nodes, context, kind: str = "events"):
        self.stop_event = threading.Event()
        self.executor = make_executor(kind, context=context)
        for n in nodes:
            self.executor.add_node(n)
        self.thread = threading.Thread(target=spin_loop, name="background-spin", daemon=True,
                                       args=(self.executor, context, 0.1, self.stop_event))
        self.thread.start()

    def stop(self) -> None:
        self.stop_event.set()
        _shutdown(self.executor)
        self.thread.join(timeout=5)


def _shutdown(executor) -> None:
    try:
        executor.shutdown()
    except Exception:  # noqa: B902 - already shut down by the signal
        pass


def run_node(node, executor: str = "events", extra_nodes: Iterable = ()) -> None:
    """
    Spin ``node`` until SIGINT/SIGTERM (or context shutdown), then clean up.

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
    background = [b for n in nodes for b in getattr(n, "background_nodes", ())]
    side = _Background(background, node.context) if background else None
    try:
        spin_loop(ex, node.context, loops=[lp for n in nodes for lp in getattr(n, "control_loops", ())])
    finally:
        _shutdown(ex)
        if side is not None:
            side.stop()
        for n in nodes:
            close = getattr(n, "close", None)
            if close is not None:
                close()
            n.destroy_node()
        rclpy.try_shutdown()


def node_main(factory: Callable[[], Any], args=None, executor: str = "events",
              name: str = "node") -> int:
    """
    Entry point body of a node executable.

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
    """
    Call ``rclpy.init`` and create the node with ``factory``.

    On a bad parameter or model print one line on stderr, shut rclpy down and return None (the
    caller exits with status 2).
    """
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
