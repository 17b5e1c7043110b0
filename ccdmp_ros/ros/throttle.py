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

"""Rate-limited warnings: :class:`Throttle`."""

from __future__ import annotations

import time

__all__ = ["Throttle"]


class Throttle:
    """
    Rate-limited warnings that report how many were suppressed.

    Parameters
    ----------
    logger : rclpy logger
        Where warnings go.
    period_s : float
        At most one warning per key per period (wall clock, so it also limits output under
        simulated time).

    Attributes
    ----------
    counts : dict[str, int]
        Events seen per key, logged or not.

    """

    def __init__(self, logger, period_s: float = 2.0):
        self._logger = logger
        self._period = period_s
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def warn(self, key: str, message: str) -> None:
        """Count an event of kind ``key`` and log ``message`` unless throttled."""
        self.counts[key] = self.counts.get(key, 0) + 1
        now = time.monotonic()
        last = self._last.get(key)
        if last is not None and now - last < self._period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return
        n = self._suppressed.pop(key, 0)
        self._last[key] = now
        if n:
            message = f"{message} ({n} more like this in the last {now - last:.1f} s)"
        self._logger.warning(message)
