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
Discrete DMP (Eq. 1-3) with the paper's scaling matrix.

Transformation system (Eq. 1), canonical system (Eq. 3), forcing term (Eq. 2)::

    tau dv/dt = K (g - y) - D v + S f(u),     tau dy/dt = v,     tau du/dt = -alpha u
    f(u) = sum_i Psi_i(u) w_i / sum_i Psi_i(u) * u

The forcing term is *not* multiplied by ``(g - y0)`` as in Ijspeert's formulation, so a
demonstration whose goal equals its start is learned and reproduced like any other (Pastor and
Hoffmann's remedy). Generalisation to a new start ``y0'`` and goal ``g'`` comes from the paper's
scaling matrix ``S`` instead ("a matrix which avoids unexpected movement when adapting to new start
and goal", Sec. III-A). With ``a = g - y0`` (demonstrated), ``b = g' - y0'`` (new),
``c = |b| / |a|`` and ``R`` the minimal rotation of ``a`` onto ``b``:

* ``"approach"``: ``S(s) = c R^(1 - m(s / s_f))``, the rotation fading out along a minimum-jerk
  profile ``m`` over the first :data:`APPROACH_FADE` of the demonstration's progress ``s``. The
  motion sets off as the rotated demonstration does (towards the goal) and turns onto the
  demonstrated directions during its first part, so its last part comes in along them; the turn
  is a detour from the straight path (in the handover experiment up to 0.14 m sideways on a
  0.71 m motion from a start 23 degrees round): the follower's scaling, because
  in the leader's frame a direction is the task (the side of the palm it docks from, Fig. 5),
  while a start elsewhere in that frame should still head for the goal. The fade trades the two:
  sooner keeps the demonstrated side better, later draws a straighter path; 0.3 keeps the last
  approach within 20 degrees of the demonstrated one for a hand turned by up to 150 degrees, in the
  tests' and the experiments' handovers. (Fading with the phase ``u`` itself left 21-24 degrees
  at a 90-degree turn.)
* ``"uniform"``: ``S = c I``. Keeps every direction of the demonstration from the start; the
  start's misalignment decays with Eq. 1's homogeneous response (a detour towards the
  demonstrated side first). The orientation's scaling, by the ratio of rotation angles.
* ``"rotation"``: ``S = c R``. Independent of the world frame's axes (in the world a direction
  means nothing) and never mirrors the shape: a goal of opposite sign rotates it by pi. The
  leader's scaling, and the fix of the paper's Fig. 2.
* ``"per-axis"``: ``S = diag(b / a)`` per axis (1 where the demonstration did not move), the
  classic behaviour, for comparisons.
* ``"none"``: ``S = I``; the shape is carried over unchanged.

With ``S a = b`` and Eq. 1 linear, the reproduced motion is the demonstrated one mapped by ``S``
about the goal, and ``y`` converges to ``g'`` as ``u -> 0``. Every mode is continuous in the start:
a start at the goal gives ``S = 0`` (no motion at all, where the classic fallback ``S = I``
replayed the whole demonstration), a start 1 um away a motion of about 1 um. The size ratio ``c``
is capped at :data:`MAX_SCALE` (a demonstration is not stretched into noise; the rest of a far
start decays with Eq. 1's response), and ``S = I`` is kept for a demonstration whose start->goal
distance is below its block's floor (it did not move: a noise-level distance is no direction) or
under :data:`LOOP_RATIO` of its largest excursion from the goal (a loop: that distance does not
measure its size). Such a block, when another has a start->goal of its own, is scaled by the
share of the demonstrated motion still to do, that block's ``|b| / |a|`` (at most 1): a pose whose
orientation turns and comes back, started at its position's goal, does not turn on the spot, and
from the demonstrated start it turns as demonstrated.
"""
from __future__ import annotations

from collections.abc import Sequence
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ccdmp_ros.core import transformation
from ccdmp_ros.core.basis import gaussian_features, gaussian_rows_per_spacing, gaussian_sigma, gaussian_table
from ccdmp_ros.core.canonical_clock import DEFAULT_ALPHA, DISCRETE
from ccdmp_ros.core.errors import CCDMPError
from ccdmp_ros.core.primitive import check_vector, Primitive
from ccdmp_ros.core.quaternion import rotation_between, rotation_plane

__all__ = ["DiscreteDMP", "SCALING_MODES", "REST_TAIL", "LOOP_RATIO", "DEGENERATE", "MAX_SCALE", "APPROACH_FADE",
           "START_MIN_SAMPLES", "RIDGE", "SMOOTHNESS", "approach_weight", "check_scaling", "block_scaling"]

SCALING_MODES = ("approach", "uniform", "rotation", "per-axis", "none")
REST_TAIL = 0.3  # demonstration durations of free response (F = 0) past the end appended to the fit
LOOP_RATIO = 0.05  # start->goal distance below this share of the excursion: a loop, S = I
DEGENERATE = 1e-9  # start->goal vectors shorter than this (or the block's floor) are no direction
MAX_SCALE = 10.0  # largest size ratio |b| / |a|
APPROACH_FADE = 0.3  # progress over which the "approach" scaling's rotation fades out
#: The start's blend (see :meth:`DiscreteDMP.fit`) lasts one kernel spacing ``tau / (n_basis - 1)``,
#: at least this many samples: over fewer, the samples do not constrain the force that makes it.
START_MIN_SAMPLES = 4
#: Ridge ``lambda`` of the fit, on the kernels' forces (relative to the mean diagonal of the Gram
#: matrix): conditioning only (measured: no change of the reproduction up to 1e-3).
RIDGE = 1e-6
#: Smoothness ``c`` of the fit's P-spline penalty ``mu = c (T_d / h)^4`` on the second differences
#: of the kernels' forces, ``T_d`` the demonstration's finest detail (its derivative window, s) and
#: ``h`` the kernel spacing (s); see :meth:`DiscreteDMP.fit`.
SMOOTHNESS = 0.005


def approach_weight(s: ArrayLike) -> NDArray[np.float64]:
    """
    Share of the rotation left in the ``"approach"`` scaling at progress ``s``.

    1 at the start, 0 from :data:`APPROACH_FADE` on, a minimum-jerk profile between.
    """
    x = np.clip(np.asarray(s, dtype=float) / APPROACH_FADE, 0.0, 1.0)
    return 1.0 - x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)


def check_scaling(mode: str) -> str:
    """``mode`` if it is one of :data:`SCALING_MODES`, else a :class:`CCDMPError`."""
    if mode not in SCALING_MODES:
        raise CCDMPError(f"scaling: unknown mode {mode!r}, expected one of {', '.join(SCALING_MODES)}")
    return mode


def block_scaling(mode: str, a: NDArray[np.float64], b: NDArray[np.float64], excursion: float | None = None,
                  floor: float = DEGENERATE) -> tuple[NDArray[np.float64], tuple | None]:
    """
    Return the scaling of one block mapping the demonstrated start->goal vector ``a`` (k,) onto ``b``.

    Returns ``(S, plane)``: ``S`` (k, k) at the end of the motion, and for ``"approach"`` the plane
    ``(u, w, theta)`` of the rotation that fades with the phase (see :func:`rotation_plane`),
    else None.
    """
    k = a.size
    check_scaling(mode)
    la, lb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if mode == "none" or la < max(floor, DEGENERATE) or (excursion is not None and la < LOOP_RATIO * excursion):
        return np.eye(k), None
    if mode == "per-axis":
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.abs(a) > DEGENERATE, b / np.where(np.abs(a) > DEGENERATE, a, 1.0), 1.0)
        return np.diag(ratio), None
    if lb < DEGENERATE:
        return np.zeros((k, k)), None  # the limit of every mode as the start reaches the goal
    c = min(lb / la, MAX_SCALE)
    if mode == "uniform" or k == 1:
        return c * np.eye(k), None
    if mode == "rotation":
        return c * rotation_between(a, b), None
    plane = rotation_plane(a, b)
    return c * np.eye(k), (plane if plane[2] > 0.0 else None)


class DiscreteDMP(Primitive):
    """
    A discrete movement primitive of any dimension (Eq. 1-3).

    Parameters
    ----------
    weights : ndarray (n_basis, dim)
    start, goal : ndarray (dim,)
        The demonstration's start and goal.
    duration : float
        The demonstration's duration, the temporal factor ``tau`` (s).
    K : float
        Spring constant; ``D = 2 sqrt(K)`` (critical damping).
    alpha : float
        Canonical system constant (Eq. 3); ``u(tau) = exp(-alpha)``.
    scaling : {"approach", "uniform", "rotation", "per-axis", "none"}
        The scaling of the ``scaled_rows`` block (see the module docstring).
    scaled_rows : slice, optional
        Dimensions ``scaling`` acts on (default all).
    other_scaling : {"approach", "uniform", "rotation", "per-axis", "none"}
        The scaling of the other dimensions, as one block (a pose's orientation: ``"uniform"``,
        by the ratio of rotation angles).
    floors : (float, float)
        Start->goal distances below which the scaled block and the other block keep ``S = I``
        (a pose: 1 mm and 1 degree, so that tracking noise is not taken for a direction).
    excursions : sequence of float, optional
        The demonstration's largest distance from its goal in each block (loop detection).

    """

    kind = DISCRETE
    time_scale = 1.0

    def __init__(self, weights: ArrayLike, start: ArrayLike, goal: ArrayLike, duration: float,
                 K: float = transformation.DEFAULT_K, alpha: float = DEFAULT_ALPHA, scaling: str = "rotation",
                 scaled_rows: slice | None = None, other_scaling: str = "none",
                 floors: tuple[float, float] = (DEGENERATE, DEGENERATE),
                 excursions: Sequence[float] | None = None) -> None:
        check_scaling(scaling)
        check_scaling(other_scaling)
        self.alpha = float(alpha)
        if not (math.isfinite(self.alpha) and self.alpha > 0):
            raise CCDMPError(f"alpha must be finite and positive, got {alpha!r}")
        self._span = None
        super().__init__(weights, goal, duration, K)
        self.demo_start = check_vector("start", start, self.dim)
        self.demo_goal = self.attractor.copy()
        self.scaling_mode = scaling
        self.scaled_rows = scaled_rows
        self.other_scaling = other_scaling
        self.floors = tuple(float(f) for f in floors)
        self._blocks = self._scaling_blocks()
        self._excursions = None if excursions is None else [float(e) for e in excursions]
        self._planes = []  # (rows, scale, (u, w, theta)) of the "approach" blocks
        self.start = self.demo_start.copy()

    def _scaling_blocks(self):
        """(rows, mode) of the scaled block and, if any, of the other dimensions."""
        rows = slice(0, self.dim) if self.scaled_rows is None else self.scaled_rows
        lo, hi, _ = rows.indices(self.dim)
        blocks = [(rows, self.scaling_mode)]
        if lo > 0 or hi < self.dim:
            # the rest as one block: a pose's orientation after its position
            other = slice(0, lo) if hi == self.dim else slice(hi, self.dim)
            blocks.append((other, self.other_scaling))
        return blocks

    def excursions(self) -> list[float]:
        """
        Largest distance from the goal of the demonstrated motion, per scaling block.

        Measured on the demonstration by :meth:`fit` (and kept in the model file); otherwise from
        the primitive itself (its unscaled response from the demonstrated start), once.
        """
        if self._excursions is None:
            self._ensure_table()
            z, _ = transformation.rollout(self.K, 1.0 / self._res, self.demo_start - self.demo_goal,
                                          np.zeros(self.dim), self._table)
            self._excursions = [float(np.linalg.norm(z[:, rows], axis=1).max()) for rows, _ in self._blocks]
        return self._excursions

    def forcing_reach(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """
        Return how far the forcing term can push the primitive: ``max_s |f(u(s))| / K`` per dimension.

        ``f(u) = sum_i Psi_i(u) w_i / sum_i Psi_i(u) * u`` (Eq. 2, unscaled: ``S = I``) over the
        forcing table, which covers the phase from ``u = 1`` (``s = 0``) to the table's end past
        ``s = 1`` every :func:`~ccdmp_ros.core.basis.gaussian_rows_per_spacing` rows per kernel
        spacing; beyond it ``f = w_N u`` only decays, and between rows the steps interpolate
        linearly, so this is the largest force the primitive is ever driven by. ``F / K`` is the
        displacement from the goal a constant force ``F`` holds Eq. 1 at (m or rad). Returns the
        reach (dim,) and the progress ``s`` (dim,) where each dimension's maximum is.
        """
        self._ensure_table()
        rows = np.argmax(np.abs(self._table), axis=0)
        reach = np.abs(self._table[rows, np.arange(self.dim)]) / self.K
        return reach, rows / self._res

    # The forcing table covers s in [0, 1 + 6 sigma]; beyond, only the last kernel counts
    # (the next is below 1e-6 of it) and f = w_N u decays with the phase.
    def features(self, s: ArrayLike) -> NDArray[np.float64]:
        return gaussian_features(s, self.n_basis, self.alpha)

    def _table_span(self):
        return 1.0 + 6.0 * gaussian_sigma(self.n_basis)

    def _table_resolution(self):
        return gaussian_rows_per_spacing(self.n_basis) * max(self.n_basis - 1, 1)

    def _build_table(self, n):
        return gaussian_table(self.weights, self.alpha, n)

    def _table_index(self, s):
        x = s * self._res
        return x if x < self._scaled.shape[0] - 1 else self._scaled.shape[0] - 1.0

    def _table_indices(self, s):
        return np.minimum(np.asarray(s) * self._res, self._scaled.shape[0] - 1.0)

    def _forcing_into(self, s, out):
        span = self._span
        if s < span:
            super()._forcing_into(s, out)
        else:
            self._fill_to(self._scaled.shape[0])
            np.multiply(self._scaled[-1], math.exp(-self.alpha * (s - span)), out=out)

    def _forcing_table_at(self, s):
        F = super()._forcing_table_at(s)
        tail = s > self._span
        if np.any(tail):
            F[tail] = self._scaled[-1] * np.exp(-self.alpha * (s[tail] - self._span))[:, None]
        return F

    # --- goal, start and scaling ------------------------------------------------------------
    @property
    def goal(self) -> NDArray[np.float64]:
        return self.attractor

    def _update_scaling(self):
        S = np.eye(self.dim)
        a = self.demo_goal - self.demo_start
        b = self.attractor - self.start
        self._planes = []
        unsized, sizes = [], []
        for (rows, mode), excursion, floor in zip(self._blocks, self.excursions(), self.floors):
            S[rows, rows], plane = block_scaling(mode, a[rows], b[rows], excursion, floor)
            if plane is not None:
                self._planes.append((rows, S[rows, rows][0, 0], plane))
            la = float(np.linalg.norm(a[rows]))
            if mode in ("none", "per-axis"):
                continue
            if la < max(floor, DEGENERATE) or la < LOOP_RATIO * excursion:
                unsized.append(rows)  # no start->goal of its own: a loop, or a block that did not move
            else:
                sizes.append(min(float(np.linalg.norm(b[rows])) / la, 1.0))
        if unsized and sizes:
            # such a block borrows the share of the demonstrated motion still to do from the other
            # one: started at the goal, a pose's orientation loop is not replayed on the spot
            for rows in unsized:
                S[rows, rows] *= min(sizes)
        self.scaling = S
        self._apply_scaling()

    def _scale_rows(self, a, b):
        """Return the scaled table's rows ``[a, b)``; an ``"approach"`` block turns row by row with the progress."""
        out = super()._scale_rows(a, b)
        if not self._planes:
            return out
        left = approach_weight(np.arange(a, b) / self._res)  # at every row
        for rows, c, (u, w, theta) in self._planes:
            f = self._table[a:b, rows]
            fu, fw = (f @ u)[:, None], (f @ w)[:, None]
            phi = (theta * left)[:, None]
            # R(phi) f in the plane (u, w), times the size ratio
            out[:, rows] = c * (f + np.sin(phi) * (fu * w - fw * u) + (np.cos(phi) - 1.0) * (fu * u + fw * w))
        return out

    def set_goal(self, goal: ArrayLike) -> None:
        """Move the goal; the current position is kept, the scaling follows the new start->goal."""
        goal = check_vector("goal", goal, self.dim)
        self.attractor = goal.copy()
        self._B[4] = goal
        self._update_scaling()
        self._refresh_force()

    def start_from(self, y0: ArrayLike | None = None, dy0: ArrayLike | None = None) -> None:
        """
        Start at progress 0 from ``y0`` (default: the demonstrated start).

        The scaling follows the new start->goal.
        """
        self.start = self.demo_start.copy() if y0 is None else check_vector("start", y0, self.dim)
        dy0 = np.zeros(self.dim) if dy0 is None else check_vector("start velocity", dy0, self.dim)
        self._update_scaling()
        self.set_state(0.0, self.start, dy0)

    # --- learning ------------------------------------------------------------------------------
    @classmethod
    def fit(cls, t: ArrayLike, y: ArrayLike, dy: ArrayLike, ddy: ArrayLike, n_basis: int = 30,
            K: float = transformation.DEFAULT_K, alpha: float = DEFAULT_ALPHA, scaling: str = "rotation",
            scaled_rows: slice | None = None, other_scaling: str = "none",
            floors: tuple[float, float] = (DEGENERATE, DEGENERATE), regularization: float = RIDGE,
            rest_tail: float = REST_TAIL, smoothness: float = SMOOTHNESS,
            detail_s: float | None = None) -> DiscreteDMP:
        """
        Learn from one evenly sampled demonstration ``y(t)`` with its time derivatives.

        The forcing targets invert Eq. 1 at every sample,
        ``F = tau^2 ddy - K (g - y) + D tau dy``, and the weights solve the penalised least
        squares of :func:`ccdmp_ros.core.basis.ridge_weights` for all dimensions at once, with the
        penalties on the kernels' forces ``v_i = u(c_i) w_i`` (Eq. 2's phase at each centre: the
        last weights are ``1 / u = 100`` times the force they exert, so a penalty on raw weights
        would be on no common scale)::

            min_W |Phi W - F|^2 + m (lambda |v|^2 + sum_i mu_i (v_i - 2 v_(i+1) + v_(i+2))^2)

        ``m`` the mean diagonal of the forces' Gram matrix, ``lambda = regularization``
        (:data:`RIDGE`, conditioning only). ``mu = smoothness (T_d / h)^4`` (:data:`SMOOTHNESS`)
        with ``T_d = detail_s`` the demonstration's finest detail (the derivative window; None: no
        smoothness penalty) and ``h = tau / (n_basis - 1)`` the kernel spacing: kernels spaced
        closer than the detail the derivatives resolve would fit the noise they let through (at
        30 Hz with a 5-sample window and 2 mm of noise, 30 kernels over 2 s alternated in sign at
        55 % of neighbouring differences, 60 at 61 %; with the penalty 20 % and 10 %, the
        reproduction within 1 mm of the unpenalised one), while kernels coarser than the detail
        are barely penalised (``(T_d / h)^4``: a fourth power, as the second difference's
        response). A ridge on the forces instead biases them all towards 0, and ``F`` is mostly the
        spring term ``K (y - g)``: a ridge that stopped the alternation cost centimetres.
        The kernels under the start's blend are not penalised. Kernel widths: Gaussians in the
        progress ``s``, half their spacing wide (:func:`~ccdmp_ros.core.basis.gaussian_band`).

        **Ends that move.** A tracked clip starts and ends moving (a handover's hand at 1 m/s),
        while the primitive starts at rest at ``y0``. The targets are therefore those of the
        demonstration plus a blend ``e(t) = -v0 t (1 - t / T_b)^3`` over the first
        ``T_b = max(h, START_MIN_SAMPLES dt)`` (at most ``tau / 2``; ``v0 = dy[0]``): they start
        at rest and take on the demonstrated velocity within ``T_b`` (``e``, ``de/dt`` and
        ``d^2e/dt^2`` are 0 from ``T_b`` on; a dimension that is at rest at the start by
        :func:`~ccdmp_ros.core.trajectory.moving_start`, the derivatives' test, has none: tracking
        noise in ``dy[0]`` asked for an impulse the kernels fit only roughly, 1-2 mm off on a path
        scaled 3 times), so that the
        forcing term makes the primitive set off as the demonstration does instead of lagging
        behind it by Eq. 1's homogeneous response
        (``v0 t exp(-sqrt(K) t / tau)``: 7 cm behind for 1 m/s over 2 s). The blend costs at
        most ``0.105 v0 T_b`` (at ``t = T_b / 4``). A clip that starts at rest has ``v0 = 0``.

        After the end (``s > 1``) the force ``w_N u`` of the last kernel still acts. The fit also
        asks for ``F = 0`` over ``rest_tail`` demonstration durations past the end: ``F = 0`` is
        Eq. 1's own spring-damper response, whatever the velocity at the end, so it demands no
        stop: a demonstration that ends moving at ``v1`` arrives at ``g`` at ``v1`` and runs past it
        by at most ``|v1| tau / (e sqrt(K))`` (the critically damped free response), 63 mm for
        1.1 m/s over 2 s (measured 67-72 mm: the force fades over a kernel width), and a
        demonstration that ends at rest stays there. Without the tail, noise in the last samples'
        second derivative (where the features are only ``u ~ 0.01``) gave the last weight a size
        that pushed the primitive centimetres off its goal, and a moving end 0.2 m past it.
        """
        from ccdmp_ros.core.basis import ridge_weights
        from ccdmp_ros.core.trajectory import check_times, check_values, moving_start

        t = check_times(t, "demonstration times")
        y = check_values(y, t.size, "demonstration positions")
        dy = check_values(dy, t.size, "demonstration velocities")
        ddy = check_values(ddy, t.size, "demonstration accelerations")
        if not (y.shape == dy.shape == ddy.shape):
            raise CCDMPError(f"positions {y.shape}, velocities {dy.shape} and accelerations {ddy.shape} "
                             "differ in shape")
        if not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise CCDMPError(f"a discrete DMP needs an integer number of basis functions >= 2, got {n_basis!r}")
        if y.shape[0] < n_basis:
            raise CCDMPError(f"demonstration has {y.shape[0]} samples, fewer than the {n_basis} basis functions")
        tau = float(t[-1] - t[0])
        s = (t - t[0]) / tau
        g = y[-1]
        D = 2.0 * math.sqrt(K)
        h = tau / max(n_basis - 1, 1)  # kernel spacing (s)
        # the targets start at rest and take on the demonstrated velocity within T_b
        T_b = min(max(h, START_MIN_SAMPLES * tau / (t.size - 1)), 0.5 * tau)
        x = np.minimum((t - t[0]) / T_b, 1.0)[:, None]
        # noise at a start at rest is no motion: only the dimensions the derivatives continued
        v0 = np.where(moving_start(y, tau / (t.size - 1), round(detail_s * (t.size - 1) / tau) if detail_s else None),
                      dy[0], 0.0)
        yb = y - v0 * T_b * x * (1.0 - x) ** 3
        dyb = dy - v0 * (1.0 - x) ** 2 * (1.0 - 4.0 * x)
        ddyb = ddy + v0 * (6.0 / T_b) * (1.0 - x) * (1.0 - 2.0 * x)
        F = tau * tau * ddyb - K * (g - yb) + D * tau * dyb
        Phi = gaussian_features(s, n_basis, alpha)
        if rest_tail > 0:
            # the free response's samples, a quarter kernel spacing apart, each weighted for the
            # demonstration samples it stands for (the tail constrains only the last few kernels)
            ds = float(np.mean(np.diff(s)))
            step = max(ds, 0.25 / max(n_basis - 1, 1))
            s_tail = 1.0 + step * np.arange(1, int(np.ceil(rest_tail / step)) + 1)
            tail = gaussian_features(s_tail, n_basis, alpha) * math.sqrt(step / ds)
            Phi = np.vstack([Phi, tail])
            F = np.vstack([F, np.zeros((s_tail.size, F.shape[1]))])
        centres = np.linspace(0.0, 1.0, n_basis)
        mu = 0.0 if not detail_s else smoothness * (float(detail_s) / h) ** 4
        # the second differences of the kernels under the start's blend are free
        mu = np.where(centres[2:] * tau <= T_b + h, 0.0, mu)
        W = ridge_weights(Phi, F, regularization, mu, scale=np.exp(-alpha * centres))
        model = cls(W, y[0], g, tau, K=K, alpha=alpha, scaling=scaling, scaled_rows=scaled_rows,
                    other_scaling=other_scaling, floors=floors)
        model._excursions = [float(np.linalg.norm((y - g)[:, rows], axis=1).max()) for rows, _ in model._blocks]
        return model
