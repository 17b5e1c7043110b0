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

"""ControlLoop: phase-locked deadlines on the ROS clock, skips instead of bursts, timer under sim time."""
import time

import numpy as np
import pytest

pytestmark = pytest.mark.dds

rclpy = pytest.importorskip("rclpy")
from rclpy.context import Context  # noqa: E402
from rclpy.parameter import Parameter  # noqa: E402

from ccdmp_ros.ros.control_loop import ControlLoop  # noqa: E402


@pytest.fixture
def node(ros_domain):
    ctx = Context()
    rclpy.init(context=ctx)
    made = []

    def make(sim=False):
        n = rclpy.create_node(f"loop_test_{len(made)}", context=ctx,
                              parameter_overrides=[Parameter("use_sim_time", value=sim)])
        made.append(n)
        return n

    yield make
    for n in made:
        n.destroy_node()
    rclpy.try_shutdown(context=ctx)


def run_polls(loop, seconds, stall_at=None, stall_s=0.0):
    end = time.monotonic() + seconds
    stalled = False
    while time.monotonic() < end:
        if stall_at is not None and not stalled and time.monotonic() > end - seconds + stall_at:
            time.sleep(stall_s)
            stalled = True
        time.sleep(min(loop.poll(), 0.01))


def test_deadlines_are_phase_locked_and_hold_the_rate(node):
    n = node()
    fired = []  # (the deadline the tick served, when it ran), ns
    loop = ControlLoop(n, 200.0, lambda: fired.append((loop.next_ns, time.monotonic_ns())))
    assert loop.take_over() and loop.external
    run_polls(loop, 1.0)
    deadlines = np.array([d for d, _ in fired])
    late = np.array([t for _, t in fired]) - deadlines
    steps = np.diff(deadlines)
    # phase-locked: each deadline is exactly one period after the one before, no drift accumulates,
    # except after a tick that ran more than a period late: the loop then skips (it does not burst) and
    # the next deadline is a period after that tick (a busy machine can hold a process that long)
    behind = late[:-1] >= 5_000_000
    assert np.all((steps == 5_000_000) | (behind & (steps > 5_000_000))), (steps[steps != 5_000_000], late)
    # 200 Hz for 1 s (the first deadline is one period after the first poll), counted over the periods the
    # deadlines span: the ticks it ran and the ones it skipped
    periods = (deadlines[-1] - deadlines[0]) / 5_000_000 + 1
    assert 190 <= periods <= 200.5, periods
    assert len(fired) == periods if not behind.any() else len(fired) < periods


def test_a_stall_longer_than_a_period_skips_instead_of_bursting(node):
    """
    A 200 ms stall at 100 Hz: the ticks due in it are skipped, not run back to back to catch up.

    Judged on the deadlines each tick served and how late it ran on the node's clock (the loop's
    decisions), not on wall-clock gaps between ticks: a loaded machine that holds the process 10-20 ms
    makes one tick late and the next (already due, as with rcl timers) follow it closely.
    """
    n = node()
    clock = n.get_clock()
    fired = []  # (the deadline the tick served, when it ran on the node's clock), ns
    loop = ControlLoop(n, 100.0, lambda: fired.append((loop.next_ns, clock.now().nanoseconds)))
    loop.take_over()
    run_polls(loop, 1.0, stall_at=0.3, stall_s=0.2)
    deadlines = np.array([d for d, _ in fired])
    late = np.array([t for _, t in fired]) - deadlines
    steps = np.diff(deadlines)
    period = 10_000_000
    # on the grid, one period apart, except where a tick ran two periods late or more: then skipped
    far_behind = late[:-1] >= 2 * period
    assert np.all((steps == period) | (far_behind & (steps > period))), (steps[steps != period], late)
    # no burst: never two ticks in a row a period late or more (a catching-up loop serves every missed
    # deadline, each late, one after the other)
    assert not np.any((late[:-1] >= period) & (late[1:] >= period)), late
    # the stall shows as one skip of at least 15 periods (200 ms, less what the poll slept)
    assert steps.max() >= 15 * period, steps.max()
    # the ~20 ticks of the stall are skipped, the others kept: every period the deadlines span and
    # the loop did not skip ran a tick
    spanned = (deadlines[-1] - deadlines[0]) // period + 1
    skipped = int(np.sum(steps // period - 1))
    assert len(fired) == spanned - skipped and skipped >= 15, (len(fired), spanned, skipped)
    assert 70 <= len(fired) + (skipped - 20 if skipped > 20 else 0) <= 85, (len(fired), skipped)


def test_sim_time_keeps_the_rclpy_timer(node):
    n = node(sim=True)
    loop = ControlLoop(n, 100.0, lambda: None)
    assert not loop.take_over() and not loop.external
    assert loop._timer is not None


def test_rate_change_applies_from_now(node):
    n = node()
    fired = []
    loop = ControlLoop(n, 50.0, lambda: fired.append(time.monotonic_ns()))
    loop.take_over()
    run_polls(loop, 0.5)
    loop.set_rate(200.0)
    before = len(fired)
    run_polls(loop, 0.5)
    assert 90 <= len(fired) - before <= 101
