"""Discrete DMP (Eq. 1-3) with frame-independent spatial scaling.

Transformation system (Eq. 1), canonical system (Eq. 3), forcing term (Eq. 2)::

    tau dv/dt = K (g - y) - D v + S f(u),     tau dy/dt = v,     tau du/dt = -alpha u
    f(u) = sum_i Psi_i(u) w_i / sum_i Psi_i(u) * u

The forcing term is *not* multiplied by ``(g - y0)`` as in Ijspeert's formulation, so a
demonstration whose goal equals its start is learned and reproduced like any other (Pastor and
Hoffmann's remedy). Generalisation to a new start ``y0'`` and goal ``g'`` comes from the paper's
scaling matrix ``S`` instead, chosen so that ``S (g - y0) = g' - y0'``:

* ``"rotation"`` (default): ``S = |g' - y0'| / |g - y0| * R``, ``R`` the minimal rotation of the
  demonstrated start->goal direction onto the new one. Independent of the world frame's axes, it
  never mirrors the shape: a goal of opposite sign rotates it by pi.
* ``"per-axis"``: ``S = diag((g' - y0') / (g - y0))`` per axis (1 where the demonstration did not
  move), the classic behaviour, for comparisons.
* ``"none"``: ``S = I``; the shape is carried over unchanged.

With ``S (g - y0) = g' - y0'`` and Eq. 1 linear, the reproduced motion is exactly the demonstrated
one mapped by ``S`` about the goal, and ``y`` converges to ``g'`` as ``u -> 0``.
"""
import math

import numpy as np

from ccdmp_ros import transformation
from ccdmp_ros.basis import gaussian_features, gaussian_rows_per_spacing, gaussian_sigma, gaussian_table
from ccdmp_ros.canonical_clock import DEFAULT_ALPHA, DISCRETE
from ccdmp_ros.errors import CCDMPError
from ccdmp_ros.primitive import Primitive, check_vector
from ccdmp_ros.quaternion import rotation_between

SCALING_MODES = ("rotation", "per-axis", "none")
REST_TAIL = 0.1  # demonstration durations of rest at the goal appended to the fit


def scaling_matrix(mode, demo_start, demo_goal, start, goal, rows=None):
    """The scaling matrix ``S`` of Eq. 1 for a new start and goal (see the module docstring).

    ``rows`` (a slice) restricts the scaling to a block of dimensions (the position of a pose);
    the other dimensions keep ``S = I``. Degenerate vectors (shorter than 1e-9) give ``S = I``.
    """
    d = demo_start.size
    S = np.eye(d)
    rows = slice(0, d) if rows is None else rows
    a = demo_goal[rows] - demo_start[rows]
    b = goal[rows] - start[rows]
    if mode == "none":
        return S
    if mode == "per-axis":
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(np.abs(a) > 1e-9, b / np.where(np.abs(a) > 1e-9, a, 1.0), 1.0)
        S[rows, rows] = np.diag(ratio)
        return S
    if mode == "rotation":
        la, lb = np.linalg.norm(a), np.linalg.norm(b)
        if la < 1e-9 or lb < 1e-9:
            return S
        S[rows, rows] = (lb / la) * rotation_between(a, b)
        return S
    raise CCDMPError(f"scaling: unknown mode {mode!r}, expected one of {', '.join(SCALING_MODES)}")


