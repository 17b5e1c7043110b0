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

"""Throttle (ccdmp_ros.ros.throttle): at most one warning per key per period, on a clock the test drives."""

from types import SimpleNamespace

import pytest

from ccdmp_ros.ros import throttle
from ccdmp_ros.ros.throttle import Throttle


class Clock:
    """A monotonic clock that moves only when told."""

    def __init__(self):
        self.now = 100.0

    def monotonic(self):
        return self.now


class Logger:
    """An rclpy-like logger that keeps what it is asked to warn."""

    def __init__(self):
        self.lines = []

    def warning(self, message):
        self.lines.append(message)


@pytest.fixture
def clock(monkeypatch):
    """Drive the throttle's clock by hand."""
    c = Clock()
    monkeypatch.setattr(throttle, "time", SimpleNamespace(monotonic=c.monotonic))
    return c


def test_repeats_within_the_period_are_counted_but_not_logged(clock):
    log = Logger()
    t = Throttle(log, period_s=2.0)
    for _ in range(5):
        t.warn("stale", "partner pose is stale")
        clock.now += 0.1
    assert log.lines == ["partner pose is stale"]
    assert t.counts == {"stale": 5}


def test_the_next_warning_after_the_period_reports_how_many_were_suppressed(clock):
    log = Logger()
    t = Throttle(log, period_s=2.0)
    t.warn("stale", "partner pose is stale")
    for _ in range(3):
        clock.now += 0.5
        t.warn("stale", "partner pose is stale")
    clock.now += 1.0  # 2.5 s after the first
    t.warn("stale", "partner pose is stale again")
    assert log.lines == ["partner pose is stale", "partner pose is stale again (3 more like this in the last 2.5 s)"]
    clock.now += 5.0  # nothing suppressed since: no count
    t.warn("stale", "partner pose is stale")
    assert log.lines[-1] == "partner pose is stale"
    assert t.counts == {"stale": 6}


def test_keys_are_throttled_independently(clock):
    log = Logger()
    t = Throttle(log, period_s=1.0)
    t.warn("nan", "pose contains NaN")
    t.warn("frame", "unknown frame 'cam'")
    t.warn("nan", "pose contains NaN")
    clock.now += 0.5
    t.warn("frame", "unknown frame 'cam'")
    assert log.lines == ["pose contains NaN", "unknown frame 'cam'"]
    clock.now += 0.5  # a full period after both first warnings
    t.warn("frame", "unknown frame 'cam'")
    assert log.lines[-1] == "unknown frame 'cam' (1 more like this in the last 1.0 s)"
    assert t.counts == {"nan": 2, "frame": 3}


def test_a_kilohertz_burst_is_logged_once_per_period_and_every_event_is_accounted_for(clock):
    log = Logger()
    t = Throttle(log, period_s=2.0)
    start = clock.now
    for k in range(10000):  # 10 s of events at 1 kHz
        clock.now = start + k / 1000
        t.warn("burst", "pose refused")
    assert log.lines[0] == "pose refused"
    assert log.lines[1:] == ["pose refused (1999 more like this in the last 2.0 s)"] * 4  # at 2, 4, 6 and 8 s
    assert t.counts == {"burst": 10000}
    assert len(log.lines) + 4 * 1999 + 1999 == 10000  # logged + reported + suppressed since 8 s


def test_a_zero_period_logs_every_event(clock):
    log = Logger()
    t = Throttle(log, period_s=0.0)
    for _ in range(3):
        t.warn("x", "again")
    assert log.lines == ["again"] * 3
