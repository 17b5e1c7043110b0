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
Parameter messages for other nodes' parameters (ccdmp_ros.ros.remote_parameters), both ways, and checked sets.

No DDS: the messages are plain values, and :func:`set_parameters_checked` is given a stand-in for the
session's parameter-service calls that keeps the nodes' parameters and records every set.
"""

from array import array
import math
import os

import pytest
from rcl_interfaces.msg import ParameterDescriptor, ParameterType, ParameterValue, SetParametersResult

from ccdmp_ros.cli.call import parse_set
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.parameters import check_positive, FloatListSpec, ParamSpec
from ccdmp_ros.ros.remote_parameters import (checked_parameter_msg, format_value, parameter_msg, parameter_value,
                                             set_parameters_checked, type_name, TYPE_NAMES)

T = ParameterType
#: rosidl's Python messages check their fields' ranges only with ROS_PYTHON_CHECK_FIELDS=1 (off by default).
FIELDS_CHECKED = os.environ.get("ROS_PYTHON_CHECK_FIELDS", "") == "1"


def converted(name, value, text=None, current_type=T.PARAMETER_NOT_SET):
    """Return the (type, Python value) of the message :func:`parameter_msg` makes."""
    msg = parameter_msg(name, value, text, current_type)
    assert msg.name == name
    return msg.value.type, parameter_value(name, msg.value)


@pytest.mark.parametrize("value,text,current,ptype,expected", [
    (200, None, T.PARAMETER_DOUBLE, T.PARAMETER_DOUBLE, 200.0),
    (200, None, T.PARAMETER_NOT_SET, T.PARAMETER_INTEGER, 200),
    (2, " 2 ", T.PARAMETER_STRING, T.PARAMETER_STRING, "2"),
    (True, "true", T.PARAMETER_STRING, T.PARAMETER_STRING, "true"),
    ([1, 2], "[1, 2]", T.PARAMETER_STRING, T.PARAMETER_STRING, "[1, 2]"),
    ([1, "a", True], None, T.PARAMETER_STRING_ARRAY, T.PARAMETER_STRING_ARRAY, ["1", "a", "True"]),
    ([3, 4.5], None, T.PARAMETER_NOT_SET, T.PARAMETER_DOUBLE_ARRAY, [3.0, 4.5]),
    ([3, 4], None, T.PARAMETER_DOUBLE_ARRAY, T.PARAMETER_DOUBLE_ARRAY, [3.0, 4.0]),
    ([3, 4], None, T.PARAMETER_NOT_SET, T.PARAMETER_INTEGER_ARRAY, [3, 4]),
    ([], None, T.PARAMETER_INTEGER_ARRAY, T.PARAMETER_INTEGER_ARRAY, []),
    ([], None, T.PARAMETER_DOUBLE_ARRAY, T.PARAMETER_DOUBLE_ARRAY, []),
    ([], None, T.PARAMETER_BOOL_ARRAY, T.PARAMETER_BOOL_ARRAY, []),
    ([], None, T.PARAMETER_NOT_SET, T.PARAMETER_STRING_ARRAY, []),
])
def test_a_typed_value_converts_to_the_declared_type_where_the_intent_is_clear(value, text, current, ptype, expected):
    got, back = converted("p", value, text, current)
    assert got == ptype
    assert (list(back) if isinstance(back, array) else back) == expected


@pytest.mark.parametrize("value,message", [
    ({"a": 1}, "parameter p: a mapping is not a parameter value"),
    ([[1]], "parameter p: lists must hold plain values"),
    ([None, 1], "parameter p: lists must hold plain values"),
    ([1, "a"], "parameter p: [1, 'a'] is not a parameter value ("),
    (b"ab", "parameter p: b'ab' is not a parameter value ("),
])
def test_a_value_that_cannot_be_a_parameter_is_refused_in_one_line(value, message):
    with pytest.raises(CCDMPError) as err:
        parameter_msg("p", value)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


@pytest.mark.parametrize("value", [
    2 ** 63,
    -2 ** 63 - 1,
    [2 ** 63],
])
def test_an_integer_beyond_64_bits_is_refused_as_no_parameter_value(value):
    with pytest.raises(CCDMPError, match="is not a parameter value"):
        parameter_msg("n", value)


@pytest.mark.parametrize("value", [True, False, 0, 2 ** 63 - 1, -2 ** 63, 0.1, -0.0, 5e-324, 1.7976931348623157e308,
                                   math.inf, "", "world", "\u00fcml\u00e4ut /x", [True, False], [1, -2],
                                   [0.1, 2.5], ["/a", ""]])
def test_a_parameter_message_round_trips_exactly(value):
    _ptype, back = converted("p", value)
    back = list(back) if isinstance(back, array) else back
    assert back == value and type(back) is type(value)
    if isinstance(value, float):
        assert math.copysign(1.0, back) == math.copysign(1.0, value)  # -0.0 stays -0.0


NUMBER = ParamSpec("rate_hz", 100.0, "Output rate in Hz.", check_positive()).descriptor()
POSE = FloatListSpec("goal_frame_pose", [], "Pose of the goal frame.").descriptor()


def check(name, text, descriptor, current_type):
    """Return the Python value of what ``NODE:name=text`` (as ``ccdmp call --set`` reads it) is checked to."""
    _node, name, value, text = parse_set(f"/n:{name}={text}")
    msg = checked_parameter_msg(name, value, text, descriptor, current_type)
    back = parameter_value(name, msg.value)
    return list(back) if isinstance(back, array) else back


def test_a_checked_value_has_the_declared_type_or_is_refused_naming_the_parameter():
    assert check("rate_hz", "200", NUMBER, T.PARAMETER_DOUBLE) == 200.0  # a number parameter takes an integer
    assert check("count", "7", ParameterDescriptor(type=T.PARAMETER_INTEGER), T.PARAMETER_INTEGER) == 7
    assert check("topics", "[/a, /b]", ParameterDescriptor(type=T.PARAMETER_STRING_ARRAY), 0) == ["/a", "/b"]
    assert check("goal_frame_pose", "abc", POSE, T.PARAMETER_NOT_SET) == "abc"  # any type: the node checks it
    refusals = [
        ("rate_hz", "fast", NUMBER, T.PARAMETER_DOUBLE, "rate_hz is a double parameter, 'fast' is not a double"),
        ("rate_hz", "true", NUMBER, T.PARAMETER_DOUBLE, "rate_hz is a double parameter, 'true' is not a double"),
        ("count", "2.5", ParameterDescriptor(type=T.PARAMETER_INTEGER), T.PARAMETER_INTEGER,
         "count is an integer parameter, '2.5' is not an integer"),
        ("autostart", "maybe", ParameterDescriptor(type=T.PARAMETER_BOOL), T.PARAMETER_BOOL,
         "autostart is a bool parameter, 'maybe' is not a bool"),
        ("ids", " [1.5] ", ParameterDescriptor(), T.PARAMETER_INTEGER_ARRAY,
         "ids is an integer_array parameter, '[1.5]' is not an integer_array"),
        ("partner_topics", "[/a]", ParameterDescriptor(type=T.PARAMETER_STRING_ARRAY, read_only=True), 0,
         "partner_topics is read-only: set it at start-up (--ros-args -p partner_topics:=VALUE or a parameter file)"),
    ]
    for name, text, descriptor, current, message in refusals:
        with pytest.raises(CCDMPError) as err:
            check(name, text, descriptor, current)
        assert str(err.value) == message
    assert [type_name(t) for t in (T.PARAMETER_DOUBLE, T.PARAMETER_STRING_ARRAY, 99)] == [
        "double", "string_array", "type 99"]
    assert set(TYPE_NAMES) == set(range(10))  # every ParameterType has its name
    assert parameter_value("p", ParameterValue()) is None  # a parameter not set


READ_BACK = [(2.5, NUMBER, T.PARAMETER_DOUBLE), (0.1, NUMBER, T.PARAMETER_DOUBLE), (-0.0, NUMBER, T.PARAMETER_DOUBLE),
             (7, ParameterDescriptor(type=T.PARAMETER_INTEGER), T.PARAMETER_INTEGER),
             (False, ParameterDescriptor(type=T.PARAMETER_BOOL), T.PARAMETER_BOOL),
             ("world", ParameterDescriptor(type=T.PARAMETER_STRING), T.PARAMETER_STRING),
             ("true", ParameterDescriptor(type=T.PARAMETER_STRING), T.PARAMETER_STRING),
             ("", ParameterDescriptor(type=T.PARAMETER_STRING), T.PARAMETER_STRING),
             (["/a", "/b"], ParameterDescriptor(type=T.PARAMETER_STRING_ARRAY), T.PARAMETER_STRING_ARRAY),
             ([3.0, 4.5], ParameterDescriptor(type=T.PARAMETER_DOUBLE_ARRAY), T.PARAMETER_DOUBLE_ARRAY),
             ([0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0], POSE, T.PARAMETER_DOUBLE_ARRAY)]


@pytest.mark.parametrize("value,descriptor,current", READ_BACK + [
    pytest.param(1e-05, NUMBER, T.PARAMETER_DOUBLE),
    pytest.param(1e16, NUMBER, T.PARAMETER_DOUBLE),
    pytest.param([1e-05, 2.0], ParameterDescriptor(type=T.PARAMETER_DOUBLE_ARRAY), T.PARAMETER_DOUBLE_ARRAY),
])
def test_a_printed_value_reads_back_as_the_same_value(value, descriptor, current):
    text = format_value(value)
    assert "\n" not in text
    assert check("p", text, descriptor, current) == value


class Nodes:
    """
    The parameter services of some nodes, as the session calls them.

    ``params`` is ``{node: {name: (descriptor, value)}}``; ``refuse`` is ``{(node, name): reason}``, the
    node's own checks when values are set; every ``set_parameters_atomically`` call is kept in ``sets``.
    """

    def __init__(self, params, refuse=None):
        self.descriptors = {n: {k: d for k, (d, _) in p.items()} for n, p in params.items()}
        self.values = {n: {k: parameter_msg(k, v).value for k, (_, v) in p.items()} for n, p in params.items()}
        self.refuse = refuse or {}
        self.sets = []

    def state(self):
        """Return every node's current values as Python values."""
        return {n: {k: parameter_value(k, v) for k, v in p.items()} for n, p in self.values.items()}

    def prepare_parameter_services(self, node, suffixes, timeout, what):
        if node not in self.values:
            raise CCDMPError(f"{what}: node {node} not found")

    def list_parameter_names(self, node, timeout, what):
        if node not in self.values:
            raise CCDMPError(f"{what}: node {node} not found")
        return sorted(self.values[node])

    def describe_parameter_msgs(self, node, names, timeout, what):
        return [self.descriptors[node][n] for n in names]

    def get_parameter_types(self, node, names, timeout, what):
        return [self.values[node][n].type for n in names]

    def get_parameter_values(self, node, names, timeout, what):
        return [self.values[node][n] for n in names]

    def set_parameters_atomically(self, node, msgs, timeout, what):
        self.sets.append((node, {m.name: parameter_value(m.name, m.value) for m in msgs}))
        for m in msgs:
            if (node, m.name) in self.refuse:
                return SetParametersResult(successful=False, reason=self.refuse[(node, m.name)])
        for m in msgs:
            self.values[node][m.name] = m.value
        return SetParametersResult(successful=True)


