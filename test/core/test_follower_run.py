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
The run with the robot in the loop, in process (no DDS): a simulated arm that lags behind its goals and can be held.

The arm moves its hand towards the last goal with a first-order lag (``LAG_S``); held, it stays where it
is. The partner is the demonstrated one, standing at its handover pose (a hand held out) unless a test moves it.
"""

import copy
import math

import numpy as np
import pytest

from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.follower_run import FollowerRun, hold_factor, RunSettings, RunState
from ccdmp_ros.core.learning import learn_ccdmp
from ccdmp_ros.core.limits import GoalLimiter
from ccdmp_ros.core.poses import angle_between, to_frame
from helpers.data import compose, handover_demo, HANDOVER_OFFSET

RATE_HZ = 100.0
PERIOD_NS = int(1e9 / RATE_HZ)
LAG_S = 0.08  # the simulated arm's time constant
V_MAX = 2.0  # m/s, the node's default
D = 0.04  # phase_stop_distance_m
T0_NS = 1_000 * 10**9  # the runs start at 1000 s of ROS time
#: The README's bound on a goal step: max_linear_speed times this many nominal periods, even after a stall.
STATED_PERIODS = 2.0


@pytest.fixture(scope="module")
def demo():
    t, leader, follower = handover_demo()
    model = learn_ccdmp("discrete-discrete", (t, follower), (t, leader), n_basis=30)[0]
    return model, leader, follower


class Arm:
    """A robot hand that follows its goals with a first-order lag, unless held."""

    def __init__(self, pose):
        self.pose = np.array(pose, dtype=float)
        self.held = False

    def follow(self, goal, dt):
        if not self.held:
            self.pose[:3] += (goal[:3] - self.pose[:3]) * min(1.0, dt / LAG_S)
            self.pose[3:] = goal[3:]


class Trace:
    """What a run gave out, tick by tick: time (s from the start), goal, arm pose, state text, follower phase."""

    def __init__(self):
        self.rows = []

    def add(self, t, goal, arm, text, phase):
        self.rows.append((t, goal.copy(), arm.copy(), text, float(phase)))

    def array(self, i):
        return np.array([r[i] for r in self.rows])

    def texts(self):
        return [r[3] for r in self.rows]


def make_run(model, **settings):
    values = {"rate_hz": RATE_HZ, "follower_state_topic": "/robot/pose", "goal_topic": "/ccdmp/follower_goal"}
    values.update(settings)
    states = []
    run = FollowerRun(RunSettings(**values), GoalLimiter(V_MAX, 8.0, 250.0), on_state=states.append)
    run.install(copy.deepcopy(model), True, "handover.yaml", T0_NS, autostart=False)
    run.states = states
    return run


def drive(run, seconds, arm, partner, trace, t_start_ns=T0_NS, robot_heard=lambda t: True,
          partner_heard=lambda t: True, held=lambda t: False, stall=None):
    """
    Tick ``run`` for ``seconds`` from ``t_start_ns``, feeding it the partner (a pose) and the arm as they are heard.

    ``stall``: ``(t, s)``, no tick for ``s`` seconds from ``t`` (a process held). Returns the next tick's time.
    """
    now = t_start_ns
    end = t_start_ns + int(seconds * 1e9)
    goal = trace.rows[-1][1] if trace.rows else None  # the last goal given out: what the arm follows
    while now < end:
        t = (now - T0_NS) * 1e-9
        if partner_heard(t):
            run.take_leader(partner(t), now, now)
        if robot_heard(t):
            run.take_robot(arm.pose, now)
        arm.held = held(t)
        if run.tick(now):
            trace.add(t, run.goal, arm.pose, run.text, run.model.phase[1])
            goal = run.goal.copy()
        if goal is not None:
            arm.follow(goal, PERIOD_NS * 1e-9)
        now += PERIOD_NS
        if stall is not None and abs(t - stall[0]) < 0.5 / RATE_HZ:
            now += int(stall[1] * 1e9)
    return now


def standing(leader):
    """Return the partner standing at the demonstrated handover pose."""
    return lambda t: leader[-1]


def test_hold_factor_stops_the_clock_at_twice_the_distance():
    assert hold_factor(0.0, D) == 1.0
    assert hold_factor(D, D) == pytest.approx(0.5625)
    assert hold_factor(2 * D, D) == 0.0 and hold_factor(10 * D, D) == 0.0
    ks = [hold_factor(e, D) for e in np.linspace(0, 3 * D, 100)]
    assert all(a >= b for a, b in zip(ks, ks[1:]))  # the more behind, the slower


def test_a_held_arm_holds_the_goal_and_goes_on_without_a_jump_when_released(demo):
    model, leader, follower = demo
    run = make_run(model, phase_stop_distance_m=D)
    arm = Arm(follower[0])
    trace = Trace()
    assert run.start(T0_NS)[0]
    hold = (0.5, 2.0)  # held from 0.5 s for 2 s, mid-approach
    drive(run, 6.0, arm, standing(leader), trace, held=lambda t: hold[0] <= t < hold[0] + hold[1])
    t, goal, pos, phase = trace.array(0), trace.array(1), trace.array(2), trace.array(4)
    gap = np.linalg.norm(goal[:, :3] - pos[:, :3], axis=1)
    during = (t > hold[0] + 0.3) & (t < hold[0] + hold[1])
    # held: the goal waits within 2 d of the arm (one tick's step more) and the follower's clock all but
    # stands (it creeps as the goal nears 2 d, where it stops): the phase ran 0.7 in the first 0.5 s
    assert gap[during].max() < 2 * D + V_MAX / RATE_HZ, gap[during].max()
    assert phase[0] - phase[np.flatnonzero(t >= hold[0])[0]] > 0.5
    assert np.ptp(phase[during]) < 0.01
    last_second = during & (t > hold[0] + hold[1] - 1.0)
    assert np.ptp(goal[last_second, :3], axis=0).max() < 0.005  # the goal waits for the arm
    texts = [x for x, d in zip(trace.texts(), during) if d]
    assert all(x.startswith("holding (robot ") and x.endswith(" mm behind)") for x in texts), set(texts)
    mm = int(texts[-1].split()[2])
    assert abs(mm - 1e3 * gap[during][-1]) < 15  # the text says how far behind
    # released: no step over the limiter's bound, and the arm closes on the handover pose without turning back
    step = np.linalg.norm(np.diff(goal[:, :3], axis=0), axis=1)
    assert step.max() <= V_MAX * STATED_PERIODS / RATE_HZ + 1e-9
    target = to_frame(leader[-1], follower[-1])  # where the demonstration met the partner
    after = t >= hold[0] + hold[1]
    local = np.array([to_frame(leader[-1], p)[:3] for p in pos[after]])
    dist = np.linalg.norm(local - target[:3], axis=1)
    assert np.all(np.diff(dist) < 1e-3), np.diff(dist).max()
    assert trace.texts()[-1] == "reached" and dist[-1] < 0.01
    assert np.allclose(target[:3], HANDOVER_OFFSET[:3], atol=1e-3)
    # the approach after the release comes from the demonstrated side: the last 10 cm head where the
    # demonstration's last 10 cm did (in the partner's frame)
    demo_local = np.array([to_frame(leader[-1], p)[:3] for p in follower])
    head = np.flatnonzero(np.linalg.norm(demo_local - target[:3], axis=1) < 0.1)[0]
    mine = np.flatnonzero(dist < 0.1)[0]
    a = demo_local[-1] - demo_local[head]
    b = local[-1] - local[mine]
    assert np.degrees(np.arccos(a @ b / np.linalg.norm(a) / np.linalg.norm(b))) < 30


def test_without_phase_stopping_the_goal_runs_away_from_a_held_arm(demo):
    """Without it (the old behaviour) the goal runs on to the handover pose, the held arm far behind."""
    model, leader, follower = demo
    run = make_run(model)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    drive(run, 2.5, arm, standing(leader), trace, held=lambda t: t >= 0.5)
    gap = np.linalg.norm(trace.array(1)[-1, :3] - trace.array(2)[-1, :3])
    assert gap > 0.3 and "holding" not in " ".join(trace.texts())


def test_an_arm_beyond_max_tracking_error_aborts_the_run(demo):
    model, leader, follower = demo
    run = make_run(model, max_tracking_error_m=0.15)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    drive(run, 3.0, arm, standing(leader), trace, held=lambda t: t >= 0.4)
    assert run.state is RunState.ABORTED
    assert run.text.startswith("aborted: the robot is ") and "max_tracking_error_m 0.15" in run.text
    last = trace.array(0)[-1]
    assert last < 1.5  # no goal after the abort
    gap = np.linalg.norm(trace.array(1)[-1, :3] - trace.array(2)[-1, :3])
    assert gap <= 0.15 + V_MAX / RATE_HZ  # the last goal given out was within the limit (one tick more)
    assert run.stats.aborts == 1 and run.start(T0_NS + 4 * 10**9)[0]  # a start begins a new run


def test_reached_is_said_once_within_the_tolerances_of_the_local_goal(demo):
    model, leader, follower = demo
    run = make_run(model, goal_tolerance_m=0.005, goal_tolerance_deg=2.0)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    drive(run, 4.0, arm, standing(leader), trace)
    texts = trace.texts()
    assert "reached" in texts
    i = texts.index("reached")
    assert set(texts[i:]) == {"reached"}  # once reached, the node follows the leader there
    # said at the first tick the arm was within both tolerances of the demonstrated handover pose in the
    # partner's frame, not before and not later
    target = to_frame(leader[-1], follower[-1])
    local = np.array([to_frame(leader[-1], p) for p in trace.array(2)])
    err = np.linalg.norm(local[:, :3] - target[:3], axis=1)
    turn = np.degrees(angle_between(local[:, 3:], target[3:]))
    within = (err <= 0.005) & (turn <= 2.0)
    assert np.flatnonzero(within)[0] == i, (err[i - 2:i + 2], turn[i - 2:i + 2])
    assert run.stats.goals == len(texts)


def test_a_stale_robot_pose_never_starts_or_continues_a_run(demo):
    model, leader, follower = demo
    run = make_run(model, follower_state_timeout_s=0.3)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    # a goal subscriber (a monitor) and a fresh partner, but no robot pose: nothing starts
    now = drive(run, 0.5, arm, standing(leader), trace, robot_heard=lambda t: False)
    assert not trace.rows and run.text == "waiting for the robot's pose on /robot/pose"
    # one pose, then silence: stale after 0.3 s, and a run does not start from it
    run.take_robot(arm.pose, now)
    now = drive(run, 1.0, arm, standing(leader), trace, t_start_ns=now + 5 * 10**8, robot_heard=lambda t: False)
    assert not trace.rows and run.text.startswith("waiting for a fresh robot pose on /robot/pose (the last is 1.")
    # heard again: the run starts from where the arm is, and pauses when the arm goes silent mid-run
    now = drive(run, 0.5, arm, standing(leader), trace, t_start_ns=now)
    assert trace.rows and np.allclose(trace.array(1)[0], follower[0], atol=1e-9)
    n = len(trace.rows)
    t_quiet = (now - T0_NS) * 1e-9
    now = drive(run, 1.0, arm, standing(leader), trace, t_start_ns=now, robot_heard=lambda t: False)
    assert run.state is RunState.PAUSED and run.reason.startswith("robot pose on /robot/pose stale")
    assert max(trace.array(0)[n:]) < t_quiet + 0.3 + 1.5 / RATE_HZ  # no goal beyond the timeout
    m = len(trace.rows)
    drive(run, 0.5, arm, standing(leader), trace, t_start_ns=now)
    assert len(trace.rows) > m and run.state in (RunState.RUNNING, RunState.REACHED)
    assert run.stats.robot_pauses == 1 and run.stats.runs == 1


def test_a_partner_back_after_max_pause_gets_the_demonstrated_approach(demo):
    """Back within max_pause_s the run resumes where it was; later it starts over from the arm's pose."""
    model, leader, follower = demo
    for pause_s, resumed in ((0.6, True), (2.5, False)):
        run = make_run(model, max_pause_s=1.5)
        arm = Arm(follower[0])
        trace = Trace()
        run.start(T0_NS)
        away = (0.8, 0.8 + pause_s)
        drive(run, 5.0, arm, standing(leader), trace, partner_heard=lambda t: not away[0] <= t < away[1])
        t, goal, phase = trace.array(0), trace.array(1), trace.array(4)
        back = np.flatnonzero(t > away[1])[0]
        assert run.stats.stale_pauses == 1
        if resumed:
            assert run.stats.runs == 1 and run.stats.restarts == 0
            assert phase[back] < phase[back - 1] + 0.05  # the follower's clock went on from where it stopped
        else:
            assert run.stats.runs == 2 and run.stats.restarts == 1
            # a new run: the follower's phase starts again from 1, the goal from the arm's pose
            assert phase[back] > 0.95 > phase[back - 1]
            assert np.allclose(goal[back], trace.array(2)[back], atol=1e-9)
        assert trace.texts()[-1] == "reached"


