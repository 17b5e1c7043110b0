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

"""A fixed-rate callback on a node's ROS clock, scheduled by the node's own spin loop: :class:`ControlLoop`."""

from __future__ import annotations

import gc
import sys
import threading

__all__ = ["ControlLoop"]

#: The GIL switch interval (s) a process with a control thread runs with: the thread waits at most
#: this long for the interpreter when another thread is busy in Python (the default is 5 ms).
CONTROL_SWITCH_INTERVAL_S = 0.0005


class ControlLoop:
    """
    A fixed-rate callback on a node's ROS clock.

    Until :meth:`take_over` it is an ordinary rclpy timer, so a node spun by any executor (the
    in-process tests, a user's own executor) ticks as usual. :func:`ccdmp_ros.ros.executor.run_node`
    takes it over when the node runs on system time: the spin loop then calls :meth:`poll` between
    executor waits and fires the callback itself at phase-locked deadlines (``k * period`` after
    the start; a late tick fires at once, one more than a period late is skipped, as rcl timers
    do). Why: a timer fired through the EventsExecutor costs more CPU per tick and lost ticks
    after stalls; the goal stream this gives is measured by ``benchmarks/bench_ros.py``
    (``benchmarks/ros_results.md``). Under ``use_sim_time`` the rclpy timer stays: it follows
    ``/clock`` jumps.

    With ``own_thread``, :meth:`take_over` starts a thread of its own instead, which keeps the same
    deadlines: the callback then runs while the spin loop is busy elsewhere (a service that loads a
    model file, a burst of messages), so its stream keeps its rate; the node guards the state the
    callback shares with its other callbacks. :meth:`stop` ends the thread.

    Parameters
    ----------
    node : rclpy.node.Node
    rate_hz : float
    callback : callable
        Called without arguments; it reads the clock itself.
    own_thread : bool
        Fire from a thread of its own once taken over (see above).

    Attributes
    ----------
    external : bool
        True once the spin loop schedules the callback.
    period_ns : int
    next_ns : int or None
        The next deadline (ROS time, ns); None until the first :meth:`poll`.

    """

    def __init__(self, node, rate_hz: float, callback, own_thread: bool = False):
        self.node = node
        self.callback = callback
        self.external = False
        self.own_thread = own_thread
        self._thread = None
        self._stop = threading.Event()
        self._wake = threading.Event()  # a new rate: the thread must not sleep out the old period
        self._timer = None
        self._clock = node.get_clock()
        self.next_ns = None
        self.set_rate(rate_hz)

    def set_rate(self, rate_hz: float) -> None:
        """Change the rate; the next tick is one new period from now."""
        self.period_ns = int(round(1e9 / rate_hz))
        self.next_ns = None
        self._wake.set()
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
        if self.own_thread and self._thread is None:
            sys.setswitchinterval(min(sys.getswitchinterval(), CONTROL_SWITCH_INTERVAL_S))
            # A full collection of the cyclic GC holds the GIL while it scans every object of the
            # process: 40-60 ms in a node process, set off by a model load's allocations in another
            # thread. What exists now (modules, rclpy, the model) is moved out of its reach, so a
            # collection scans only what came later (5-15 ms here).
            gc.freeze()
            self._thread = threading.Thread(target=self._run, name="control-loop", daemon=True)
            self._thread.start()
        return True

    def stop(self) -> None:
        """End the control thread (if any) and wait for it; the callback is not called again."""
        self._stop.set()
        self._wake.set()
        if self._thread is not None and self._thread is not threading.current_thread():
            self._thread.join(timeout=5.0)
        if self._timer is not None:
            self.node.destroy_timer(self._timer)
            self._timer = None

    def _run(self) -> None:
        stop = self._stop
        context = self.node.context
        while not stop.is_set() and context.ok():
            try:
                wait = self._fire_due()
            except Exception as exc:  # noqa: B902 - the thread must outlive one failing tick
                if stop.is_set() or not context.ok():
                    return  # shutting down: the publishers are gone
                self.node.get_logger().error(f"control loop tick failed: {type(exc).__name__}: {exc}",
                                             throttle_duration_sec=5.0)
                wait = self.period_ns * 1e-9
            if wait > 0.0:
                self._wake.wait(wait)
            self._wake.clear()

    def poll(self) -> float:
        """Fire the callback if its deadline has come; return the seconds to the next one."""
        if self._thread is not None:
            return 1.0  # the thread keeps the deadlines
        return self._fire_due()

    def _fire_due(self) -> float:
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
