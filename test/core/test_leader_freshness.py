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

"""The leader's queueing delay from its stamps, with a clock offset between the hosts."""
import numpy as np

from ccdmp_ros.core.leader_freshness import LeaderDelay

MS = 1_000_000
STALE = 500 * MS
OFFSET = 3_600_000 * MS + 123 * MS  # the partner's clock runs an hour and 123 ms behind


def feed(delay, t_s, queue_s, rate_hz=200.0, jitter_ms=1.0, seed=0, t0=0.0):
    """Poses measured at ``rate_hz`` from ``t0`` to ``t_s``; each arrives after 2 ms + jitter + ``queue_s(t)``."""
    g = np.random.default_rng(seed)
    out = []
    for t in np.arange(t0, t_s, 1.0 / rate_hz):
        stamp = int(t * 1e9) - OFFSET
        arrival = int((t + 0.002 + abs(g.normal(0, jitter_ms * 1e-3)) + queue_s(t)) * 1e9)
        out.append((t, (arrival - delay.effective_arrival_ns(arrival, stamp)) * 1e-9))
    return np.array(out)


def test_a_clock_offset_cancels_and_a_queue_shows():
    delay = LeaderDelay(STALE)
    # 5 s steady, then a queue that builds up to 1.5 s over 2 s (a congested link), then steady
    q = feed(delay, 9.0, lambda t: 0.0 if t < 5.0 else min((t - 5.0) * 0.75, 1.5) if t < 8.0 else 0.0)
    steady = q[(q[:, 0] > 0.6) & (q[:, 0] < 5.0), 1]
    assert steady.max() < 0.01  # the hour of offset is gone; jitter only
    queued = q[(q[:, 0] > 7.0) & (q[:, 0] < 8.0), 1]
    assert queued.min() > 1.4  # the queue is seen: the poses are 1.5 s late
    after = q[q[:, 0] > 8.1, 1]
    assert after.max() < 0.01


def test_a_lone_future_stamp_does_not_make_later_poses_late():
    delay = LeaderDelay(STALE)
    feed(delay, 3.0, lambda t: 0.0)
    arrival = int(3.0 * 1e9)
    delay.effective_arrival_ns(arrival, arrival - OFFSET + 900 * MS)  # stamped 0.9 s ahead
    assert delay.delay_ns == 0
    q = feed(delay, 6.0, lambda t: 0.0, seed=1, t0=3.005)
    assert q[:, 1].max() < 0.01


def test_zero_stamps_and_a_replay_are_judged_by_arrival():
    delay = LeaderDelay(STALE)
    assert delay.effective_arrival_ns(10**9, 0) == 10**9 and delay.delay_ns == 0
    feed(delay, 2.0, lambda t: 0.0, t0=1.0)
    # a bag replayed: its stamps jump back a minute; no delay is taken from that
    arrival = int(2.1e9)
    assert delay.effective_arrival_ns(arrival, arrival - OFFSET - 60_000 * MS) == arrival


def test_a_sample_republished_with_its_stamp_ages():
    """The tracker repeats a silent partner's last sample until it is stale: the sample grows old."""
    delay = LeaderDelay(STALE)
    feed(delay, 1.0, lambda t: 0.0)
    stamp = int(1.0 * 1e9) - OFFSET
    for k in range(60):  # 0.6 s of the same sample at 100 Hz
        arrival = int((1.002 + 0.01 * k) * 1e9)
        late = arrival - delay.effective_arrival_ns(arrival, stamp)
        assert abs(late - 0.01 * k * 1e9) < 5 * MS  # as old as the time since it was new


def test_a_stream_that_goes_on_after_a_held_pose_is_fresh():
    """A replay paused on one pose for a second, then going on: new stamps after a held one are not late."""
    delay = LeaderDelay(STALE)
    feed(delay, 1.0, lambda t: 0.0)
    stamp = int(1.0 * 1e9) - OFFSET
    for k in range(100):  # the same sample for a second
        delay.effective_arrival_ns(int((1.002 + 0.01 * k) * 1e9), stamp)
    # the stream goes on from its stamp, a second later in arrival
    for k in range(1, 50):
        arrival = int((2.002 + 0.01 * k) * 1e9)
        assert delay.effective_arrival_ns(arrival, stamp + k * 10 * MS) > arrival - 10 * MS


def test_late_poses_after_a_silence_still_show():
    """A congested link drops poses for longer than the timeout, then delivers late ones: they are late."""
    delay = LeaderDelay(STALE)
    feed(delay, 2.0, lambda t: 0.0)
    # nothing for 0.6 s, then poses measured 0.4 s before they arrive
    q = feed(delay, 3.0, lambda t: 0.4, t0=2.2)
    assert q[:, 1].min() > 0.39
