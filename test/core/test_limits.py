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

"""The bounded goal stream (core/limits.GoalLimiter) and the change of frame of the goals (poses.FrameChange)."""
import numpy as np
import pytest

from ccdmp_ros.core import quaternion as quat
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.limits import GoalLimiter, MAX_TICK_PERIODS
from ccdmp_ros.core.poses import angle_between, compose, FrameChange, to_frame

V_MAX, W_MAX, A_MAX = 2.0, 8.0, 50.0


def yaw_pose(p, yaw):
    return np.r_[p, 0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]


def smooth_motion(t):
    """Return a pose moving 0.5 m and turning 60 degrees on a minimum-jerk profile over 2 s."""
    s = np.clip(t / 2.0, 0, 1)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    return np.array([yaw_pose([0.3 + 0.5 * si, 0.1, 1.0], np.radians(20 + 60 * si)) for si in s])


def run(limiter, t, targets):
    dt = t[1] - t[0]
    tw = np.zeros(6)
    tw[:3] = (targets[1, :3] - targets[0, :3]) / dt
    out = []
    for target in targets:
        pose, _twist = limiter.step(target, tw, dt)
        out.append(pose.copy())
    return np.array(out)


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
def test_a_motion_within_the_limits_is_untouched(rate_hz):
    t = np.arange(0, 2.5, 1 / rate_hz)
    targets = smooth_motion(t)
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    goals = run(lim, t, targets)
    # exactly the CCDMP's poses: the limiter is invisible while it is not needed
    assert np.array_equal(goals, targets)
    assert lim.hits.total() == 0


@pytest.mark.parametrize("rate_hz", [100.0, 1000.0])
def test_a_2m_jump_is_approached_within_speed_and_acceleration(rate_hz):
    dt = 1 / rate_hz
    t = np.arange(0, 3.0, dt)
    targets = np.tile(yaw_pose([0.5, 0.0, 1.0], 0.0), (t.size, 1))
    jump = t >= 0.5
    targets[jump, 1] += 2.0  # the partner teleports 2 m sideways
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    goals = run(lim, t, targets)
    steps = np.linalg.norm(np.diff(goals[:, :3], axis=0), axis=1)
    v = np.diff(goals[:, :3], axis=0) / dt
    dv = np.linalg.norm(np.diff(v, axis=0), axis=1)
    assert steps.max() <= V_MAX * dt + 1e-12
    assert dv.max() <= A_MAX * dt + 1e-9
    # it goes straight there: only along y, never past the target (no overshoot), monotone
    assert np.abs(goals[:, [0, 2]] - targets[0, [0, 2]]).max() < 1e-12
    assert goals[:, 1].max() <= 2.0 + 1e-9
    assert np.all(np.diff(goals[:, 1]) >= -1e-12)
    # and arrives: 2 m at 2 m/s after accelerating and braking at 50 m/s^2 takes 1.04 s
    arrival = t[np.argmax(np.abs(goals[:, 1] - 2.0) < 1e-9)]
    assert 0.5 + 1.0 < arrival < 0.5 + 1.04 + 0.1, arrival
    assert np.array_equal(goals[t > arrival + 0.1], targets[t > arrival + 0.1])
    assert lim.hits.linear_speed > 0 and lim.hits.linear_acceleration > 0
    assert lim.hits.angular_speed == 0


def test_a_turn_faster_than_the_limit_is_slowed_about_the_same_axis():
    dt = 0.01
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    start = yaw_pose([0.5, 0.0, 1.0], np.radians(100))
    lim.step(start, np.zeros(6), dt)
    # the target flips 170 degrees about x in one tick (a tracker that lost the hand)
    flip = compose(start, np.r_[0, 0, 0, np.sin(np.radians(85)), 0, 0, np.cos(np.radians(85))])
    angles, axes = [], []
    prev = start[3:]
    for _ in range(60):
        pose, twist = lim.step(flip, np.zeros(6), dt)
        angles.append(float(angle_between(prev, pose[3:])))
        if angles[-1] > 1e-9:
            axes.append(twist[3:] / np.linalg.norm(twist[3:]))
        prev = pose[3:].copy()
    assert max(angles) <= W_MAX * dt + 1e-9
    # 170 degrees at 8 rad/s: 0.37 s, then it is the target
    assert float(angle_between(prev, flip[3:])) < 1e-9
    assert sum(a > 1e-9 for a in angles) == pytest.approx(np.radians(170) / (W_MAX * dt), abs=1)
    # one rotation axis throughout (the world-frame axis of the flip): no wobble on the way
    world_axis = quat.rotate(start[3:], [1.0, 0.0, 0.0])
    assert all(abs(abs(float(np.dot(a, world_axis))) - 1.0) < 1e-9 for a in axes)
    assert lim.hits.angular_speed > 0


