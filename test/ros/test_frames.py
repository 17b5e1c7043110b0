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
Static frames (ccdmp_ros.ros.frames): entries read as unit-quaternion poses, looked up, composed into the world.

The lookups here are static only (``use_tf2=False``: no node, no DDS); the expected world poses are
worked out by hand for rotations of 90 degrees.
"""

import importlib.util
import math

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import compose, IDENTITY, to_frame
from ccdmp_ros.ros.frames import FrameLookup, parse_static_frame, tf2_available
from helpers.data import random_poses, yaw_quat

S = math.sqrt(0.5)


def test_an_entry_reads_as_its_frame_and_a_pose_with_a_unit_quaternion():
    frame, pose = parse_static_frame("cam 0.5 0 1.2 0 0 0.7071068 0.7071068")
    assert frame == "cam" and pose.shape == (7,)
    assert pose[:3].tolist() == [0.5, 0.0, 1.2]
    np.testing.assert_allclose(pose[3:], [0.0, 0.0, S, S], rtol=0, atol=1e-15)
    assert abs(np.linalg.norm(pose[3:]) - 1.0) < 1e-15
    frame, pose = parse_static_frame("  base\t1 2 3   0 0 0 2 ")  # any white space; a quaternion is normalised
    assert frame == "base" and pose.tolist() == [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]


@pytest.mark.parametrize("entry,message", [
    ("cam 1 2 3", "static frame 'cam 1 2 3': expected 'FRAME x y z qx qy qz qw'"),
    ("cam 1 2 3 0 0 0 1 9", "static frame 'cam 1 2 3 0 0 0 1 9': expected 'FRAME x y z qx qy qz qw'"),
    ("", "static frame '': expected 'FRAME x y z qx qy qz qw'"),
    (None, "static frame None: expected 'FRAME x y z qx qy qz qw'"),
    ("cam a 2 3 0 0 0 1", "static frame 'cam a 2 3 0 0 0 1': the 7 numbers are not all numbers"),
    ("cam 0 0 0 0 0 0 0", "static frame 'cam' has a zero quaternion"),
    ("cam 0 0 0 5e-324 0 0 0", "static frame 'cam' has a zero quaternion"),
    ("cam nan 0 0 0 0 0 1", "static frame 'cam' contains NaN"),
    ("cam inf 0 0 0 0 0 1", "static frame 'cam' "),
    ("cam 1e300 0 0 0 0 0 1", "static frame 'cam' has a position beyond"),
    ("cam 0 0 0 1e200 0 0 1", "static frame 'cam' has a quaternion whose norm overflows"),
])
def test_a_bad_entry_is_refused_in_one_line_naming_it(entry, message):
    with pytest.raises(CCDMPError) as err:
        parse_static_frame(entry)
    assert str(err.value).startswith(message) and "\n" not in str(err.value)


def test_the_lookup_knows_the_world_and_its_static_frames_and_nothing_else():
    frames = FrameLookup(None, "world", {"cam": [1, 2, 3, 0, 0, 0, 1], "world": [5, 5, 5, 0, 0, 0, 1]},
                         use_tf2=False)
    assert not frames.uses_tf2
    assert frames.pose_of("cam").tolist() == [1.0, 2.0, 3.0, 0.0, 0.0, 0.0, 1.0]
    assert frames.pose_of("world").tolist() == IDENTITY.tolist()  # the world in itself, whatever is listed
    assert frames.pose_of("tool") is None and frames.pose_of("World") is None
    frames.pose_of("world")[:3] = 9.0  # a caller's change to the identity it got stays its own
    assert frames.pose_of("world").tolist() == IDENTITY.tolist() and IDENTITY.tolist() == [0, 0, 0, 0, 0, 0, 1]
    frames.world_frame = "map"  # the leader tracker renames its world frame at run time
    assert frames.pose_of("map").tolist() == IDENTITY.tolist()


def test_a_pose_in_a_static_frame_composes_into_the_world_pose_it_is():
    # the robot's base 1 m along x, 2 m along y, turned 90 degrees about z; a camera on it 0.5 m up, looking down
    frames = FrameLookup(None, "world", dict([parse_static_frame("base 1 2 0 0 0 0.7071068 0.7071068")]),
                         use_tf2=False)
    base = frames.pose_of("base")
    goal_in_base = np.array([0.3, 0.0, 0.1, 0.0, 0.0, 0.0, 1.0])  # 0.3 m ahead of the base
    goal = compose(base, goal_in_base)
    np.testing.assert_allclose(goal, [1.0, 2.3, 0.1, 0.0, 0.0, S, S], atol=1e-7)  # ahead is +y in the world
    cam_in_base = np.array([0.0, 0.0, 0.5, 1.0, 0.0, 0.0, 0.0])  # turned 180 degrees about x: z points down
    seen_in_cam = np.array([0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 1.0])  # 0.4 m in front of the lens
    np.testing.assert_allclose(compose(compose(base, cam_in_base), seen_in_cam)[:3], [1.0, 2.0, 0.1], atol=1e-12)
    # and back: a world pose in the base frame composes to the same world pose
    poses = random_poses(50, seed=3)
    back = compose(base, to_frame(base, poses))
    np.testing.assert_allclose(back[:, :3], poses[:, :3], atol=1e-12)
    assert np.all(np.abs(np.sum(back[:, 3:] * poses[:, 3:], axis=1)) > 1 - 1e-12)  # the same rotations


def test_static_frames_of_a_yaw_give_the_yaw_to_what_is_in_them():
    for angle in (math.pi / 2, math.pi, -math.pi / 3):
        q = yaw_quat(angle)
        _, frame = parse_static_frame("f 0 0 0 " + " ".join(repr(float(v)) for v in q))
        x_axis = compose(FrameLookup(None, "world", {"f": frame}, use_tf2=False).pose_of("f"),
                         [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0])[:3]
        np.testing.assert_allclose(x_axis, [math.cos(angle), math.sin(angle), 0.0], atol=1e-12)


def test_tf2_is_used_only_where_tf2_ros_imports():
    assert tf2_available() == (importlib.util.find_spec("tf2_ros") is not None)
    assert not FrameLookup(None, "world", use_tf2=False).uses_tf2
    if not tf2_available():  # without tf2 no listener is made: no node is needed
        assert not FrameLookup(None, "world", use_tf2=True).uses_tf2
