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
Described, validated node parameters (ccdmp_ros.ros.parameters): the checks, the specs, the declaration on a node.

The checks and specs are plain values; :class:`DescribedParameters` is tried on one in-process rclpy node
(its start-up overrides given as ``--ros-args -p``), so those tests are ``dds``.
"""

from array import array
import math

import pytest
from rcl_interfaces.msg import ParameterType
import rclpy
from rclpy.exceptions import InvalidParameterValueException
from rclpy.node import Node
from rclpy.parameter import Parameter

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.names import unique_name
from ccdmp_ros.ros.parameters import (check_int_range, check_non_empty, check_non_negative, check_one_of,
                                      check_positive, check_topic, check_topic_list, DescribedParameters,
                                      FloatListSpec, MAX_RATE_HZ, MAX_TIMEOUT_S, MIN_RATE_HZ, MIN_TIMEOUT_S,
                                      ParamSpec, RATE_CONSTRAINTS)

RATE = check_positive(MAX_RATE_HZ, MIN_RATE_HZ)
TIMEOUT = check_non_negative(MAX_TIMEOUT_S, MIN_TIMEOUT_S)


def seven_or_none(v):
    """Return why a pose list is refused: it must hold 0 or 7 numbers."""
    return None if len(v) in (0, 7) else f"must hold 0 or 7 numbers, got {len(v)}"


def specs():
    """Return the specs of a small node: a rate, a mode, a read-only count, a pose list."""
    return [ParamSpec("rate_hz", 100.0, "Output rate in Hz.", RATE, constraints=RATE_CONSTRAINTS),
            ParamSpec("mode", "auto", "Mode.", check_one_of("auto", "manual")),
            ParamSpec("n_basis", 30, "Basis functions.", check_int_range(2, 1000), read_only=True),
            FloatListSpec("goal_frame_pose", [], "Pose of the goal frame.", seven_or_none)]


def test_a_bounded_number_check_names_the_bound_it_missed():
    assert [RATE(v) for v in (MIN_RATE_HZ, MAX_RATE_HZ, 100, 100.0)] == [None] * 4
    below, above = math.nextafter(MIN_RATE_HZ, 0.0), math.nextafter(MAX_RATE_HZ, math.inf)
    assert RATE(below) == f"must be at least 0.1, got {below!r}"
    assert RATE(above) == f"must be at most 10000, got {above!r}"
    for v in (0, -1.0, math.nan, math.inf, -math.inf, True, "100", None):
        assert RATE(v) == f"must be a finite number > 0, got {v!r}"
    # a time-out of 0 means "none": allowed below the minimum, and -0.0 is 0
    assert [TIMEOUT(v) for v in (0, 0.0, -0.0, MIN_TIMEOUT_S, MAX_TIMEOUT_S)] == [None] * 5
    assert TIMEOUT(5e-4) == "must be at least 0.001 (or 0), got 0.0005"
    assert TIMEOUT(-1e-300) == "must be a finite number >= 0, got -1e-300"
    assert TIMEOUT(86400.5) == "must be at most 86400, got 86400.5"


def test_integer_choice_and_string_checks():
    n = check_int_range(2, 1000)
    assert n(2) is None and n(1000) is None
    assert [n(v) for v in (1, 1001, 30.0, True, "30")] == [
        f"must be an integer in [2, 1000], got {v!r}" for v in (1, 1001, 30.0, True, "30")]
    mode = check_one_of("auto", "manual")
    assert mode("manual") is None and mode("Auto") == "must be one of auto, manual, got 'Auto'"
    assert check_non_empty("world") is None
    for v in ("", " world", "world\n", 3):
        assert check_non_empty(v) == f"must be a non-empty string without surrounding spaces, got {v!r}"


def test_topic_checks_refuse_invalid_names_in_one_line():
    topic = check_topic()
    assert [topic(v) for v in ("/partner/pose", "~/state", "relative/ok")] == [None] * 3
    assert topic("") == "must be a topic name, got ''" and check_topic(allow_empty=True)("") is None
    reason = topic("not a topic")
    assert reason.startswith("must be a valid topic name, got 'not a topic' (") and "\n" not in reason
    assert check_topic_list(["/a", "/b"]) is None
    assert check_topic_list([]) == "must be a non-empty list of topic names, got []"
    assert check_topic_list("/a") == "must be a non-empty list of topic names, got '/a'"
    assert check_topic_list(["/a", "/a"]) == "must not list a topic twice, got ['/a', '/a']"
    assert check_topic_list(["/a", "b c"]).startswith("has an entry that must be a valid topic name, got 'b c'")


def test_a_number_spec_takes_integers_reads_floats_and_prefixes_its_name():
    rate, mode, n_basis, _ = specs()
    assert rate.reason(200) is None
    assert rate.coerce(200) == 200.0 and isinstance(rate.coerce(200), float)
    assert rate.reason("200") == "rate_hz must be a number, got '200'"
    assert rate.reason(True) == "rate_hz must be a number, got True"
    assert rate.reason(-1) == "rate_hz must be a finite number > 0, got -1"
    d = rate.descriptor()
    assert (d.name, d.type, d.dynamic_typing, d.read_only, d.description, d.additional_constraints) == (
        "rate_hz", ParameterType.PARAMETER_DOUBLE, True, False, "Output rate in Hz.", "0.1 <= rate_hz <= 10000")
    assert mode.reason("x") == "mode must be one of auto, manual, got 'x'"
    d = n_basis.descriptor()
    assert (d.read_only, d.dynamic_typing) == (True, False)  # an integer stays an integer: rclpy types it
    assert n_basis.reason(30.0) == "n_basis must be an integer in [2, 1000], got 30.0"


def test_a_float_list_spec_reads_unset_as_empty_and_refuses_anything_but_numbers():
    pose = specs()[3]
    assert pose.descriptor().dynamic_typing
    assert pose.reason(None) is None and pose.coerce(None) == []
    for ok in ([0, 0, 1, 0, 0, 0, 1], (0.5, 0, 1.2, 0, 0, 0.7, 0.7), array("d", [0.0] * 7), []):
        assert pose.reason(ok) is None
    assert pose.coerce([0, 0, 1, 0, 0, 0, 1]) == [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
    assert all(isinstance(v, float) for v in pose.coerce(array("q", [1, 2])))
    for bad in ("0 0 1 0 0 0 1", b"1234567", 5, [True] * 7, ["0"] * 7):
        assert pose.reason(bad) == f"goal_frame_pose must be a list of numbers, got {bad!r}"
    assert pose.reason([0.0] * 6) == "goal_frame_pose must hold 0 or 7 numbers, got 6"


class ErrorLog:
    """A logger that keeps its error lines."""

    def __init__(self):
        self.lines = []

    def error(self, message):
        self.lines.append(message)


@pytest.fixture
def context(ros_domain):
    """Yield an rclpy context on the test's domain, shut down afterwards."""
    ctx = rclpy.Context()
    rclpy.init(context=ctx, domain_id=ros_domain)
    try:
        yield ctx
    finally:
        ctx.try_shutdown()