def test_a_stall_of_the_process_gives_no_goal_step_above_the_bound(demo):
    model, leader, follower = demo
    run = make_run(model)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    drive(run, 3.0, arm, standing(leader), trace, stall=(0.5, 0.1))
    t, goal = trace.array(0), trace.array(1)
    step = np.linalg.norm(np.diff(goal[:, :3], axis=0), axis=1)
    k = np.flatnonzero(np.diff(t) > 0.05)
    assert k.size == 1  # the stall
    bound = V_MAX * STATED_PERIODS / RATE_HZ
    assert step.max() <= bound + 1e-9, (step.max(), bound)
    # the stall's step is the limiter's (the CCDMP ran 100 ms ahead), and the goal caught up afterwards
    assert step[k[0]] > 1.5 * np.median(step[max(0, k[0] - 5):k[0]])
    assert trace.texts()[-1] == "reached"


def test_phase_stopping_off_again_lets_the_clock_run(demo):
    model, leader, follower = demo
    run = make_run(model, phase_stop_distance_m=D)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    now = drive(run, 1.0, arm, standing(leader), trace, held=lambda t: t >= 0.3)
    assert run.state is RunState.HOLDING
    stopped = run.model.phase[1]
    run.configure(phase_stop_distance_m=0.0)
    drive(run, 0.5, arm, standing(leader), trace, t_start_ns=now, held=lambda t: True)
    assert run.model.phase[1] < stopped - 0.01 and not math.isnan(run.model.phase[1])


