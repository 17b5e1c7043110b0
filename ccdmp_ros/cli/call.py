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
``ccdmp call SERVICE [--set NODE:NAME=VALUE ...]``: ``ros2 param set`` + ``ros2 service call``.

Checks every ``--set`` first (the node exists, the parameter is declared and not read-only,
VALUE -- YAML: bool, int, float, string or list -- converts to the type the node declared:
``rate_hz=200`` for a double), then sets them through ``NODE/set_parameters_atomically``, all of
a node's at once (:func:`ccdmp_ros.ros.remote_parameters.set_parameters_checked`): a list with a
bad entry changes nothing. Then it calls the ``std_srvs/srv/Trigger`` SERVICE and prints
``{"success": ..., "message": ...}``.

Exit status: 0 the service answered ``success: true``, 1 ``false``; 2 bad input, a refused
parameter (the node's reason is printed), an unknown or wrongly typed service, or a timeout;
130 interrupted. Errors are one line on stderr.
"""

from __future__ import annotations

import argparse
import json
import re
import threading

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["add_arguments", "call", "main", "parse_set"]

TRIGGER = "std_srvs/srv/Trigger"


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``call`` arguments to ``parser`` (a subparser); return it."""
    parser.add_argument("service", help="std_srvs/srv/Trigger service to call, e.g. /ccdmp/reload")
    parser.add_argument("--set", action="append", default=[], metavar="NODE:NAME=VALUE",
                        help="set a parameter first (VALUE is YAML: true, 3, 2.5, text, [a, b]); repeatable")
    parser.add_argument("--timeout", type=float, default=10.0, metavar="S",
                        help="seconds to wait for each service (default 10)")
    return parser


def parse_set(item: str):
    """
    Split ``NODE:NAME=VALUE`` into ``(node, name, value, text)``.

    The absolute node name, the parameter name, VALUE parsed as YAML and VALUE as typed.

    Raises
    ------
    CCDMPError
        If the item is not of that form or VALUE is empty or null.

    """
    import yaml

    from ccdmp_ros.ros.names import normalise_name

    node, sep, rest = item.partition(":")
    name, sep2, text = rest.partition("=")
    if not sep or not sep2 or not node.strip() or not name.strip():
        raise CCDMPError(f"--set {item!r}: expected NODE:NAME=VALUE")
    node = normalise_name(node, "node")
    try:
        value = yaml.safe_load(text) if text.strip() else ""
    except yaml.YAMLError:
        value = text
    if value is None:
        raise CCDMPError(f"--set {item!r}: VALUE must not be empty or null")
    return node, name.strip(), _exponent_floats(value), text


#: A number with an exponent and no point (``1e-3``, ``2E+16``): a float in YAML 1.2 and to ROS's own
#: parameter parser, a string to PyYAML's YAML 1.1 resolver.
_EXPONENT_FLOAT = re.compile(r"[-+]?(?:[0-9]+(?:\.[0-9]*)?|\.[0-9]+)[eE][-+]?[0-9]+")


def _exponent_floats(value):
    """Return ``value`` with strings that are numbers in exponent form read as floats (lists too)."""
    if isinstance(value, list):
        return [_exponent_floats(v) for v in value]
    if isinstance(value, str) and _EXPONENT_FLOAT.fullmatch(value.strip()):
        return float(value)
    return value


def _set_all(session, parsed, timeout: float) -> None:
    from ccdmp_ros.ros.remote_parameters import set_parameters_checked
    from ccdmp_ros.ros.tool_support import info

    for item in set_parameters_checked(session, parsed, timeout):
        info(f"set {item}")


def _trigger(session, service: str, timeout: float):
    if not session.spin_until(lambda: bool(session.service_types(service)), timeout):
        if session.stop.is_set():
            raise KeyboardInterrupt
        raise CCDMPError(f"service {service} not available within {timeout:g} s")
    types = session.service_types(service)
    if TRIGGER not in types:
        raise CCDMPError(f"service {service} has type {', '.join(types)}, not {TRIGGER}")
    return session.trigger(service, timeout=timeout)


def call(service: str, sets=(), timeout: float = 10.0,
         stop_event: threading.Event | None = None) -> int:
    """
    Set parameters, then call a ``std_srvs/srv/Trigger`` service.

    Parameters
    ----------
    service : str
        The Trigger service.
    sets : iterable of str
        ``NODE:NAME=VALUE`` items (see :func:`parse_set`), all checked, then set atomically
        (all or none) before the call.
    timeout : float
        Seconds (> 0) to wait for each service and each answer.
    stop_event : threading.Event, optional
        Interrupts when set (SIGINT/SIGTERM set it too).

    Returns
    -------
    int
        0 ``success: true``, 1 ``success: false``, 2 bad input or failure, 130 interrupted.

    """
    from ccdmp_ros.ros.names import normalise_name, unique_name
    from ccdmp_ros.ros.session import RosSession
    from ccdmp_ros.ros.tool_support import error, positive_option, stop_on_signals

    stop = stop_event or threading.Event()
    try:
        timeout = positive_option("--timeout", timeout)
        service = normalise_name(service, "service")
        parsed = [parse_set(item) for item in sets or ()]
        with stop_on_signals(stop), RosSession(unique_name("ccdmp_call"), stop=stop) as session:
            if parsed:
                _set_all(session, parsed, timeout)
            response = _trigger(session, service, timeout)
    except CCDMPError as exc:
        error(exc, "call")
        return 2
    except KeyboardInterrupt:
        error("interrupted", "call")
        return 130
    print(json.dumps({"success": bool(response.success), "message": response.message}), flush=True)
    return 0 if response.success else 1


def main(args: argparse.Namespace) -> int:
    """``ccdmp call``: :func:`call` with the parsed arguments."""
    return call(args.service, sets=args.set, timeout=args.timeout)