class DiscreteDMP(Primitive):
    """A discrete movement primitive of any dimension (Eq. 1-3).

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
    scaling : {"rotation", "per-axis", "none"}
    scaled_rows : slice, optional
        Dimensions the spatial scaling acts on (default all).
    """

    kind = DISCRETE
    time_scale = 1.0

    def __init__(self, weights, start, goal, duration, K=transformation.DEFAULT_K,
                 alpha=DEFAULT_ALPHA, scaling="rotation", scaled_rows=None):
        if scaling not in SCALING_MODES:
            raise CCDMPError(f"scaling: unknown mode {scaling!r}, expected one of {', '.join(SCALING_MODES)}")
        self.alpha = float(alpha)
        if not (math.isfinite(self.alpha) and self.alpha > 0):
            raise CCDMPError(f"alpha must be finite and positive, got {alpha!r}")
        self._span = None
        super().__init__(weights, goal, duration, K)
        self.demo_start = check_vector("start", start, self.dim)
        self.demo_goal = self.attractor.copy()
        self.scaling_mode = scaling
        self.scaled_rows = scaled_rows
        self.start = self.demo_start.copy()

    # The forcing table covers s in [0, 1 + 6 sigma]; beyond, only the last kernel counts
    # (the next is below 1e-6 of it) and f = w_N u decays with the phase.
    def features(self, s):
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
            np.multiply(self._scaled[-1], math.exp(-self.alpha * (s - span)), out=out)

    def _forcing_table_at(self, s):
        F = super()._forcing_table_at(s)
        tail = s > self._span
        if np.any(tail):
            F[tail] = self._scaled[-1] * np.exp(-self.alpha * (s[tail] - self._span))[:, None]
        return F

    # --- goal, start and scaling ------------------------------------------------------------
    @property
    def goal(self):
        return self.attractor

    def _update_scaling(self):
        self.scaling = scaling_matrix(self.scaling_mode, self.demo_start, self.demo_goal,
                                      self.start, self.attractor, self.scaled_rows)
        self._apply_scaling()

    def set_goal(self, goal):
        """Move the goal; the current position is kept, the scaling follows the new start->goal."""
        goal = check_vector("goal", goal, self.dim)
        self.attractor = goal.copy()
        self._B[4] = goal
        self._update_scaling()
        self._refresh_force()

    def _start(self, y0=None, dy0=None):
        self.start = self.demo_start.copy() if y0 is None else check_vector("start", y0, self.dim)
        dy0 = np.zeros(self.dim) if dy0 is None else check_vector("start velocity", dy0, self.dim)
        self._update_scaling()
        self.set_state(0.0, self.start, dy0)

    # --- learning ------------------------------------------------------------------------------
    @classmethod
    def fit(cls, t, y, dy, ddy, n_basis=30, K=transformation.DEFAULT_K, alpha=DEFAULT_ALPHA,
            scaling="rotation", scaled_rows=None, regularization=1e-9, rest_tail=REST_TAIL):
        """Learn from one evenly sampled demonstration ``y(t)`` with its time derivatives.

        The forcing targets invert Eq. 1 at every sample,
        ``F = tau^2 ddy - K (g - y) + D tau dy``, and the weights solve the ridge problem of
        :func:`ccdmp_ros.basis.ridge_weights` for all dimensions at once.

        A discrete DMP's demonstration ends at rest at its goal, and so must the reproduction after
        the demonstration's end (``s > 1``), where the force ``w_N u`` of the last kernel still acts.
        The fit therefore also asks for ``F = 0`` over ``rest_tail`` demonstration durations past
        the end (the system held at its goal): without it, noise in the last samples' second
        derivative (where the features are only ``u ~ 0.01``) can give the last weight a size that
        pushes the follower centimetres off its goal after the end.
        """
        from ccdmp_ros.basis import ridge_weights
        from ccdmp_ros.trajectory import check_times, check_values

        t = check_times(t, "demonstration times")
        y = check_values(y, t.size, "demonstration positions")
        dy = check_values(dy, t.size, "demonstration velocities")
        ddy = check_values(ddy, t.size, "demonstration accelerations")
        if not (y.shape == dy.shape == ddy.shape):
            raise CCDMPError(f"positions {y.shape}, velocities {dy.shape} and accelerations {ddy.shape} differ in shape")
        if not isinstance(n_basis, (int, np.integer)) or n_basis < 2:
            raise CCDMPError(f"a discrete DMP needs an integer number of basis functions >= 2, got {n_basis!r}")
        if y.shape[0] < n_basis:
            raise CCDMPError(f"demonstration has {y.shape[0]} samples, fewer than the {n_basis} basis functions")
        tau = float(t[-1] - t[0])
        s = (t - t[0]) / tau
        g = y[-1]
        D = 2.0 * math.sqrt(K)
        F = tau * tau * ddy - K * (g - y) + D * tau * dy
        Phi = gaussian_features(s, n_basis, alpha)
        if rest_tail > 0:
            # the rest samples, a quarter kernel spacing apart, each weighted for the demonstration
            # samples it stands for (the tail constrains only the last few kernels)
            ds = float(np.mean(np.diff(s)))
            step = max(ds, 0.25 / max(n_basis - 1, 1))
            s_tail = 1.0 + step * np.arange(1, int(np.ceil(rest_tail / step)) + 1)
            tail = gaussian_features(s_tail, n_basis, alpha) * math.sqrt(step / ds)
            Phi = np.vstack([Phi, tail])
            F = np.vstack([F, np.zeros((s_tail.size, F.shape[1]))])
        W = ridge_weights(Phi, F, regularization)
        return cls(W, y[0], g, tau, K=K, alpha=alpha, scaling=scaling, scaled_rows=scaled_rows)