# --------------------------------------------------------------------------- run-time goals
def test_a_local_goal_offset_shifts_the_handover_pose_in_the_leaders_frame(demo):
    model, leader, follower = demo
    offset = np.array([0.0, 0.05, 0.03])  # a bigger object: 5 cm aside, 3 cm up in the partner's hand frame
    run = make_run(model)
    run.set_local_goal_offset(offset)
    arm = Arm(follower[0])
    trace = Trace()
    run.start(T0_NS)
    now = drive(run, 3.0, arm, standing(leader), trace)
    local = to_frame(leader[-1], trace.array(1)[-1])
    assert np.linalg.norm(local[:3] - (HANDOVER_OFFSET[:3] + offset)) < 0.002
    assert trace.texts()[-1] == "reached"
    # changed at the goal: the goal moves to the new pose over GOAL_RAMP_S, in small steps, not at once
    n = len(trace.rows)
    t_change = (now - T0_NS) * 1e-9
    run.set_local_goal_offset(np.zeros(3), t_change)
    drive(run, 1.5, arm, standing(leader), trace, t_start_ns=now)
    t, goal = trace.array(0)[n:], trace.array(1)[n:]
    target = compose(leader[-1], HANDOVER_OFFSET)
    step = np.linalg.norm(np.diff(trace.array(1)[n - 1:, :3], axis=0), axis=1)
    assert step.max() < 0.004, step.max()  # 58 mm over at least 0.4 s
    there = t[np.flatnonzero(np.linalg.norm(goal[:, :3] - target[:3], axis=1) < 0.002)[0]]
    assert there - t_change > 0.4
    assert np.linalg.norm(goal[-1, :3] - target[:3]) < 0.002