def test_the_published_quaternion_keeps_its_sign():
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    q = yaw_pose([0, 0, 0], 0.3)
    lim.step(q, np.zeros(6), 0.01)
    flipped = q.copy()
    flipped[3:] *= -1  # the same rotation, the other sign (as trackers send them)
    pose, _ = lim.step(flipped, np.zeros(6), 0.01)
    assert np.allclose(pose[3:], q[3:]) and lim.hits.total() == 0


def test_the_twist_is_the_limited_goals_velocity():
    dt = 0.01
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    lim.step(yaw_pose([0, 0, 0], 0.0), np.zeros(6), dt)
    target = yaw_pose([1.0, 0.0, 0.0], np.pi / 2)
    prev = lim.pose.copy()
    for _ in range(30):
        pose, twist = lim.step(target, np.zeros(6), dt)
        assert lim.limited
        # the goal moved by twist * dt, in position and in orientation
        assert np.allclose(pose[:3] - prev[:3], twist[:3] * dt, atol=1e-12)
        step = quat.multiply(quat.exp(twist[3:] * dt), prev[3:])
        assert float(angle_between(step, pose[3:])) < 1e-9
        prev = pose.copy()
    # while not limited the twist is the CCDMP's own
    lim2 = GoalLimiter(V_MAX, W_MAX, A_MAX)
    lim2.step(yaw_pose([0, 0, 0], 0.0), np.zeros(6), dt)
    tw = np.array([0.1, 0.0, 0.0, 0.0, 0.0, 0.2])
    _, out = lim2.step(yaw_pose([0.001, 0, 0], 0.002), tw, dt)
    assert np.array_equal(out, tw)


def test_after_a_pause_the_goal_moves_on_from_rest():
    dt = 0.01
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    lim.step(yaw_pose([0, 0, 0], 0.0), np.zeros(6), dt)
    lim.hold()
    # the target went on 30 cm while the stream was paused: no jump when it resumes
    pose, _ = lim.step(yaw_pose([0.3, 0, 0], 0.0), np.array([0.5, 0, 0, 0, 0, 0]), dt)
    assert np.linalg.norm(pose[:3]) <= A_MAX * dt * dt + 1e-12
    lim.clear()  # a new run from the robot's own pose: taken as it is
    pose, _ = lim.step(yaw_pose([0.3, 0, 0], 0.0), np.zeros(6), dt)
    assert pose[0] == 0.3


def test_zero_is_no_limit_and_bad_limits_are_refused():
    t = np.arange(0, 1.0, 0.01)
    targets = np.tile(yaw_pose([0, 0, 0], 0.0), (t.size, 1))
    targets[50:, 0] = 5.0
    goals = run(GoalLimiter(0.0, 0.0, 0.0), t, targets)
    assert np.array_equal(goals, targets)
    for args, words in [((-1.0, 1.0, 1.0), "max_linear_speed"), ((1.0, float("nan"), 1.0), "max_angular_speed"),
                        ((1.0, 1.0, float("inf")), "max_linear_acceleration")]:
        with pytest.raises(CCDMPError, match=words):
            GoalLimiter(*args)


def test_frame_change_is_to_frame():
    frame = yaw_pose([0.4, -0.2, 0.8], np.radians(75))
    fc = FrameChange(frame)
    rng = np.random.default_rng(3)
    for _ in range(20):
        q = quat.normalize(rng.normal(size=4))
        pose = np.r_[rng.normal(size=3), q]
        out = fc.pose(pose, np.zeros(7))
        assert np.allclose(out, to_frame(frame, pose), atol=1e-12)
        assert np.allclose(compose(frame, out), pose, atol=1e-12)
        twist = rng.normal(size=6)
        tw = fc.twist(twist, np.zeros(6))
        assert np.allclose(quat.rotate(frame[3:], tw[:3]), twist[:3])
        assert np.allclose(quat.rotate(frame[3:], tw[3:]), twist[3:])
    ident = FrameChange(None)
    pose = np.r_[1.0, 2.0, 3.0, 0, 0, 0, 1]
    assert np.array_equal(ident.pose(pose, np.zeros(7)), pose)


