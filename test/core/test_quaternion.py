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
The quaternion maths of ccdmp_ros.core.quaternion and ccdmp_ros.core.poses against scipy's ``Rotation``.

scipy is the oracle, on hypothesis-generated rotations. Both use ROS order (x, y, z, w):
``Rotation.from_quat`` and ``as_quat`` are scalar-last by default.
"""
import math

from hypothesis import assume, given, settings, strategies as st
import numpy as np
import pytest
from scipy.spatial.transform import Rotation, Slerp

from ccdmp_ros.core import poses, quaternion as quat
from ccdmp_ros.core.errors import CCDMPError

HYP = settings(max_examples=80, deadline=None)
TOL = 1e-9

coordinate = st.floats(-1.0, 1.0, allow_nan=False)
vector = st.lists(st.floats(-10.0, 10.0, allow_nan=False), min_size=3, max_size=3).map(np.array)


@st.composite
def unit_quaternions(draw):
    q = np.array([draw(coordinate) for _ in range(4)])
    assume(np.linalg.norm(q) > 0.1)
    return q / np.linalg.norm(q)


@st.composite
def rotation_vectors(draw, max_angle=math.pi - 1e-3):
    """Rotation vectors of angle below ``max_angle`` (at pi the log map's sign is arbitrary)."""
    axis = draw(vector)
    assume(np.linalg.norm(axis) > 1e-3)
    angle = draw(st.floats(0.0, max_angle))
    return axis / np.linalg.norm(axis) * angle


@st.composite
def pose_arrays(draw):
    return np.concatenate([draw(vector), draw(unit_quaternions())])


def same_rotation(qa, qb, tol=TOL):
    """Angle between the rotations of two quaternions (either sign) below ``tol``."""
    return (Rotation.from_quat(qa).inv() * Rotation.from_quat(qb)).magnitude() < tol


@HYP
@given(unit_quaternions(), unit_quaternions())
def test_multiply_is_composition_b_first(a, b):
    expected = (Rotation.from_quat(a) * Rotation.from_quat(b)).as_quat()
    got = quat.multiply(a, b)
    assert np.isclose(np.linalg.norm(got), 1.0, atol=1e-12)
    assert same_rotation(got, expected)


@HYP
@given(unit_quaternions(), vector)
def test_rotate_and_to_matrix(q, v):
    r = Rotation.from_quat(q)
    np.testing.assert_allclose(quat.rotate(q, v), r.apply(v), atol=1e-12 * (1 + np.linalg.norm(v)))
    np.testing.assert_allclose(quat.to_matrix(q), r.as_matrix(), atol=1e-12)
    np.testing.assert_allclose(quat.rotate(quat.conjugate(q), quat.rotate(q, v)), v, atol=1e-9)


@HYP
@given(rotation_vectors())
def test_exp_and_log_are_scipys_rotation_vector_maps(r):
    q = quat.exp(r)
    assert same_rotation(q, Rotation.from_rotvec(r).as_quat())
    np.testing.assert_allclose(quat.log(q), r, atol=1e-9)
    np.testing.assert_allclose(quat.log(-q), r, atol=1e-9)  # the double cover: the shortest rotation
    np.testing.assert_allclose(quat.log(q), Rotation.from_quat(q).as_rotvec(), atol=1e-9)


def test_exp_and_log_near_zero():
    for r in (np.zeros(3), np.array([1e-14, 0.0, 0.0]), np.array([0.0, -3e-9, 2e-9])):
        assert same_rotation(quat.exp(r), Rotation.from_rotvec(r).as_quat(), 1e-15)
        np.testing.assert_allclose(quat.log(quat.exp(r)), r, atol=1e-18)


@HYP
@given(st.lists(unit_quaternions(), min_size=2, max_size=6), st.lists(st.floats(0.0, 1.0), min_size=1, max_size=9))
def test_slerp_follows_scipys_slerp(keys, fractions):
    q = np.array(keys)
    # keys less than a half turn apart: the shortest path between them is defined
    rel = (Rotation.from_quat(q[:-1]).inv() * Rotation.from_quat(q[1:])).magnitude()
    assume(np.all(rel < math.pi - 1e-3))
    t = np.arange(len(q), dtype=float) * 0.5
    t_new = np.array(fractions) * t[-1]
    got = quat.slerp(t_new, t, q)
    expected = Slerp(t, Rotation.from_quat(q))(t_new).as_quat()
    for g, e in zip(got, expected):
        assert same_rotation(g, e, 1e-8)


@HYP
@given(rotation_vectors(max_angle=3.0), unit_quaternions(), st.floats(0.05, 2.0))
def test_angular_velocity_of_a_constant_rotation_rate(omega_dir, q0, speed):
    """q(t) = exp(omega t) q0 turns at the world-frame rate omega: the differences are exact."""
    omega = omega_dir / max(np.linalg.norm(omega_dir), 1e-12) * speed
    t = np.linspace(0.0, 1.0, 41)
    q = (Rotation.from_rotvec(np.outer(t, omega)) * Rotation.from_quat(q0)).as_quat()
    q[::3] *= -1.0  # sign flips on the way: the same rotations
    np.testing.assert_allclose(quat.angular_velocity(t, q), np.tile(omega, (t.size, 1)), atol=1e-9)


@HYP
@given(vector, vector)
def test_rotation_between_turns_a_onto_b_minimally(a, b):
    assume(np.linalg.norm(a) > 1e-3 and np.linalg.norm(b) > 1e-3)
    ua, ub = a / np.linalg.norm(a), b / np.linalg.norm(b)
    axis = np.cross(ua, ub)
    assume(np.linalg.norm(axis) > 1e-6)  # not (anti)parallel: the minimal rotation is unique
    R = quat.rotation_between(a, b)
    angle = math.atan2(np.linalg.norm(axis), ua @ ub)
    expected = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle).as_matrix()
    np.testing.assert_allclose(R, expected, atol=1e-9)
    np.testing.assert_allclose(R @ ua, ub, atol=1e-9)


