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

"""Names the tools take (ccdmp_ros.ros.names): absolute valid ROS names, unique node names, interface classes."""

import importlib.util
import os

import pytest
from rclpy.validate_node_name import validate_node_name

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.ros.names import get_message_class, normalise_name, unique_name

#: Without rosidl_runtime_py (the PyPI wheels) the type is imported by names.py itself.
FALLBACK_IMPORT = importlib.util.find_spec("rosidl_runtime_py") is None


@pytest.mark.parametrize("typed,absolute", [
    ("chatter", "/chatter"),
    ("  /ccdmp/state\t", "/ccdmp/state"),
    ("left/leader_tracker", "/left/leader_tracker"),
    ("/partner/pose", "/partner/pose"),
])
def test_a_name_is_trimmed_made_absolute_and_left_as_it_is_after(typed, absolute):
    assert normalise_name(typed, "topic") == absolute
    assert normalise_name(absolute, "topic") == absolute


@pytest.mark.parametrize("typed,what,message", [
    ("", "topic", "empty topic name"),
    ("   ", "service", "empty service name"),
    ("bad name!", "node", "'/bad name!' is not a valid ROS node name"),
    ("/a/", "topic", "'/a/' is not a valid ROS topic name"),
    ("//a", "topic", "'//a' is not a valid ROS topic name"),
    ("1abc", "node", "'/1abc' is not a valid ROS node name"),
    ("a-b", "service", "'/a-b' is not a valid ROS service name"),
    ("~/state", "topic", "'/~/state' is not a valid ROS topic name"),
    ("/", "topic", "'/' is not a valid ROS topic name"),
])
def test_an_empty_or_invalid_name_is_refused_in_one_line_naming_what_it_is(typed, what, message):
    with pytest.raises(CCDMPError) as err:
        normalise_name(typed, what)
    assert str(err.value) == message


def test_unique_names_are_distinct_valid_node_names_carrying_the_pid():
    names = [unique_name("probe") for _ in range(200)]
    assert len(set(names)) == len(names)
    assert all(n.startswith(f"probe_{os.getpid()}_") for n in names)
    assert all(validate_node_name(n) for n in names)
    counters = [int(n.rsplit("_", 1)[1]) for n in names]
    assert counters == sorted(counters)


def test_a_message_type_resolves_to_its_generated_class():
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import String

    assert get_message_class("geometry_msgs/msg/PoseStamped") is PoseStamped
    assert get_message_class("std_msgs/msg/String") is String
    msg = get_message_class("std_msgs/msg/String")(data="hello")
    assert msg == String(data="hello")


@pytest.mark.parametrize("msgtype,message", [
    ("geometry_msgs/PoseStamped", "'geometry_msgs/PoseStamped' is not a ROS type name (pkg/msg/Name)"),
    ("geometry_msgs/msg/PoseStamped/", "'geometry_msgs/msg/PoseStamped/' is not a ROS type name (pkg/msg/Name)"),
    ("a//b", "'a//b' is not a ROS type name (pkg/msg/Name)"),
    ("", "'' is not a ROS type name (pkg/msg/Name)"),
    ("no_such_pkg_xyz/msg/Thing", "message type no_such_pkg_xyz/msg/Thing is not installed"),
    ("geometry_msgs/msg/NoSuchMessage", "message type geometry_msgs/msg/NoSuchMessage is not installed"),
])
def test_a_malformed_or_missing_type_is_refused_in_one_line(msgtype, message):
    with pytest.raises(CCDMPError) as err:
        get_message_class(msgtype)
    assert str(err.value) == message


@pytest.mark.parametrize("msgtype", ["os/path/join", "geometry_msgs/msg/_pose_stamped"])
def test_a_name_that_is_no_interface_type_is_refused(msgtype):
    with pytest.raises(CCDMPError):
        get_message_class(msgtype)
