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
Parameter messages for another node's parameters: values in, ``rcl_interfaces`` messages out.

A value typed on a command line (YAML: ``2``, ``true``, ``[a, b]``) does not always have the
type the node declared; :func:`parameter_msg` converts where the intent is clear: an integer
for a double (``rate_hz=200``), any value for a string (its text), numbers for a double array,
anything for a string array, and an empty list for whatever array type is declared.

:func:`set_parameters_checked` is what ``ccdmp call --set`` and ``ccdmp param set`` do: check
every value against the node's declarations first (node there, parameter declared, not
read-only, value of its type), then set each node's values atomically, so a list whose last
entry is bad changes nothing.
"""

from __future__ import annotations

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["parameter_msg", "parameter_value", "TYPE_NAMES", "type_name", "format_value", "checked_parameter_msg",
           "set_parameters_checked"]

T = ParameterType

_EMPTY_ARRAY_TYPES = {
    T.PARAMETER_BOOL_ARRAY: Parameter.Type.BOOL_ARRAY,
    T.PARAMETER_INTEGER_ARRAY: Parameter.Type.INTEGER_ARRAY,
    T.PARAMETER_DOUBLE_ARRAY: Parameter.Type.DOUBLE_ARRAY,
    T.PARAMETER_STRING_ARRAY: Parameter.Type.STRING_ARRAY,
}


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _is_number(v) -> bool:
    return _is_int(v) or isinstance(v, float)


def _all_numbers(values) -> bool:
    return all(_is_number(v) for v in values)


def _list_as_declared(name: str, value: list, current_type: int) -> list:
    if any(isinstance(v, (list, dict)) or v is None for v in value):
        raise CCDMPError(f"parameter {name}: lists must hold plain values")
    if current_type == T.PARAMETER_STRING_ARRAY:
        return [str(v) for v in value]
    doubles = current_type == T.PARAMETER_DOUBLE_ARRAY or any(isinstance(v, float) for v in value)
    if doubles and _all_numbers(value):
        return [float(v) for v in value]  # also [3, 4.5] for an undeclared parameter
    return value


#: The range of a ROS integer parameter (int64).
_INT64 = (-2 ** 63, 2 ** 63 - 1)


def _check_int64(name: str, value) -> None:
    ints = value if isinstance(value, list) else [value]
    if any(_is_int(v) and not _INT64[0] <= v <= _INT64[1] for v in ints):
        raise CCDMPError(f"parameter {name}: {value!r} is not a parameter value (integers are 64-bit)")


def _as_declared(name: str, value, text: str, current_type: int):
    _check_int64(name, value)
    if isinstance(value, dict):
        raise CCDMPError(f"parameter {name}: a mapping is not a parameter value")
    if current_type == T.PARAMETER_DOUBLE and _is_int(value):
        return float(value)
    if current_type == T.PARAMETER_STRING and not isinstance(value, str):
        return text.strip()
    if isinstance(value, list):
        return _list_as_declared(name, value, current_type)
    return value


def parameter_msg(name: str, value, text: str | None = None,
                  current_type: int = T.PARAMETER_NOT_SET) -> ParameterMsg:
    """
    Return an ``rcl_interfaces/msg/Parameter`` for ``value``, matching the declared type where it helps.

    Parameters
    ----------
    name : str
        Parameter name.
    value : bool, int, float, str or list of them
        The value (as parsed, e.g. from YAML).
    text : str, optional
        The value as typed (used when the parameter is a string); default ``str(value)``.
    current_type : int
        The ``ParameterType`` the node reports for the parameter (``PARAMETER_NOT_SET``: unknown).

    Raises
    ------
    CCDMPError
        If the value cannot be a parameter value (a mapping, nested lists, mixed types, ...).

    """
    value = _as_declared(name, value, str(value) if text is None else text, current_type)
    if isinstance(value, list) and not value:
        ptype = _EMPTY_ARRAY_TYPES.get(current_type, Parameter.Type.STRING_ARRAY)
        return Parameter(name, ptype, []).to_parameter_msg()
    try:
        return Parameter(name, value=value).to_parameter_msg()
    except (TypeError, ValueError, AssertionError) as exc:
        raise CCDMPError(f"parameter {name}: {value!r} is not a parameter value ({exc})") from exc


def parameter_value(name: str, value_msg):
    """Return the Python value of an ``rcl_interfaces/msg/ParameterValue`` (None when not set)."""
    return Parameter.from_parameter_msg(ParameterMsg(name=name, value=value_msg)).value


# ---------------------------------------------------------------------------- checked, atomic sets

#: ``ParameterType`` -> the name ``ccdmp param`` prints.
TYPE_NAMES = {
    T.PARAMETER_NOT_SET: "not set",
    T.PARAMETER_BOOL: "bool",
    T.PARAMETER_INTEGER: "integer",
    T.PARAMETER_DOUBLE: "double",
    T.PARAMETER_STRING: "string",
    T.PARAMETER_BYTE_ARRAY: "byte_array",
    T.PARAMETER_BOOL_ARRAY: "bool_array",
    T.PARAMETER_INTEGER_ARRAY: "integer_array",
    T.PARAMETER_DOUBLE_ARRAY: "double_array",
    T.PARAMETER_STRING_ARRAY: "string_array",
}


def type_name(ptype: int) -> str:
    """Return the name of a ``ParameterType`` value (``double``, ``string_array``, ...)."""
    return TYPE_NAMES.get(int(ptype), f"type {ptype}")


def format_value(value) -> str:
    """
    Return a parameter value as ``ccdmp param`` prints it and ``ccdmp param set`` reads it back.

    Strings as they are (``''`` when empty), everything else as JSON (``true``, ``2.5``, ``["/a"]``).
    """
    import json

    if isinstance(value, str):
        return value if value else "''"
    if value is None:
        return "(not set)"
    if not isinstance(value, (bool, int, float)):
        value = list(value)
    return json.dumps(value)


def _allowed_types(descriptor, current_type: int) -> set[int] | None:
    """Return the value types a parameter accepts, None for any (dynamic typing without a type)."""
    declared = int(descriptor.type) or int(current_type)
    if descriptor.dynamic_typing:
        if declared == T.PARAMETER_DOUBLE:
            return {T.PARAMETER_DOUBLE, T.PARAMETER_INTEGER}  # a number parameter (ParamSpec)
        return None
    return {declared} if declared else None


def checked_parameter_msg(name: str, value, text: str, descriptor, current_type: int) -> ParameterMsg:
    """
    Return the ``Parameter`` message of ``value`` converted to the declared type, refused unless the node would take it.

    Checks what is known before setting anything: the parameter is not read-only and the value
    has (or converts to) its declared type. The node's own checks (ranges, choices) come when the
    values are set, atomically.

    Raises
    ------
    CCDMPError
        ``"<name> is read-only ..."`` or ``"<name> is a <type> parameter, <text> is not a <type>"``.

    """
    if descriptor.read_only:
        raise CCDMPError(f"{name} is read-only: set it at start-up (--ros-args -p {name}:=VALUE or a parameter file)")
    declared = int(descriptor.type) or int(current_type)
    msg = parameter_msg(name, value, text, declared)
    allowed = _allowed_types(descriptor, current_type)
    if allowed is not None and msg.value.type not in allowed:
        want = type_name(declared)
        raise CCDMPError(f"{name} is a{'n' if want[0] in 'aeiou' else ''} {want} parameter, "
                         f"{text.strip()!r} is not a{'n' if want[0] in 'aeiou' else ''} {want}")
    return msg


class _NodeSets:
    """The checked messages for one node, and its values before they are set."""

    def __init__(self, node: str):
        self.node = node
        self.items: list[str] = []
        self.msgs: list[ParameterMsg] = []
        self.before: list[ParameterMsg] = []


def _prepare(session, node: str, entries, timeout: float, flag: str) -> _NodeSets:
    """Check every ``(name, value, text)`` of ``entries`` against node ``node``; keep its old values."""
    out = _NodeSets(node)
    what = f"{flag}{node.lstrip('/')}"
    names = [name for name, _, _ in entries]
    session.prepare_parameter_services(node, ("list_parameters", "describe_parameters", "get_parameter_types",
                                              "get_parameters", "set_parameters_atomically"), timeout, what)
    declared = set(session.list_parameter_names(node, timeout, what))
    for name in names:
        if name not in declared:
            raise CCDMPError(f"{flag}{node.lstrip('/')}:{name}: node {node} has no parameter {name!r}")
    descriptors = session.describe_parameter_msgs(node, names, timeout, what)
    types = session.get_parameter_types(node, names, timeout, what)
    values = session.get_parameter_values(node, names, timeout, what)
    for (name, value, text), d, t, v in zip(entries, descriptors, types, values):
        item = f"{node.lstrip('/')}:{name}={text.strip()}"
        try:
            out.msgs.append(checked_parameter_msg(name, value, text, d, t))
        except CCDMPError as exc:
            raise CCDMPError(f"{flag}{item} refused: {exc}") from exc
        out.items.append(item)
        out.before.append(ParameterMsg(name=name, value=v))
    return out


def set_parameters_checked(session, entries, timeout: float = 10.0, flag: str = "--set ") -> list[str]:
    """
    Set ``(node, name, value, text)`` entries all together or not at all.

    Every entry is checked first (the node exists, the parameter is declared, not read-only, and
    the value converts to its type), then each node's values are set with one
    ``set_parameters_atomically`` call; when a node refuses, the nodes already set get their old
    values back. ``session`` is a :class:`~ccdmp_ros.ros.session.RosSession`; ``flag`` starts
    every message (``"--set "`` for ``ccdmp call``, empty for ``ccdmp param set``).

    Returns
    -------
    list of str
        ``NODE:NAME=VALUE`` of every entry set.

    Raises
    ------
    CCDMPError
        The first problem, one line; nothing is left changed.

    """
    by_node: dict[str, list] = {}
    for node, name, value, text in entries:
        by_node.setdefault(node, []).append((name, value, text))
    prepared = [_prepare(session, node, items, timeout, flag) for node, items in by_node.items()]
    done: list[_NodeSets] = []
    for sets in prepared:
        result = session.set_parameters_atomically(sets.node, sets.msgs, timeout, f"{flag}{sets.node.lstrip('/')}")
        if not result.successful:
            for earlier in reversed(done):
                session.set_parameters_atomically(earlier.node, earlier.before, timeout, "restoring")
            reason = " ".join((result.reason or "no reason given").split())
            raise CCDMPError(f"{flag}{', '.join(sets.items)} refused (nothing set): {reason}")
        done.append(sets)
    return [item for sets in prepared for item in sets.items]