def make_node(context, *overrides):
    """Return a node started with ``--ros-args -p NAME:=VALUE`` for each override."""
    args = ["--ros-args"] + [a for o in overrides for a in ("-p", o)] if overrides else None
    return Node(unique_name("params_probe"), context=context, cli_args=args, use_global_arguments=False,
                enable_rosout=False, start_parameter_services=False)


@pytest.mark.dds
def test_start_up_overrides_are_validated_and_read_back_coerced(context):
    node = make_node(context, "rate_hz:=200", "goal_frame_pose:=[0, 0, 1, 0, 0, 0, 1]")
    try:
        changes = []
        params = DescribedParameters(node, specs(), on_change=changes.append)
        assert params["rate_hz"] == 200.0 and isinstance(params["rate_hz"], float)
        assert params["goal_frame_pose"] == [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]
        assert params.values == {"rate_hz": 200.0, "mode": "auto", "n_basis": 30,
                                 "goal_frame_pose": [0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0]}
        assert changes == []  # the declaration is no change
        assert node.describe_parameter("rate_hz").additional_constraints == RATE_CONSTRAINTS
    finally:
        node.destroy_node()
    bad = make_node(context, "rate_hz:=-5")
    try:
        with pytest.raises(InvalidParameterValueException, match="rate_hz must be a finite number > 0, got -5"):
            DescribedParameters(bad, specs())
    finally:
        bad.destroy_node()


@pytest.mark.dds
def test_run_time_changes_are_refused_with_the_reason_or_stored_then_handed_over(context):
    node = make_node(context)
    try:
        changes = []
        params = DescribedParameters(node, specs(), on_change=changes.append)
        with pytest.raises(CCDMPError) as err:
            params.set_parameter("rate_hz", 20000.0)
        assert str(err.value) == "rate_hz must be at most 10000, got 20000.0"
        (result,) = node.set_parameters([Parameter("mode", value="fast")])
        assert not result.successful and result.reason == "mode must be one of auto, manual, got 'fast'"
        assert params["rate_hz"] == 100.0 and node.get_parameter("rate_hz").value == 100.0 and changes == []
        with pytest.raises(CCDMPError, match="n_basis"):
            params.set_parameter("n_basis", 40)  # read-only: refused by rclpy, named
        assert params["n_basis"] == 30
        params.set_parameter("rate_hz", 50)  # an integer for a number parameter
        assert params["rate_hz"] == 50.0 and changes == [{"rate_hz": 50.0}]
        results = node.set_parameters_atomically([Parameter("mode", value="manual"),
                                                  Parameter("goal_frame_pose", value=[1, 2, 3, 0, 0, 0, 1])])
        assert results.successful
        assert changes[-1] == {"mode": "manual", "goal_frame_pose": [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]}
    finally:
        node.destroy_node()


@pytest.mark.dds
def test_a_failing_change_handler_is_logged_and_the_value_stays_stored(context):
    node = make_node(context)
    log = ErrorLog()
    node.get_logger = lambda: log
    try:
        def fail(changed):
            raise RuntimeError("timer period overflow")

        params = DescribedParameters(node, specs(), on_change=fail)
        params.set_parameter("rate_hz", 250.0)
        assert params["rate_hz"] == 250.0 and node.get_parameter("rate_hz").value == 250.0
        assert log.lines == ["parameter(s) rate_hz stored but not applied: RuntimeError: timer period overflow"]
    finally:
        node.destroy_node()
