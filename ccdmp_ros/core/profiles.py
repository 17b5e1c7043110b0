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
Gains over the leader's progress: the amplitude and tempo profiles of a periodic follower.

A human wiping demonstration is not strictly periodic (Sec. IV-B): its amplitude and its tempo
change along the way. The decomposition measures both per cycle and keeps them as functions of the
leader's progress ``s`` (0 at the demonstration's start, 1 at its end), held constant outside the
demonstration:

* the amplitude profile multiplies the follower's forcing term (the pattern's size), and
* the tempo profile multiplies the follower's clock rate relative to the leader's (the pattern's
  local frequency over its mean), so that a reproduction stays in phase with the demonstration.
"""
from __future__ import annotations

import bisect

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["ProgressProfile", "AmplitudeProfile", "TempoProfile"]


class ProgressProfile:
    """
    A positive gain, linear between samples over the leader's progress, held beyond them.

    Parameters
    ----------
    progress : array (p,)
        Strictly increasing leader progress values.
    gain : array (p,)
        Finite positive gains at those values.
    what : str
        The profile's name in error messages.

    """

    def __init__(self, progress: ArrayLike, gain: ArrayLike, what: str = "profile") -> None:
        self.progress = np.asarray(progress, dtype=float)
        self.gain = np.asarray(gain, dtype=float)
        if self.progress.ndim != 1 or self.progress.shape != self.gain.shape or self.progress.size < 1:
            raise CCDMPError(f"{what}: progress and gain must be 1-D arrays of the same length")
        if not (np.all(np.isfinite(self.progress)) and np.all(np.isfinite(self.gain)) and np.all(self.gain > 0)):
            raise CCDMPError(f"{what}: progress must be finite and gains finite and positive")
        if self.progress.size > 1 and np.any(np.diff(self.progress) <= 0):
            raise CCDMPError(f"{what}: progress must be strictly increasing")
        # plain lists of floats: the online step reads them with bisect, no numpy scalars
        self._x = self.progress.tolist()
        self._y = self.gain.tolist()

    def __call__(self, s: float) -> float:
        """Return the gain at progress ``s`` (a float); allocation-free."""
        x, y = self._x, self._y
        i = bisect.bisect_right(x, s)
        if i == 0:
            return y[0]
        if i == len(x):
            return y[-1]
        x0 = x[i - 1]
        return y[i - 1] + (y[i] - y[i - 1]) * (s - x0) / (x[i] - x0)

    def at(self, s: ArrayLike) -> NDArray[np.float64]:
        """Return the gains at progress values ``s`` (ndarray), vectorised."""
        return np.interp(s, self.progress, self.gain)

    @property
    def is_constant(self) -> bool:
        return bool(np.all(self.gain == self.gain[0]))


class AmplitudeProfile(ProgressProfile):
    """Amplitude gain of a periodic follower over its leader's progress (from the decomposition)."""

    def __init__(self, progress: ArrayLike, gain: ArrayLike) -> None:
        super().__init__(progress, gain, "amplitude profile")


class TempoProfile(ProgressProfile):
    """
    Tempo of a periodic follower over its leader's progress.

    The demonstrated pattern's local frequency over its mean frequency (1 for a strictly periodic demonstration).
    """

    def __init__(self, progress: ArrayLike, gain: ArrayLike) -> None:
        super().__init__(progress, gain, "tempo profile")
