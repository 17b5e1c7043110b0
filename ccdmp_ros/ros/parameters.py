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
Described and validated node parameters: :class:`ParamSpec`, :class:`DescribedParameters`, checks.

Every node parameter is declared from a :class:`ParamSpec` with a
``rcl_interfaces/msg/ParameterDescriptor`` (description, constraints, read-only flag) and is
validated in an ``add_on_set_parameters_callback``: a bad value -- at start-up from
``--ros-args -p`` or at run time through the parameter services -- is refused with
``SetParametersResult(successful=False, reason='<name> must be ..., got ...')``. Accepted
changes are handed to the node after they are stored (``add_post_set_parameters_callback``),
so validation has no side effects. Floating-point parameters accept integers too
(``-p rate_hz:=200`` works); they are read back as ``float``.

A declared range is one the node can honour: a value inside it never fails where it is used (a
rate whose period overflows a timer, a timeout whose nanoseconds overflow an integer, are outside
every range). Should a node's handling of an accepted change fail all the same, the error is
logged and the node keeps running.

The ``check_*`` functions make the checks: each check takes the value and returns None when it
is acceptable, else the tail of a one-line reason (``"must be ..., got ..."``); the parameter
name is prefixed by :meth:`ParamSpec.reason`.
"""

from __future__ import annotations

from dataclasses import dataclass
import math
from typing import Any, Callable, Iterable

from rcl_interfaces.msg import ParameterDescriptor, ParameterType, SetParametersResult

from ccdmp_ros.core.errors import CCDMPError

__all__ = [
    "ParamSpec",
    "StringListSpec",
    "DescribedParameters",
    "check_positive",
    "check_non_negative",
    "check_int_range",
    "check_one_of",
    "check_non_empty",
    "check_topic",
    "check_topic_list",
    "FloatListSpec",
    "is_number",
    "MIN_RATE_HZ", "MAX_RATE_HZ", "MIN_TIMEOUT_S", "MAX_TIMEOUT_S", "RATE_CONSTRAINTS", "TIMEOUT_CONSTRAINTS",
]

#: The control and output rates the nodes honour (Hz): a period of at most 10 s, at least 0.1 ms.
MIN_RATE_HZ = 0.1
MAX_RATE_HZ = 10000.0
#: The time-outs the nodes honour (s): 1 ms to a day (their nanoseconds fit every integer used).
MIN_TIMEOUT_S = 1e-3
MAX_TIMEOUT_S = 86400.0
RATE_CONSTRAINTS = f"{MIN_RATE_HZ:g} <= rate_hz <= {MAX_RATE_HZ:g}"
TIMEOUT_CONSTRAINTS = f"{MIN_TIMEOUT_S:g} <= s <= {MAX_TIMEOUT_S:g}"

Check = Callable[[Any], "str | None"]


def is_number(v) -> bool:
    """Return True for an int or a float (a double parameter takes both), not a bool."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _bounded(lower_ok: Callable[[float], bool], lower_text: str, maximum: float | None,
             minimum: float | None = None, zero_ok: bool = False) -> Check:
    def check(v):
        if not is_number(v) or not math.isfinite(v) or not lower_ok(v):
            return f"must be a finite number {lower_text}, got {v!r}"
        if maximum is not None and v > maximum:
            return f"must be at most {maximum:g}, got {v!r}"
        if minimum is not None and v < minimum and not (zero_ok and v == 0):
            return f"must be at least {minimum:g}{' (or 0)' if zero_ok else ''}, got {v!r}"
        return None

    # the declared range, for the descriptor's constraints and the tests' range edges
    check.minimum, check.maximum, check.zero_ok = minimum, maximum, zero_ok
    check.lower_strict = lower_text == "> 0"
    return check


def check_positive(maximum: float | None = None, minimum: float | None = None) -> Check:
    """
    Check: a finite number > 0 (and <= ``maximum``, >= ``minimum`` if given).

    ``minimum`` is what the code can honour: a rate whose period does not fit a timer, a timeout
    whose nanoseconds overflow, are refused with the range rather than failing where they are used.
    """
    return _bounded(lambda v: v > 0, "> 0", maximum, minimum)


def check_non_negative(maximum: float | None = None, minimum: float | None = None) -> Check:
    """Check: a finite number >= 0 (and <= ``maximum`` if given; 0 or >= ``minimum`` if given)."""
    return _bounded(lambda v: v >= 0, ">= 0", maximum, minimum, zero_ok=True)


