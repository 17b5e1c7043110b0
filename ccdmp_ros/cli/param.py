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
``ccdmp param get|set|list|describe NODE [NAME [VALUE]]``: ``ros2 param`` on a machine without it.

Talks to NODE through its parameter services (a :class:`~ccdmp_ros.ros.session.RosSession`):

* ``get NODE NAME`` prints the value (strings as they are, everything else as JSON);
* ``set NODE NAME VALUE`` converts VALUE (YAML) to the declared type, checks it is settable, sets
  it atomically and prints ``set NODE:NAME=VALUE``; a refusal prints the node's reason;
* ``list NODE`` prints one line per parameter: name, type, value;
* ``describe NODE NAME`` prints the type, description, constraints, ranges, read-only flag and value.

:func:`get`, :func:`set_value`, :func:`list_params` and :func:`describe` are the jobs (keyword
arguments, they return what is printed); :func:`main` is the argparse adapter. Errors (no such
node or parameter, a refused value, a timeout) are one line ``ccdmp param: error: ...``, exit 2.
"""

from __future__ import annotations

import argparse
import contextlib
import threading

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["add_arguments", "get", "set_value", "list_params", "describe", "main"]

DEFAULT_TIMEOUT = 10.0


def add_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the ``param`` sub-commands to ``parser`` (a subparser); return it."""
    sub = parser.add_subparsers(dest="param_command", required=True, metavar="{get,set,list,describe}")
    specs = (
        ("get", "print a parameter's value", ("node", "name")),
        ("set", "set a parameter (VALUE converted to its declared type)", ("node", "name", "value")),
        ("list", "list a node's parameters: name, type, value", ("node",)),
        ("describe", "describe a parameter: type, description, constraints, read-only", ("node", "name")),
    )
    helps = {"node": "node name, e.g. /ccdmp or /left/ccdmp", "name": "parameter name, e.g. rate_hz",
             "value": "the new value as YAML: true, 200, 2.5, text, [a, b]"}
    for verb, text, positionals in specs:
        sp = sub.add_parser(verb, help=text, description=text)
        for p in positionals:
            sp.add_argument(p, metavar=p.upper(), help=helps[p])
        sp.add_argument("--timeout", type=float, default=DEFAULT_TIMEOUT, metavar="S",
                        help=f"seconds to wait for the node and each answer (default {DEFAULT_TIMEOUT:g})")
    return parser


@contextlib.contextmanager
def _session(timeout: float):
    from ccdmp_ros.ros.names import unique_name
    from ccdmp_ros.ros.session import RosSession
    from ccdmp_ros.ros.tool_support import positive_option, stop_on_signals

    positive_option("--timeout", timeout)
    stop = threading.Event()
    with stop_on_signals(stop), RosSession(unique_name("ccdmp_param"), stop=stop) as session:
        yield session


def _node(node: str) -> str:
    from ccdmp_ros.ros.names import normalise_name

    return normalise_name(node, "node")


def _declared(session, node: str, name: str, timeout: float) -> None:
    if name not in session.list_parameter_names(node, timeout, name):
        raise CCDMPError(f"node {node} has no parameter {name!r}")


def get(node: str, name: str, timeout: float = DEFAULT_TIMEOUT):
    """Return the value of parameter ``name`` of node ``node`` (CCDMPError: no such node or parameter)."""
    from ccdmp_ros.ros.remote_parameters import parameter_value

    node = _node(node)
    with _session(timeout) as session:
        session.prepare_parameter_services(node, ("list_parameters", "get_parameters"), timeout, name)
        _declared(session, node, name, timeout)
        (value,) = session.get_parameter_values(node, [name], timeout, f"get {name}")
    return parameter_value(name, value)


def set_value(node: str, name: str, value: str, timeout: float = DEFAULT_TIMEOUT) -> str:
    """
    Set parameter ``name`` of node ``node`` to ``value`` (YAML text), converted to its declared type.

    Returns ``NODE:NAME=VALUE``; raises CCDMPError when the node, the parameter or the value is refused.
    """
    from ccdmp_ros.cli.call import parse_set
    from ccdmp_ros.ros.remote_parameters import set_parameters_checked

    entry = parse_set(f"{_node(node)}:{name}={value}")
    with _session(timeout) as session:
        (item,) = set_parameters_checked(session, [entry], timeout, flag="")
    return item