def test_a_leader_goal_moves_the_models_own_leader_and_the_follower_with_it(demo):
    model, leader, follower = demo
    moved = leader[-1].copy()
    moved[:3] += [0.1, -0.05, 0.0]
    for goal, end in ((None, leader[-1]), (moved[:3], moved)):
        states = []
        run = FollowerRun(RunSettings(rate_hz=RATE_HZ), GoalLimiter(V_MAX, 8.0, 250.0), on_state=states.append)
        run.set_leader_goal(goal)
        run.install(copy.deepcopy(model), False, "handover.yaml", T0_NS, autostart=True)  # the model's own leader
        trace = Trace()
        drive(run, 3.5, Arm(follower[0]), standing(leader), trace, partner_heard=lambda t: False,
              robot_heard=lambda t: False)
        handover = compose(end, HANDOVER_OFFSET)
        assert np.linalg.norm(trace.array(1)[-1, :3] - handover[:3]) < 0.005, goal
    # a leader from the topic has no goal to move
    run = make_run(model)
    with pytest.raises(CCDMPError, match="leader_goal moves the model's own leader primitive"):
        run.set_leader_goal([0.5, 0.0, 1.0])


# --------------------------------------------------------------------------- what the run says
def test_late_ticks_count_only_while_a_run_is_active(demo):
    model, leader, follower = demo
    run = make_run(model)
    for k in range(5):  # idle: ticks 50 ms apart are no late ticks (there is no deadline to miss)
        run.tick(T0_NS + k * 50_000_000)
    assert run.stats.late_ticks == 0 and run.state is RunState.IDLE
    run.start(T0_NS + 10**9)
    for k in range(5):
        run.tick(T0_NS + 10**9 + k * 50_000_000)
    assert run.stats.late_ticks == 4  # waiting for its leader, a run is active


