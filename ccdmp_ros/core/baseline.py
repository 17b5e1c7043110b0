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
The baseline the paper compares CCDMP against: a plain DMP chasing a moving goal (Eq. 10).

::

    tau dv/dt = K (g - y) + D (tau dg/dt - v) + S f(u),     tau dy/dt = v

(the paper prints the damping term as ``- K_d (dg/dt - dy/dt)``; the sign that damps, used here,
makes the system a critically damped PD tracker of the goal when the forcing term has died out).
The goal is the leader's pose composed with the demonstrated local goal, so the baseline has the
same information as the CCDMP and differs only in running its force term in the world frame.

In ``y`` the equation is linear with input ``K g + D tau dg/dt + S f``; with the goal known over a
whole trajectory the rollout is the same IIR filter as every other primitive here.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import transformation
from ccdmp_ros.core.discrete_dmp import DiscreteDMP
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.poses import points_to_frame, transform_points

__all__ = ["MovingGoalDMP", "OriginalDMP"]


class MovingGoalDMP:
    """
    Eq. 10: a discrete position DMP whose goal follows the leader.

    Parameters
    ----------
    dmp : DiscreteDMP
        Learned from the follower's *global* demonstration (3-D position).
    local_goal : ndarray (3,)
        The follower's demonstrated goal in the leader's frame.

    """

    def __init__(self, dmp: DiscreteDMP, local_goal: ArrayLike) -> None:
        if not isinstance(dmp, DiscreteDMP) or dmp.dim != 3:
            raise CCDMPError("moving-goal baseline: needs a 3-D DiscreteDMP of the follower's position")
        self.dmp = dmp
        self.local_goal = np.asarray(local_goal, dtype=float)

    @classmethod
    def fit(cls, t: NDArray[np.float64], follower_positions: ArrayLike, leader_poses: NDArray[np.float64],
            n_basis: int = 30, scaling: str = "rotation") -> MovingGoalDMP:
        """Learn from a demonstration (even times, follower positions (n, 3), leader poses (n, 7))."""
        from ccdmp_ros.core.learning import smoothing_window
        from ccdmp_ros.core.trajectory import derivatives

        # the same derivatives as the CCDMP's discrete primitives: rest held at both ends
        dt = float(t[1] - t[0])
        dy, ddy = derivatives(follower_positions, dt, smoothing_window(len(t), dt), hold_ends=True)
        dmp = DiscreteDMP.fit(t, follower_positions, dy, ddy, n_basis=n_basis, scaling=scaling)
        return cls(dmp, points_to_frame(leader_poses[-1], follower_positions[-1]))

    def goals(self, leader_poses: NDArray[np.float64]) -> NDArray[np.float64]:
        """Return the global goals, (n, 3): the leader's poses composed with the local goal."""
        return transform_points(leader_poses, self.local_goal)

    def rollout(self, t: ArrayLike, leader_poses: NDArray[np.float64],
                start: ArrayLike | None = None) -> NDArray[np.float64]:
        """Follower positions (n, 3) at even times ``t`` while the goal follows ``leader_poses``."""
        t = np.asarray(t, dtype=float)
        d = self.dmp
        tau = d.duration
        g = self.goals(leader_poses)
        dg = np.gradient(g, t, axis=0)
        y0 = d.demo_start if start is None else np.asarray(start, dtype=float)
        # scaling from the demonstrated start->goal onto the start->initial goal
        d.reset(t[0], y0)
        d.set_goal(g[0])
        s = (t - t[0]) / tau
        F = d.forcing(s)
        # Eq. 10 in normalised time: y'' + D y' + K y = K g + D tau dg/dt + F, from rest at y0
        u = d.K * g + d.D * tau * dg + F
        y, _ = transformation.rollout(d.K, float(s[1] - s[0]), y0, np.zeros(3), u)
        return y


class OriginalDMP(MovingGoalDMP):
    """
    The *original* DMP of Ijspeert et al., the comparison of the paper's Fig. 4.

    ::

        tau dv/dt = K (g - y) - D v + (g - y0) f(u),     tau dy/dt = v

    per axis: the forcing term is scaled by the current goal's distance from the start
    ``(g - y0)``, the goal ``g`` is simply replaced at every step (the leader's pose composed with
    the demonstrated local goal, as in :class:`MovingGoalDMP`) and there is no goal-velocity term.
    Because of the ``(g - y0)`` factor this DMP mirrors its shape on an axis where the new goal
    lies on the other side of the start, and its shape along an axis the demonstration did not
    move along is not scaled (the goal is still reached, by the spring); both are properties of
    the formulation, kept here on purpose.

    Parameters
    ----------
    dmp : DiscreteDMP
        Learned from the demonstration normalised per axis to a motion from 0 to 1 (so that its
        force is ``f`` of the equation above), with ``scaling="none"``.
    local_goal : ndarray (3,)
        The follower's demonstrated goal in the leader's frame.
    start : ndarray (3,)
        The demonstration's global start ``y0``.
    moved : ndarray (3,) of bool
        Axes along which the demonstration moved (``|g - y0| > MIN_AMPLITUDE_M``); the force of
        the others is learned and applied unnormalised.

    Notes
    -----
    The equation is linear in ``y`` with input ``K g + (g - y0) f``, known over the whole
    trajectory, so the rollout is the exact filter of :mod:`ccdmp_ros.core.transformation`.

    """

    MIN_AMPLITUDE_M = 1e-6

    def __init__(self, dmp: DiscreteDMP, local_goal: ArrayLike, start: ArrayLike, moved: ArrayLike) -> None:
        super().__init__(dmp, local_goal)
        self.start = np.asarray(start, dtype=float)
        self.moved = np.asarray(moved, dtype=bool)

    @classmethod
    def fit(cls, t: NDArray[np.float64], follower_positions: ArrayLike, leader_poses: NDArray[np.float64],
            n_basis: int = 30) -> OriginalDMP:
        """Learn from a demonstration (even times, follower positions (n, 3), leader poses (n, 7))."""
        from ccdmp_ros.core.learning import smoothing_window
        from ccdmp_ros.core.trajectory import derivatives

        y = np.asarray(follower_positions, dtype=float)
        amplitude = y[-1] - y[0]
        moved = np.abs(amplitude) > cls.MIN_AMPLITUDE_M
        yn = (y - y[0]) / np.where(moved, amplitude, 1.0)
        dt = float(t[1] - t[0])
        dy, ddy = derivatives(yn, dt, smoothing_window(len(t), dt), hold_ends=True)
        dmp = DiscreteDMP.fit(t, yn, dy, ddy, n_basis=n_basis, scaling="none")
        return cls(dmp, points_to_frame(leader_poses[-1], y[-1]), y[0], moved)

    def rollout(self, t: ArrayLike, leader_poses: NDArray[np.float64],
                start: ArrayLike | None = None) -> NDArray[np.float64]:
        """Follower positions (n, 3) at even times ``t`` while the goal follows ``leader_poses``."""
        t = np.asarray(t, dtype=float)
        d = self.dmp
        g = self.goals(leader_poses)
        y0 = self.start if start is None else np.asarray(start, dtype=float)
        d.reset(t[0])
        s = (t - t[0]) / d.duration
        f = d.forcing(s)
        # Ijspeert's scale: the current goal's distance from the start, axis by axis
        scale = np.where(self.moved, g - y0, 1.0)
        u = d.K * g + scale * f
        y, _ = transformation.rollout(d.K, float(s[1] - s[0]), y0, np.zeros(3), u)
        return y