def list_params(node: str, timeout: float = DEFAULT_TIMEOUT) -> list[tuple[str, str, object, bool]]:
    """Return ``(name, type, value, read_only)`` of every parameter of node ``node``, sorted by name."""
    from ccdmp_ros.ros.remote_parameters import parameter_value, type_name

    node = _node(node)
    with _session(timeout) as session:
        session.prepare_parameter_services(node, ("list_parameters", "get_parameters", "describe_parameters"),
                                           timeout, "list")
        names = session.list_parameter_names(node, timeout, "list")
        values = session.get_parameter_values(node, names, timeout, "list") if names else []
        descriptors = session.describe_parameter_msgs(node, names, timeout, "list") if names else []
    return [(n, type_name(d.type or v.type), parameter_value(n, v), bool(d.read_only))
            for n, v, d in zip(names, values, descriptors)]


def describe(node: str, name: str, timeout: float = DEFAULT_TIMEOUT) -> dict:
    """
    Describe parameter ``name`` of node ``node``.

    Returns ``{"name", "type", "value", "description", "constraints", "read_only", "dynamic_typing",
    "range"}`` (``range``: ``[from, to, step]`` or None).
    """
    from ccdmp_ros.ros.remote_parameters import parameter_value, type_name

    node = _node(node)
    with _session(timeout) as session:
        session.prepare_parameter_services(node, ("list_parameters", "describe_parameters", "get_parameters"),
                                           timeout, name)
        _declared(session, node, name, timeout)
        (d,) = session.describe_parameter_msgs(node, [name], timeout, name)
        (value,) = session.get_parameter_values(node, [name], timeout, name)
    ranges = list(d.floating_point_range) or list(d.integer_range)
    return {"name": name, "type": type_name(d.type or value.type), "value": parameter_value(name, value),
            "description": d.description, "constraints": d.additional_constraints,
            "read_only": bool(d.read_only), "dynamic_typing": bool(d.dynamic_typing),
            "range": [ranges[0].from_value, ranges[0].to_value, ranges[0].step] if ranges else None}


def describe_lines(info: dict) -> list[str]:
    """Return the lines ``ccdmp param describe`` prints for :func:`describe`'s result."""
    from ccdmp_ros.ros.remote_parameters import format_value

    lines = [f"Parameter name: {info['name']}", f"  Type: {info['type']}",
             f"  Description: {info['description'] or '(none)'}",
             f"  Constraints: {info['constraints'] or '(none)'}"]
    if info["range"] is not None:
        lo, hi, step = info["range"]
        lines.append(f"  Range: {lo:g} to {hi:g}" + (f", step {step:g}" if step else ""))
    lines += [f"  Read only: {str(info['read_only']).lower()}",
              f"  Dynamic typing: {str(info['dynamic_typing']).lower()}",
              f"  Value: {format_value(info['value'])}"]
    return lines


def list_lines(rows) -> list[str]:
    """Return the lines ``ccdmp param list`` prints: name, type and value in columns."""
    from ccdmp_ros.ros.remote_parameters import format_value

    if not rows:
        return []
    kinds = [t + (", read-only" if ro else "") for _, t, _, ro in rows]
    wn = max(len(r[0]) for r in rows)
    wt = max(len(k) for k in kinds)
    return [f"{n:<{wn}}  {k:<{wt}}  {format_value(v)}" for (n, _, v, _), k in zip(rows, kinds)]


def main(args: argparse.Namespace) -> int:
    """``ccdmp param``: run the sub-command and print its result; return 0."""
    from ccdmp_ros.ros.remote_parameters import format_value

    verb = args.param_command
    if verb == "get":
        lines = [format_value(get(args.node, args.name, timeout=args.timeout))]
    elif verb == "set":
        lines = [f"set {set_value(args.node, args.name, args.value, timeout=args.timeout)}"]
    elif verb == "list":
        lines = list_lines(list_params(args.node, timeout=args.timeout))
    else:
        lines = describe_lines(describe(args.node, args.name, timeout=args.timeout))
    for line in lines:
        print(line, flush=True)
    return 0
