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
"""

from __future__ import annotations

from rcl_interfaces.msg import Parameter as ParameterMsg
from rcl_interfaces.msg import ParameterType
from rclpy.parameter import Parameter

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["parameter_msg", "parameter_value"]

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


def _as_declared(name: str, value, text: str, current_type: int):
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
