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
How late a leader pose arrives, from its stamp, without synchronised clocks.

A leader pose that arrives often is not fresh if it arrives late: behind a congested link (a
queue of 1.5 s in front of a ``tbf`` qdisc) poses keep coming at a good rate, each one second and
more old, and a node that judged freshness by arrival alone followed them as if they were now.
The stamp says when the pose was measured, but on another host's clock. So the node keeps the
*delay* ``d = arrival - stamp`` of each pose (the clocks' offset plus the transport's latency)
and its baseline, the smallest of the per-bucket medians of ``d`` over the last
:data:`WINDOW_S` (buckets of :data:`BUCKET_S`; before the first bucket closes, the smallest ``d``
so far). A pose's *queueing delay* is ``d - baseline``: a constant clock offset cancels, a queue
that builds up shows. The node treats the pose as having arrived that much earlier
(:meth:`LeaderDelay.effective_arrival_ns`), so its staleness rule (``stale_timeout_s``) counts
the queue too.

Edge cases, as they are handled:

* a zero stamp (a publisher that does not stamp) has no delay to measure: arrival only;
* the same stamp again (the tracker republishing its partner's last sample until the partner is
  stale, a pose held) ages like the measurement it is: a partner that went silent is stale
  ``stale_timeout_s`` after its last new pose, not after the tracker's last republication;
* a stamp from the future (a clock glitch) gives a small ``d`` once: a bucket's median ignores a
  lone sample, so it never lowers the baseline of closed buckets (it could for the first half
  second, before any bucket closed);
* stamps that jump back by more than the staleness timeout (a replayed bag), and a new sample
  after one pose was held for longer than the timeout (a paused replay) start a new baseline; a
  silence does not (the late poses after a congested link's losses must show);
* a congestion lasting longer than :data:`WINDOW_S` becomes the new baseline: the queue is then
  invisible from the stamps (there is no reference left to compare with).
"""

from __future__ import annotations

from collections import deque

__all__ = ["LeaderDelay", "BUCKET_S", "WINDOW_S"]

#: s: the length of a bucket whose median delay enters the baseline.
BUCKET_S = 0.5
#: s: how far back the baseline looks.
WINDOW_S = 10.0


class LeaderDelay:
    """
    The queueing delay of leader poses (see the module docstring).

    Parameters
    ----------
    stale_ns : int
        The staleness timeout (ns): stamps jumping back by more, or a silence longer, start over.

    """

    def __init__(self, stale_ns: int) -> None:
        self.stale_ns = int(stale_ns)
        self._bucket_ns = int(BUCKET_S * 1e9)
        self._medians = deque(maxlen=int(WINDOW_S / BUCKET_S))
        self.reset()

    def reset(self) -> None:
        """Forget the baseline (a clock jump, a new source)."""
        self._medians.clear()
        self._bucket = None  # (index, delays)
        self._first_min = None  # the smallest delay before the first bucket closed
        self._last_stamp = None
        self._last_arrival = None  # when the last new stamp arrived
        self._repeated_ns = None  # when it last arrived again
        self.delay_ns = 0  # the last pose's queueing delay

    def effective_arrival_ns(self, arrival_ns: int, stamp_ns: int | None) -> int:
        """
        Take a pose that arrived at ``arrival_ns`` stamped ``stamp_ns``; return when it would have arrived unqueued.

        That is ``arrival_ns`` minus its queueing delay (never later than ``arrival_ns``).
        """
        if not stamp_ns:
            self.delay_ns = 0
            return arrival_ns
        last_stamp, last_arrival = self._last_stamp, self._last_arrival
        if last_stamp is not None and last_stamp - self.stale_ns <= stamp_ns <= last_stamp:
            # the same sample again (a tracker republishing a partner that went silent, a pose held):
            # it ages like the measurement it is, and does not enter the baseline
            self._repeated_ns = arrival_ns
            self.delay_ns = max(arrival_ns - stamp_ns - self._baseline(), 0)
            return arrival_ns - self.delay_ns
        if last_stamp is not None and (stamp_ns < last_stamp - self.stale_ns
                                       or self._repeated_ns - last_arrival > self.stale_ns):
            # a replay starting over, or one pose held for longer than the timeout (a paused replay):
            # a new stream, a new baseline. A silence is not: the late poses after it must show
            self.reset()
        self._last_stamp, self._last_arrival = stamp_ns, arrival_ns
        self._repeated_ns = arrival_ns
        d = arrival_ns - stamp_ns
        index = arrival_ns // self._bucket_ns
        bucket = self._bucket
        if bucket is None or bucket[0] != index:
            if bucket is not None:
                values = sorted(bucket[1])
                self._medians.append(values[len(values) // 2])
            bucket = self._bucket = (index, [])
        bucket[1].append(d)
        if not self._medians:
            self._first_min = d if self._first_min is None else min(self._first_min, d)
        self.delay_ns = max(d - self._baseline(), 0)
        return arrival_ns - self.delay_ns

    @property
    def held(self) -> bool:
        """Whether the last pose was the same sample again (a partner gone silent behind a republishing tracker)."""
        return self._last_arrival is not None and self._repeated_ns != self._last_arrival

    def _baseline(self) -> int:
        """Return the smallest closed bucket's median delay (before the first bucket closed, the smallest delay)."""
        return min(self._medians) if self._medians else self._first_min
