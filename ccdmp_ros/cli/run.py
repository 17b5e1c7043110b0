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
``ccdmp run NODE [--timeout S]``: start a run on a ``ccdmp`` node and wait for its result.

Calls ``NODE/start`` (std_srvs/Trigger) and follows ``NODE/state`` (latched), printing each state it
passes to stderr; ``--timeout`` S counts from the start (the node is waited for up to
:data:`NODE_WAIT_S` first). Exit status: 0 once the state is ``reached`` (printed on stdout); 1 with the reason
on ``aborted: ...``, on ``idle`` (the run ended: a model failure, a stop before it began; the node's
log says why), on ``stopped``, or when ``--timeout`` S pass first; 2 bad usage (a bad node name, a node
that is not there, a start the node refuses, such as no model loaded); 130 interrupted.
"""

from __future__ import annotations

import argparse
import threading
import time

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["add_arguments", "run", "main", "RESULT_OK", "RESULT_FAILED"]

RESULT_OK, RESULT_FAILED = 0, 1
#: s: how long the node (its start service) is waited for: discovery, not the run.
NODE_WAIT_S = 5.0
#: s: how long the node's latched state is waited for before the start.
STATE_WAIT_S = 5.0


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``run`` arguments to ``parser`` (a subparser); return it."""
    parser.add_argument("node", help="the ccdmp node, e.g. /ccdmp or /left/ccdmp")
    parser.add_argument("--timeout", type=float, default=60.0, metavar="S",
                        help=f"seconds from the start to wait for the result (default 60; the node itself is "
                             f"waited for up to {NODE_WAIT_S:g} s)")
    return parser


def _verdict(text: str) -> int | None:
    """Return the exit status a state text decides, or None while the run goes on."""
    if text == "reached":
        return RESULT_OK
    if text.startswith("aborted") or text in ("idle", "stopped"):
        return RESULT_FAILED
    return None


def _wait_result(session, states, since: int, before: str | None, timeout: float) -> tuple[int, str]:
    """
    Follow the states (a TopicLog of texts) to a result: ``(exit status, the state text that decided it)``.

    Every state that arrived after the start (row ``since`` on) counts, in order (a run may pass
    ``reached``, then be stopped); the current one too when it is not the old ``before``. Each state is
    printed to stderr as it is seen.
    """
    from ccdmp_ros.ros.tool_support import info

    end = time.monotonic() + timeout
    shown = 0
    while True:
        texts = [row[1] for row in states.snapshot()]
        for text in texts[shown:]:
            info(f"state: {text}")
        shown = len(texts)
        new = texts[since:]
        if not new and texts and texts[-1] != before:
            new = texts[-1:]
        for text in new:
            verdict = _verdict(text)
            if verdict is not None:
                return verdict, text
        if time.monotonic() >= end:
            current = texts[-1] if texts else "unknown"
            return RESULT_FAILED, f"no result within {timeout:g} s (the run is {current})"
        if session.stop.wait(0.02):
            raise KeyboardInterrupt


def run(node: str, timeout: float = 60.0, stop_event: threading.Event | None = None) -> int:
    """
    Start a run on the ``ccdmp`` node ``node`` and wait for its result.

    Returns
    -------
    int
        0 ``reached``; 1 aborted, ended or the timeout (the reason on stderr); 2 bad usage; 130 interrupted.

    """
    from ccdmp_ros.ros.names import normalise_name, unique_name
    from ccdmp_ros.ros.session import RosSession
    from ccdmp_ros.ros.tool_support import error, positive_option, stop_on_signals

    stop = stop_event or threading.Event()
    try:
        timeout = positive_option("--timeout", timeout)
        node = normalise_name(node, "node")
        with stop_on_signals(stop), RosSession(unique_name("ccdmp_run"), stop=stop, spin_thread=True) as session:
            from std_msgs.msg import String

            from ccdmp_ros.ros.qos import LATCHED_SUB_QOS

            states = session.log(f"{node}/state", String, lambda m: (m.data,), qos=LATCHED_SUB_QOS)
            from std_srvs.srv import Trigger

            client = session.wait_for_service(f"{node}/start", Trigger, timeout=NODE_WAIT_S,
                                              missing=f"no ccdmp node {node}: {node}/start not available")
            session.wait_for(lambda: states.count() > 0, STATE_WAIT_S)
            last = states.last()
            before, since = (last[1] if last else None), states.count()
            response = session.call(client, Trigger.Request(), timeout, f"{node}/start")
            if not response.success:
                raise CCDMPError(f"{node}/start refused: {' '.join(response.message.split())}")
            # an active run's state is its own; a start otherwise changes the state, so the latched one is old
            if response.message.startswith("already"):
                before = None
            status, text = _wait_result(session, states, since, before, timeout)
    except CCDMPError as exc:
        error(exc, "run")
        return 2
    except KeyboardInterrupt:
        error("interrupted", "run")
        return 130
    if status == RESULT_OK:
        print(text, flush=True)
    else:
        error(text, "run")
    return status


def main(args: argparse.Namespace) -> int:
    """``ccdmp run``: :func:`run` with the parsed arguments."""
    return run(args.node, timeout=args.timeout)