def check_int_range(minimum: int, maximum: int) -> Check:
    """Check: an integer in ``[minimum, maximum]``."""

    def check(v):
        if not isinstance(v, int) or isinstance(v, bool) or not minimum <= v <= maximum:
            return f"must be an integer in [{minimum}, {maximum}], got {v!r}"
        return None

    check.minimum, check.maximum = minimum, maximum
    return check


def check_one_of(*choices: str) -> Check:
    """Check: one of the given strings."""

    def check(v):
        if v not in choices:
            return f"must be one of {', '.join(choices)}, got {v!r}"
        return None

    check.choices = choices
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


def check_topic(allow_empty: bool = False) -> Check:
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


@dataclass(frozen=True)
class ParamSpec:
    """
    Declaration of one node parameter.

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
        Human-readable constraints for the descriptor.

    """

    name: str
    default: Any
    description: str
    check: Check | None = None
    read_only: bool = False
    constraints: str = ""

    @property
    def is_number(self) -> bool:
        """Whether this is a floating-point parameter (which accepts integers)."""
        return isinstance(self.default, float)

    def descriptor(self) -> ParameterDescriptor:
        """Return the ``ParameterDescriptor`` declared for this parameter."""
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
        if self.is_number and not is_number(value):
            return f"{self.name} must be a number, got {value!r}"
        if self.check is not None:
            tail = self.check(value)
            if tail is not None:
                return f"{self.name} {tail}"
        return None

    def coerce(self, value):
        """Return the value as the node uses it (float for number parameters, list for arrays)."""
        if self.is_number:
            return float(value)
        if isinstance(self.default, list):
            return list(value)
        return value


class DescribedParameters:
    """
    Declares, validates and tracks a node's parameters.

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
            try:
                self._on_change(changed)
            except Exception as exc:  # noqa: B902 - a parameter the checks let through must not end the node
                self._node.get_logger().error(
                    f"parameter(s) {', '.join(changed)} stored but not applied: {type(exc).__name__}: {exc}")

    def set_parameter(self, name: str, value) -> None:
        """
        Set a parameter from inside the node (validated like any other change).

        Raises
        ------
        CCDMPError
            If the value is refused.

        """
        from rclpy.parameter import Parameter

        result = self._node.set_parameters([Parameter(name, value=value)])[0]
        if not result.successful:
            raise CCDMPError(result.reason)


class StringListSpec(ParamSpec):
    """
    A string-array parameter whose default is the empty list.

    An empty default gives rclpy no element type (it would declare a byte array and refuse the
    strings of a parameter file), so the parameter is dynamically typed and its check keeps it a
    list of strings; a parameter file's ``[]`` (which rcl reads as "not set") reads as empty.
    """

    def descriptor(self) -> ParameterDescriptor:
        """Return the descriptor, dynamically typed."""
        d = super().descriptor()
        d.dynamic_typing = True
        return d

    def reason(self, value) -> str | None:
        """One-line reason why ``value`` is refused, or None (unset reads as empty)."""
        if value is not None and (isinstance(value, (str, bytes)) or not hasattr(value, "__len__")
                                  or not all(isinstance(v, str) for v in value)):
            return f"{self.name} must be a list of strings, got {value!r}"
        return super().reason([] if value is None else list(value))

    def coerce(self, value):
        """Return the value as a list of strings (``[]`` when unset)."""
        return [] if value is None else [str(v) for v in value]


class FloatListSpec(ParamSpec):
    """
    A floating-point array parameter whose default is the empty list ("not given").

    As for an empty string list, an empty default gives rclpy no element type, so the parameter is
    dynamically typed and its check keeps it a list of numbers (integers are accepted: ``[0, 0,
    1, 0, 0, 0, 1]`` on a command line); a parameter file's ``[]`` reads as empty.
    """

    def descriptor(self) -> ParameterDescriptor:
        """Return the descriptor, dynamically typed."""
        d = super().descriptor()
        d.dynamic_typing = True
        return d

    def reason(self, value) -> str | None:
        """One-line reason why ``value`` is refused, or None (unset reads as empty)."""
        if value is not None and (isinstance(value, (str, bytes)) or not hasattr(value, "__len__")
                                  or not all(is_number(v) for v in value)):
            return f"{self.name} must be a list of numbers, got {value!r}"
        return super().reason([] if value is None else list(value))

    def coerce(self, value):
        """Return the value as a list of floats (``[]`` when unset)."""
        return [] if value is None else [float(v) for v in value]