def test_a_new_start_keeps_the_published_quaternions_sign():
    """After clear() (a run from the robot's own pose) the first goal is on the last goal's sign."""
    lim = GoalLimiter(V_MAX, W_MAX, A_MAX)
    q = yaw_pose([0, 0, 0], 0.3)
    lim.step(q, np.zeros(6), 0.01)
    lim.clear()
    start = yaw_pose([0.01, 0, 0], 0.31)
    start[3:] *= -1  # the robot's pose as its driver sends it, on the other sign
    pose, _ = lim.step(start, np.zeros(6), 0.01)
    assert float(np.dot(pose[3:], q[3:])) > 0.99
    assert float(angle_between(pose[3:], start[3:])) < 1e-12  # the same rotation, taken as it is
    assert np.allclose(pose[:3], start[:3])


# --------------------------------------------------------------------------- the tick of a control loop
REST = np.zeros(6)
PERIOD_S = 0.01


def at(x):
    """Return a pose at ``x`` m along the world's x."""
    return np.array([x, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0])


def test_the_tick_length_is_the_time_since_the_last_goal_at_most_two_periods():
    limiter = GoalLimiter(1.0, 0.0, 0.0)  # 1 m/s, the target 5 m away
    now = 1_000_000_000
    limiter.tick(at(0.0), REST, now, PERIOD_S)
    expected = 0.0
    for gap_ns, moved in ((20_000_000, 0.02),  # a late tick: the target moved over all 20 ms
                          (10_000_000, 0.01),
                          # a 5 s stall: the goal steps no farther than MAX_TICK_PERIODS periods allow, no jolt
                          (5_000_000_000, MAX_TICK_PERIODS * PERIOD_S),
                          (100_000_000, MAX_TICK_PERIODS * PERIOD_S)):  # nor after a 100 ms one
        now += gap_ns
        limiter.tick(at(5.0), REST, now, PERIOD_S)
        expected += moved
        assert limiter.pose[0] == pytest.approx(expected, abs=1e-12), gap_ns
    limiter.hold()  # a pause: the next tick is one period long, whenever it comes
    now += 3_000_000_000
    limiter.tick(at(5.0), REST, now, PERIOD_S)
    assert limiter.pose[0] == pytest.approx(expected + PERIOD_S, abs=1e-12)


def test_after_a_stall_the_goal_catches_up_within_the_limits():
    """A target moving at 0.5 m/s under a 1 m/s limit, a 91 ms stall: no step over 2 periods' worth, then caught up."""
    limiter = GoalLimiter(1.0, 0.0, 0.0)
    v, now, t = 0.5, 0, 0.0
    tw = np.array([v, 0, 0, 0, 0, 0])
    steps = []
    for k in range(60):
        gap = 0.091 if k == 20 else PERIOD_S
        now += int(gap * 1e9)
        t += gap
        before = limiter.pose[0]
        limiter.tick(at(v * t), tw, now, PERIOD_S)
        steps.append(limiter.pose[0] - before)
    assert max(steps[1:]) <= 1.0 * MAX_TICK_PERIODS * PERIOD_S + 1e-12, max(steps)
    assert limiter.pose[0] == pytest.approx(v * t, abs=1e-9)  # caught up: the goal is the target again


def test_a_restart_takes_the_next_pose_as_it_is_and_a_hold_keeps_the_limits():
    limiter = GoalLimiter(0.5, 0.0, 0.0)
    limiter.tick(at(0.0), REST, 0, PERIOD_S)
    limiter.hold()
    limiter.tick(at(2.0), REST, 10_000_000, PERIOD_S)
    assert limiter.pose[0] == pytest.approx(0.005, abs=1e-12)  # from rest at 0.5 m/s over one period
    limiter.clear()
    limiter.tick(at(2.0), REST, 20_000_000, PERIOD_S)
    assert limiter.pose[0] == 2.0  # a run from the robot's own state: nothing to move from
    assert limiter.hits.linear_speed == 1