def test_a_partner_gone_silent_behind_a_republishing_tracker_is_not_called_late(demo):
    """The tracker republishes the partner's last pose, stamp and all: stale, but not "poses arrive late"."""
    model, leader, follower = demo
    run = make_run(model, follower_state_topic="")
    run.start(T0_NS)
    now = T0_NS
    for k in range(100):  # fresh, 100 Hz
        now = T0_NS + k * PERIOD_NS
        run.take_leader(leader[-1], now, now)
        run.tick(now)
    last_stamp = now
    for k in range(1, 80):  # then the same sample again and again
        now += PERIOD_NS
        run.take_leader(leader[-1], now, last_stamp)
        run.tick(now)
    assert run.state is RunState.PAUSED
    assert run.reason == "leader on ccdmp/leader_pose stale (no pose for over 0.5 s)", run.reason
    # new poses that come late (a queue) are called late
    run2 = make_run(model, follower_state_topic="")
    run2.start(T0_NS)
    for k in range(300):
        now = T0_NS + k * PERIOD_NS
        delay = max(0, k - 100) * 5_000_000  # a queue builds up: each pose 5 ms later than the one before
        run2.take_leader(leader[-1], now, now - delay)
        run2.tick(now)
    assert run2.state is RunState.PAUSED, run2.text
    assert "; its poses arrive 0.5" in run2.reason and run2.reason.endswith(" s late)"), run2.reason