def two_nodes(refuse=None):
    """Return a tracker and a ccdmp node with a few parameters each."""
    double, boolean = ParameterDescriptor(type=T.PARAMETER_DOUBLE), ParameterDescriptor(type=T.PARAMETER_BOOL)
    string = ParameterDescriptor(type=T.PARAMETER_STRING)
    return Nodes({"/leader_tracker": {"rate_hz": (NUMBER, 100.0), "world_frame": (string, "world")},
                  "/ccdmp": {"temporal_factor_ratio": (double, 1.0), "autostart": (boolean, True)}}, refuse)


def test_checked_sets_go_through_all_together_or_leave_every_node_as_it_was():
    nodes = two_nodes()
    items = set_parameters_checked(nodes, [("/leader_tracker", "rate_hz", 50, "50"),
                                           ("/ccdmp", "temporal_factor_ratio", 2, "2"),
                                           ("/leader_tracker", "world_frame", "map", " map ")])
    assert items == ["leader_tracker:rate_hz=50", "leader_tracker:world_frame=map", "ccdmp:temporal_factor_ratio=2"]
    assert nodes.sets == [("/leader_tracker", {"rate_hz": 50.0, "world_frame": "map"}),  # one atomic set per node
                          ("/ccdmp", {"temporal_factor_ratio": 2.0})]
    assert nodes.state()["/ccdmp"]["temporal_factor_ratio"] == 2.0

    # the second node refuses: the first gets its old values back, and the reason comes in one line
    nodes = two_nodes(refuse={("/ccdmp", "temporal_factor_ratio"): "temporal_factor_ratio must be\n  at most 10"})
    before = nodes.state()
    with pytest.raises(CCDMPError) as err:
        set_parameters_checked(nodes, [("/leader_tracker", "rate_hz", 50, "50"),
                                       ("/ccdmp", "temporal_factor_ratio", 20, "20")])
    assert str(err.value) == ("--set ccdmp:temporal_factor_ratio=20 refused (nothing set): "
                              "temporal_factor_ratio must be at most 10")
    assert nodes.sets[-1] == ("/leader_tracker", {"rate_hz": 100.0})
    assert nodes.state() == before


@pytest.mark.parametrize("entries,message", [
    ([("/leader_tracker", "rate_hz", 50, "50"), ("/ccdmp", "autostart", "maybe", "maybe")],
     "--set ccdmp:autostart=maybe refused: autostart is a bool parameter, 'maybe' is not a bool"),
    ([("/leader_tracker", "rate_hz", 50, "50"), ("/ccdmp", "ghost", 1, "1")],
     "--set ccdmp:ghost: node /ccdmp has no parameter 'ghost'"),
    ([("/ccdmp", "autostart", False, "false"), ("/nobody", "x", 1, "1")], "--set nobody: node /nobody not found"),
])
def test_a_bad_entry_anywhere_is_found_before_anything_is_set(entries, message):
    nodes = two_nodes()
    with pytest.raises(CCDMPError) as err:
        set_parameters_checked(nodes, entries)
    assert str(err.value) == message
    assert nodes.sets == []
