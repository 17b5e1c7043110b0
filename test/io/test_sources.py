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

"""Sources: how a spec resolves to a pose CSV or a ``BAG:TOPIC``, the topic rule of ROS 2, one-line reasons."""
import os

from hypothesis import given, settings, strategies as st
import numpy as np
import pytest
from rclpy.exceptions import InvalidTopicNameException
from rclpy.validate_full_topic_name import validate_full_topic_name

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.io.bags import write_pose_bag
from ccdmp_ros.io.pose_csv import write_pose_csv
from ccdmp_ros.io.sources import parse_source, read_source, valid_topic_name
from helpers.data import handover_demo


def reason(spec):
    """Return the one-line refusal of ``spec`` by :func:`parse_source`."""
    with pytest.raises(CCDMPError) as exc:
        parse_source(spec)
    msg = str(exc.value)
    assert "\n" not in msg, msg
    return msg


def test_an_existing_file_is_a_csv_whatever_its_name_even_with_a_colon(tmp_path):
    t, _lead, fol = handover_demo(duration=0.5)
    folder = tmp_path / "run:"
    folder.mkdir()
    odd = folder / "pose"  # the spec reads "<tmp>/run:/pose", a BAG:TOPIC shape
    write_pose_csv(odd, t, fol)
    assert parse_source(str(odd)) == ("csv", str(odd))
    ts, ps = read_source(str(odd))
    np.testing.assert_array_equal(ts, t)
    np.testing.assert_allclose(ps, fol, rtol=0, atol=1e-15)
    # the same shape naming no file is a bag and a topic, split at the last colon
    assert parse_source(str(folder / "other")) == ("bag", str(tmp_path / "run"), "/other")
    assert parse_source("DEMO.CSV") == ("csv", "DEMO.CSV")  # a missing file: the suffix, in any case, decides


def test_a_bag_without_a_topic_is_refused_with_the_spec_to_give(tmp_path):
    t, lead, _fol = handover_demo(duration=0.5)
    bag = write_pose_bag(tmp_path / "bag", {"/partner/pose": (t, lead, "world")}, storage="mcap")
    mcap = next(str(p) for p in (tmp_path / "bag").iterdir() if p.suffix == ".mcap")
    for spec in (str(bag), mcap):  # the folder and its existing file
        msg = reason(spec)
        assert msg == f"source {spec!r} is a bag: name the topic as {spec}:/TOPIC", msg
        fixed = f"{spec}:/partner/pose"
        assert parse_source(fixed) == ("bag", spec, "/partner/pose")
        ts, ps = read_source(fixed)
        np.testing.assert_allclose(ts, t, rtol=0, atol=1e-9)  # a bag keeps nanoseconds
        np.testing.assert_allclose(ps, lead, rtol=0, atol=1e-15)


@pytest.mark.parametrize("spec, words", [
    (None, "empty source: expected a pose CSV file or BAG:/TOPIC"),
    ("   ", "empty source"),
    ("bag:/", "source 'bag:/': '/' is not a valid ROS topic name"),
    ("bag:/a b", "'/a b' is not a valid ROS topic name"),
    ("bag:/robot/pose/", "'/robot/pose/' is not a valid ROS topic name"),
    ("bag:", "source 'bag:' is neither a pose CSV file (.csv) nor BAG:/TOPIC"),
    (":/robot/pose", "neither a pose CSV file (.csv) nor BAG:/TOPIC"),
    ("demo.txt", "source 'demo.txt' is neither"),
])
def test_specs_that_are_neither_are_refused_with_the_reason(spec, words):
    assert words in reason(spec)


@settings(max_examples=300, deadline=None)
@given(st.text(alphabet="/_aZ09-. ~{}", max_size=30) | st.from_regex(r"\A(/[a-z_][a-z0-9_]{0,5}){1,4}\Z"))
def test_the_topic_rule_is_ros2s(name):
    try:
        validate_full_topic_name(name)
        ros_accepts = True
    except InvalidTopicNameException:
        ros_accepts = False
    assert valid_topic_name(name) == ros_accepts, name


def test_read_source_names_what_it_cannot_read(tmp_path):
    missing_csv = str(tmp_path / "missing.csv")
    for source, words in [(missing_csv, f"{missing_csv}: cannot read (No such file or directory)"),
                          (f"{tmp_path / 'nobag'}:/a", f"bag '{tmp_path / 'nobag'}' does not exist"),
                          (f"{tmp_path}:/a", "is not a rosbag2 bag")]:
        with pytest.raises(CCDMPError) as exc:
            read_source(source)
        assert words in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    assert not os.path.exists(missing_csv)