def test_rotation_between_antiparallel_is_a_half_turn_not_a_reflection():
    a = np.array([1.0, 2.0, -0.5])
    R = quat.rotation_between(a, -2.0 * a)
    np.testing.assert_allclose(R @ a, -a, atol=1e-12)
    assert np.isclose(np.linalg.det(R), 1.0)
    assert np.isclose(Rotation.from_matrix(R).magnitude(), math.pi)


@HYP
@given(pose_arrays(), pose_arrays())
def test_compose_against_scipy_and_to_frame_inverts_it(frame, local):
    rf, rl = Rotation.from_quat(frame[3:]), Rotation.from_quat(local[3:])
    g = poses.compose(frame, local)
    np.testing.assert_allclose(g[:3], frame[:3] + rf.apply(local[:3]), atol=1e-9)
    assert same_rotation(g[3:], (rf * rl).as_quat())
    back = poses.to_frame(frame, g)
    np.testing.assert_allclose(back[:3], local[:3], atol=1e-9)
    assert same_rotation(back[3:], local[3:])
    np.testing.assert_allclose(poses.points_to_frame(frame, poses.transform_points(frame, local[:3])), local[:3],
                               atol=1e-9)


@HYP
@given(st.lists(pose_arrays(), min_size=3, max_size=3), st.lists(pose_arrays(), min_size=3, max_size=3))
def test_compose_and_to_frame_broadcast_over_trajectories(frames, locals_):
    f, loc = np.array(frames), np.array(locals_)
    g = poses.compose(f, loc)
    for k in range(3):
        np.testing.assert_allclose(g[k], poses.compose(f[k], loc[k]), atol=1e-12)
    one = poses.to_frame(f[0], g)  # one frame, many poses
    for k in range(3):
        np.testing.assert_allclose(one[k], poses.to_frame(f[0], g[k]), atol=1e-12)


@HYP
@given(unit_quaternions(), unit_quaternions())
def test_angle_between(qa, qb):
    expected = (Rotation.from_quat(qa).inv() * Rotation.from_quat(qb)).magnitude()
    assert math.isclose(float(poses.angle_between(qa, qb)), expected, abs_tol=1e-7)


@HYP
@given(unit_quaternions(), vector)
def test_rotate_scalar_is_rotate(q, v):
    np.testing.assert_allclose(poses.rotate_scalar(*q, *v), quat.rotate(q, v), atol=1e-12)


# ---- one rule for usable quaternions ------------------------------------------------------------

tiny = st.floats(-3e-6, 3e-6, allow_nan=False)
anything = st.one_of(tiny, st.floats(allow_nan=True, allow_infinity=True), st.sampled_from([0.0, 1e154, -1e155]))


@settings(max_examples=300, deadline=None)
@given(st.lists(anything, min_size=4, max_size=4))
def test_the_scalar_and_the_vectorised_rule_agree(q):
    """quaternion_problem, unit_scalar and normalize accept and refuse the same quaternions."""
    problem = quat.quaternion_problem(*q)
    assert (quat.unit_scalar(*q) is None) == (problem is not None)
    if problem is None:
        np.testing.assert_allclose(quat.normalize(q), quat.unit_scalar(*q), rtol=1e-15)
    else:
        with pytest.raises(CCDMPError) as e:
            quat.normalize(q, "q")
        assert str(e.value) == f"q {problem}"


@settings(max_examples=300, deadline=None)
@given(st.lists(st.one_of(st.floats(-1e300, 1e300), anything), min_size=3, max_size=3),
       st.lists(anything, min_size=4, max_size=4))
def test_the_scalar_pose_path_follows_the_rule(position, q):
    """normalized_scalar (the online step's path) refuses what pose_problem refuses, with its words."""
    values = position + q
    problem = poses.pose_problem(values)
    if problem is None:
        got = poses.normalized_scalar(values)
        assert got[:3] == tuple(position) and got[3:] == quat.unit_scalar(*q)
    else:
        with pytest.raises(CCDMPError) as e:
            poses.normalized_scalar(np.array(values), "leader pose")
        assert str(e.value) == f"leader pose {problem}"


@settings(max_examples=200, deadline=None)
@given(st.lists(st.lists(anything, min_size=7, max_size=7), min_size=1, max_size=4))
def test_first_pose_problem_names_the_first_pose_pose_problem_refuses(rows):
    expected = next(((i, poses.pose_problem(r)) for i, r in enumerate(rows) if poses.pose_problem(r)), None)
    assert poses.first_pose_problem(np.array(rows)) == expected
