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
Rates counted over the ticks a node ran, not over the wall time a test assumes.

A node stamps each message with the ROS time of the tick that made it, on a phase-locked grid
(``ControlLoop``: a tick more than a period late is skipped, not burst). On a busy machine ticks
are skipped and arrivals bunch, but the ticks that ran keep the grid: the median of the stamp
periods is the node's rate whatever the load, and the skipped ticks show as periods of two or more.
"""

from __future__ import annotations

import numpy as np


def tick_rate(stamps) -> float:
    """Return the rate (Hz) of the node's tick grid: one over the median period of the stamps (s)."""
    periods = np.diff(np.asarray(stamps, dtype=float))
    assert periods.size >= 2, f"{periods.size + 1} stamps: too few for a rate"
    return float(1.0 / np.median(periods))


def delivered(stamps, rate_hz: float) -> float:
    """Return the share of the node's ticks over the stamps' span that reached the test (1: none lost)."""
    stamps = np.asarray(stamps, dtype=float)
    ticks = round((stamps[-1] - stamps[0]) * rate_hz) + 1
    return float(np.unique(np.round(stamps * rate_hz)).size / ticks)
