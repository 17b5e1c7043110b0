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
Decomposition of a discrete-periodic demonstration (Sec. III-E, IV-B, Fig. 3).

A wiping demonstration is one global trajectory: a discrete motion of the anchor (the arm) with a
periodic pattern on top (the hand). Following the paper, the dominant frequency ``f`` of the
movement gives the moving-average window (one period, which removes the periodic part and all its
harmonics exactly), the moving average is a first discrete part, and the residual the periodic part.

The frequency is estimated far more finely than one FFT bin (``1/T``): the coarse peak of a
zero-padded, Hann-windowed spectrum is refined by maximising the windowed periodogram itself
(a continuous function of frequency) within one bin, then once more on the moving average's
residual, which no longer holds the discrete part's curvature (it pulls a few-cycle peak low).
The spectrum is searched from 1.5 cycles, so that a too short pattern is counted rather than
missed; a strongest peak below :data:`MIN_CYCLES` whose harmonics are not the dominant peak above
it is the discrete part's curvature, and the pattern is that peak above.

A moving average is biased where the discrete part curves (by ``P^2 y'' / 24`` for a window of
``P`` samples), is wrong near the ends, and blurs a pattern whose tempo drifts. So the moving
average only starts a fit of the model::

    y(t) = D(t) + g(t) c(phi(t)) + noise

``c`` the mean cycle (a Fourier series of period 1 without mean), ``g`` the amplitude profile
(piecewise linear through gains at knots about one cycle apart), ``phi`` the measured phase in
cycles (``f t`` plus a cubic spline through offsets at the same knots, so that the tempo may
drift) and ``D`` the discrete part, a local cubic smoothing ``S`` of ``y - g c(phi)``. ``c``, the
gains and the phase offsets are fitted by Gauss-Newton with ``D`` profiled out exactly (the fixed
point of ``D = S(y - g c(phi))``), so that neither the box bias nor the end effects of the moving
average remain and the periods are averaged on the measured phase, not on a fixed frequency. The
fit starts from the moving average's residual, its phase from a complex demodulation (however far
the tempo drifts), and runs on about 40 samples per cycle; the final ``D`` uses every sample.

Stated accuracy, asserted in ``test/core/test_decomposition.py`` (a 0.59 m minimum-jerk path, or a
0.4 m one bowed sideways by 0.15 m, under a two-harmonic 40 mm pattern with 0.3 mm of noise, at
100 Hz; worst of 12 noise draws in brackets):

- 16 to 120 cycles, also 10 or 20 samples per period: discrete part within 0.5 mm of the path
  one period away from the ends (0.35 mm) and 1 mm at the ends (0.78 mm), gains within 2 % of 1
  (1.2 %);
- 3 to 4 cycles, the path moving its whole 0.59 m meanwhile: frequency within 0.2 % (0.05 %),
  discrete part within 2.5 mm (1.6 mm), gains within 2 % of 1 (0.7 %); from :data:`MIN_CYCLES`
  to 3 cycles within 4 mm (1.6 mm at 2.7 cycles, 2.6 mm for the bowed path at 2.8);
- a tempo rising and falling by 4 %: mean cycle within 1.5 mm of the pattern (0.66 mm; 33 mm
  when the periods are cut at a fixed frequency), tempo profile within 0.01 (0.004), frequency
  drift within 0.5 points of the true one (0.06); +-8 % measures as well.

Fewer than :data:`MIN_CYCLES` = 2.5 cycles (as counted on the refined frequency, which reads 2.46
for 2.5 true cycles) are refused: the mean cycle needs two full periods, and below that the
discrete part and the pattern are no longer told apart.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.interpolate import make_interp_spline
from scipy.optimize import minimize_scalar
from scipy.signal import oaconvolve, savgol_coeffs

from ccdmp_ros.core.errors import CCDMPError

__all__ = ["Decomposition", "decompose", "dominant_frequency", "moving_average", "average_period", "MIN_CYCLES"]

MIN_CYCLES = 2.5          # a periodic pattern must repeat at least this often in the demonstration
SEARCH_CYCLES = 1.5       # the spectrum is searched from here, so that too few cycles can be counted
REFINE_CYCLES = 2.2       # ... and refined on the moving average's residual from here
MIN_PEAK_SHARE = 0.15     # share of the band's power within +-2 bins of the peak
MAX_HARMONICS = 16        # harmonics of the mean cycle (fewer if the sampling rate cannot hold them)
GN_SAMPLES_PER_CYCLE = 40  # the phase, gains and mean cycle are fitted on this many samples per cycle
GN_ITERATIONS = 10
GN_TOLERANCE = 1e-4       # Gauss-Newton stops when no phase offset (cycles) or gain changes more
SMOOTHING_PERIODS = 0.75  # the discrete part's local cubic smoother spans this many periods ...
SMOOTHING_MIN = 31        # ... and at least this many samples
TEMPO_SAMPLES_PER_KNOT = 4  # the tempo profile's samples per knot spacing (the clock interpolates linearly)


def _detrend(y):
    n = y.shape[0]
    x = np.linspace(-1.0, 1.0, n)
    V = np.vander(x, 4)  # cubic trend: the discrete part's slow motion
    coef, *_ = np.linalg.lstsq(V, y, rcond=None)
    return y - V @ coef


def _periodogram(y, t, f):
    w = np.hanning(y.shape[0])[:, None]
    e = np.exp(-2j * np.pi * f * (t - t[0]))[:, None]
    return float(np.sum(np.abs(np.sum(w * y * e, axis=0)) ** 2))


SUBHARMONIC_SHARE = 0.2   # a subharmonic this strong (relative to the peak) is the fundamental
HARMONIC_TOLERANCE = 0.15  # a peak at m f (+-15 %, for the few-cycle f is coarse) is f's harmonic
PATTERN_PEAK_RATIO = 0.01  # a pattern's peak above the discrete motion's holds this much of its power


def _fundamental(power, freqs, k, fmin, bin_width):
    """
    Return the fundamental of the strongest peak ``k``.

    A pattern such as a figure eight puts as much power into its second harmonic as into its fundamental, and the
    pattern's period is the fundamental's. The lowest ``f_k / m`` (m = 2..4) holding a spectral peak of at least
    ``SUBHARMONIC_SHARE`` of the strongest is taken.
    """
    best = k
    for m in (2, 3, 4):
        fc = freqs[k] / m
        if fc < fmin:
            break
        win = np.flatnonzero((np.abs(freqs - fc) <= bin_width) & (freqs >= fmin))
        if win.size == 0:
            continue
        j = win[np.argmax(power[win])]
        is_peak = 0 < j < power.size - 1 and power[j] >= power[j - 1] and power[j] >= power[j + 1]
        if is_peak and power[j] >= SUBHARMONIC_SHARE * power[k]:
            best = j
    return best


def dominant_frequency(t: ArrayLike, y: ArrayLike, min_cycles: float = MIN_CYCLES,
                       max_frequency: float | None = None) -> float:
    """
    Dominant (fundamental) frequency (Hz) of an evenly sampled signal ``y`` (n, d), the power summed over dimensions.

    The spectrum is searched from ``SEARCH_CYCLES / T`` (below the minimum, so that a peak at
    ``min_cycles / T`` is not on the band's edge and too few cycles are counted, not missed) and
    the refined frequency must repeat at least ``min_cycles`` times in the demonstration:
    ``f T >= min_cycles``. A strongest peak below ``min_cycles / T`` is taken for the discrete
    motion's curvature (left by the cubic detrend) when a dominant peak above it is not one of its
    harmonics (:func:`_above_the_discrete_motion`).

    Raises :class:`CCDMPError` when no frequency stands out: less than ``MIN_PEAK_SHARE`` of the
    power in the band lies within two bins of the peak (noise or a non-periodic motion), or the
    peak repeats fewer than ``min_cycles`` times (too short a demonstration, or a reach).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        y = y[:, None]
    n = y.shape[0]
    T = t[-1] - t[0]
    dt = T / (n - 1)
    if n < 16:
        raise CCDMPError(f"periodic demonstration: {n} samples are too few to find a frequency")
    r = _detrend(y)
    if not np.any(np.abs(r) > 1e-12):
        raise CCDMPError("periodic demonstration: no dominant frequency (the residual motion is zero)")
    pad = 8
    nfft = int(2 ** np.ceil(np.log2(n * pad)))
    spec = np.abs(np.fft.rfft(r * np.hanning(n)[:, None], n=nfft, axis=0)) ** 2
    power = spec.sum(axis=1)
    freqs = np.fft.rfftfreq(nfft, dt)
    fsearch = min(SEARCH_CYCLES, min_cycles) / T
    fmax = 0.5 / dt if max_frequency is None else max_frequency
    band = (freqs >= fsearch) & (freqs <= fmax)
    if not np.any(band):
        raise CCDMPError("periodic demonstration: too short to contain two periods")
    idx = np.flatnonzero(band)
    k = idx[np.argmax(power[idx])]
    bin_width = 1.0 / T
    share = _peak_share(power, freqs, band, k, bin_width)
    if share < MIN_PEAK_SHARE:
        raise CCDMPError(f"periodic demonstration: no dominant frequency (the strongest, {freqs[k]:.3f} Hz, "
                         f"holds only {100 * share:.0f}% of the power)")
    if freqs[k] * T < min_cycles:
        # above the strongest peak's main lobe (+-2 bins of the Hann window)
        high = band & (freqs >= max(min_cycles / T, freqs[k] + 2.0 * bin_width))
        k = _above_the_discrete_motion(power, freqs, k, high, bin_width)
    k = _fundamental(power, freqs, k, min_cycles / T, bin_width)
    f0 = freqs[k]
    res = minimize_scalar(lambda f: -_periodogram(r, t, f), bounds=(max(f0 - bin_width, 0.5 * fsearch), f0 + bin_width),
                          method="bounded", options={"xatol": 1e-7 * max(f0, 1e-3)})
    f = _refine_on_residual(t, y, res.x)
    cycles = f * T
    if cycles < min_cycles:
        raise CCDMPError(f"periodic demonstration: no dominant frequency repeating often enough ({cycles:.2f} cycles "
                         f"of {f:.3g} Hz found in {T:.2f} s, at least {min_cycles:g} needed)")
    return float(f)


def _peak_share(power, freqs, band, k, bin_width):
    """Share of the band's power within two bins of the peak ``k``."""
    near = band & (np.abs(freqs - freqs[k]) <= 2.0 * bin_width)
    return power[near].sum() / max(power[band].sum(), 1e-300)


def _above_the_discrete_motion(power, freqs, k, high, bin_width):
    """
    Return the peak to take when the strongest, ``k``, repeats too few times.

    The strongest local maximum of the band ``high`` (enough cycles, above ``k``'s main lobe) if it dominates that band,
    holds at least ``PATTERN_PEAK_RATIO`` of ``k``'s power (not a sidelobe) and is not a harmonic (2 to 4 times) of
    ``k``, for then ``k`` is the discrete motion's curvature; else ``k`` (a pattern too short, or a reach), which is
    then refused.
    """
    j = np.flatnonzero(high[1:-1] & (power[1:-1] >= power[:-2]) & (power[1:-1] >= power[2:])) + 1
    if j.size == 0:
        return k
    j = j[np.argmax(power[j])]
    ratio = freqs[j] / freqs[k]
    harmonic = any(abs(ratio - m) <= HARMONIC_TOLERANCE * m for m in (2, 3, 4))
    if (harmonic or power[j] < PATTERN_PEAK_RATIO * power[k]
            or _peak_share(power, freqs, high, j, bin_width) < MIN_PEAK_SHARE):
        return k
    return j


def _refine_on_residual(t, y, f, passes=2):
    """
    Return the periodogram refined again on the moving average's residual (within half a bin).

    The cubic detrend leaves the discrete part's curvature in the signal, which pulls the peak of a
    few-cycle pattern towards low frequencies (by up to half a cycle in 3); one period's moving
    average removes it. Skipped below ``REFINE_CYCLES``, where the average's ends are most of it.
    """
    T = t[-1] - t[0]
    dt = T / (t.size - 1)
    if f * T < REFINE_CYCLES:
        return f
    for _ in range(passes):
        r = y - moving_average(y, 1.0 / (f * dt))
        f = minimize_scalar(lambda x: -_periodogram(r, t, x), bounds=(f - 0.5 / T, f + 0.5 / T), method="bounded",
                            options={"xatol": 1e-7 * f}).x
    return f


def _interpolant_integral(y, x):
    """
    Return ``int_0^x`` of the piecewise-linear interpolant of ``y`` (n, d) over the sample index.

    Evaluated at the (fractional) indices ``x`` (m,): (m, d).
    """
    n = y.shape[0]
    cum = np.concatenate([np.zeros((1, y.shape[1])), np.cumsum(0.5 * (y[1:] + y[:-1]), axis=0)])
    i = np.clip(np.floor(x).astype(np.intp), 0, n - 2)
    u = (x - i)[:, None]
    return cum[i] + u * y[i] + 0.5 * u * u * (y[i + 1] - y[i])


def _box_mean(y, a, b):
    """Mean of the interpolant of ``y`` over the indices ``[a, b]``: (d,)."""
    ends = _interpolant_integral(y, np.array([a, b], dtype=float))
    return (ends[1] - ends[0]) / (b - a)


def moving_average(y: ArrayLike, window: float) -> NDArray[np.float64]:
    """
    Centred moving average of ``y`` (n, d) over exactly one period of ``window`` samples (a real number, Sec. III-E).

    The average is the mean of the piecewise-linear interpolant over ``[k - P/2, k + P/2]``,
    ``P = window``, i.e. the convolution with the weights
    ``w_j = (1/P) int_{-P/2}^{P/2} hat(x - j) dx`` (``hat`` the unit triangle), evaluated in closed
    form as ``(I(k + P/2) - I(k - P/2)) / P``, ``I`` the interpolant's integral. For a period of an
    even or a fractional number of samples it still spans one period and cancels the periodic part.
    The ends are extended by one period of the signal itself (interpolated), shifted by the
    discrete motion over one period (``y(k - P) ~ y(k) - (mean of the next period - mean of this
    one)``), so that the average keeps cancelling the periodic part up to the ends and the discrete
    part keeps the demonstration's full length (the problem the paper notes for large windows).
    """
    y = np.asarray(y, dtype=float)
    if y.ndim == 1:
        return moving_average(y[:, None], window)[:, 0]
    P = float(window)
    n = y.shape[0]
    if not P >= 2.0:
        raise CCDMPError(f"moving average: the window must be at least 2 samples, got {window!r}")
    if 2.0 * P > n - 1:
        raise CCDMPError(f"moving average: a window of {P:.1f} samples needs at least "
                         f"{int(np.ceil(2.0 * P)) + 1} samples, got {n}")
    h = int(np.ceil(P / 2.0)) + 1
    d_head = _box_mean(y, P, 2.0 * P) - _box_mean(y, 0.0, P)
    d_tail = _box_mean(y, n - 1 - P, n - 1.0) - _box_mean(y, n - 1 - 2.0 * P, n - 1 - P)
    m = np.arange(1, h + 1, dtype=float)
    head = _interpolate(y, P - m[::-1]) - d_head
    tail = _interpolate(y, n - 1 - P + m) + d_tail
    ext = np.concatenate([head, y, tail])
    k = np.arange(n, dtype=float) + h
    return (_interpolant_integral(ext, k + P / 2.0) - _interpolant_integral(ext, k - P / 2.0)) / P


def _interpolate(y, x):
    """``y`` (n, d) linearly interpolated at the fractional indices ``x``."""
    idx = np.arange(y.shape[0], dtype=float)
    return np.stack([np.interp(x, idx, y[:, j]) for j in range(y.shape[1])], axis=1)


@dataclass(frozen=True)
class Decomposition:
    """
    Result of :func:`decompose`: the parts of a discrete-periodic demonstration.

    Attributes
    ----------
    frequency : float
        Mean pattern frequency (Hz): the measured cycles over the duration, ``phase[-1] / T``.
    window : float
        Samples per period at the mean frequency, ``1 / (frequency dt)`` (the moving average's
        window, :func:`moving_average`).
    discrete : ndarray (n, d)
        The discrete part (the leader).
    periodic : ndarray (n, d)
        The periodic residual, ``y - discrete``.
    phase : ndarray (n,)
        The measured pattern phase of every sample in cycles: monotone, 0 at the first sample, where
        the mean cycle's phase is 0.
    mean_cycle : ndarray (m, d)
        The mean cycle ``c`` at the phases ``k / m`` (``2 pi k / m`` rad), at unit gain.
    amplitude_progress, amplitude_gain : ndarray (p,)
        The amplitude profile: the pattern's gain at knots about one cycle apart (fitted by least
        squares with the mean cycle, i.e. the projection of the residual onto it, not its RMS),
        normalised to mean 1, over the demonstration's progress (0 at the start, 1 at the end).
    tempo_progress, tempo_gain : ndarray (q,)
        The tempo profile: the instantaneous pattern frequency ``dphase/dt`` over the mean
        frequency (1 for a constant tempo) at the progress ``tempo_progress`` (0 and 1 included).
    cycle_frequencies : ndarray (k,)
        The frequency of every full cycle of the measured phase (Hz).
    frequency_drift : float
        ``(max - min) / mean`` of ``cycle_frequencies``.

    """

    frequency: float
    window: float
    discrete: NDArray[np.float64]
    periodic: NDArray[np.float64]
    phase: NDArray[np.float64]
    mean_cycle: NDArray[np.float64]
    amplitude_progress: NDArray[np.float64]
    amplitude_gain: NDArray[np.float64]
    tempo_progress: NDArray[np.float64]
    tempo_gain: NDArray[np.float64]
    cycle_frequencies: NDArray[np.float64]
    frequency_drift: float


def average_period(t: ArrayLike, y: ArrayLike, frequency: float, samples: int | None = None,
                   phase: ArrayLike | None = None) -> NDArray[np.float64]:
    """
    Return the periods of ``y(t)`` (n, d) cut and averaged: one mean cycle (m, d).

    Period ``k`` covers the phases ``[k, k + 1)`` cycles: the phase is ``frequency (t - t0)``, or
    the measured ``phase`` (n,) in cycles (:attr:`Decomposition.phase`) when given, so that a
    drifting tempo does not blur the mean cycle. Each full period is sampled at the phases ``j / m``
    by linear interpolation (so any sampling rate works) and the periods are averaged. ``m``
    defaults to the number of samples per period (at least 32).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    if phase is None:
        cycles = frequency * (t - t[0])
    else:
        cycles = np.asarray(phase, dtype=float)
        if cycles.shape != t.shape or not np.all(np.diff(cycles) > 0):
            raise CCDMPError(f"periodic demonstration: the phase must be increasing, one value per sample ({t.size})")
        cycles = cycles - cycles[0]
    n_periods = int(np.floor(cycles[-1] + 1e-9))
    if n_periods < 2:
        raise CCDMPError(f"periodic demonstration: only {n_periods} full period(s) at {frequency:.3f} Hz")
    m = samples or max(32, int(round((t.size - 1) / cycles[-1])))
    phases = (np.arange(n_periods)[:, None] + np.arange(m)[None, :] / m).ravel()
    cut = np.stack([np.interp(phases, cycles, y[:, j]) for j in range(y.shape[1])], axis=1)
    return cut.reshape(n_periods, m, y.shape[1]).mean(axis=0)


# --- the pattern model y = D + g c(phi) ------------------------------------------------------------

def _harmonics(phase, n_harmonics, derivative=False):
    """
    Fourier design (n, 2H) of the mean cycle.

    ``c(phi) = sum_h a_h cos(2 pi h phi) + b_h sin(2 pi h phi)`` (no constant: the pattern's mean belongs to the
    discrete part), or its derivative ``dc/dphi``.
    """
    w = 2.0 * np.pi * np.arange(1, n_harmonics + 1)
    arg = np.asarray(phase, dtype=float)[:, None] * w
    if derivative:
        return np.hstack([-w * np.sin(arg), w * np.cos(arg)])
    return np.hstack([np.cos(arg), np.sin(arg)])


def _rotate(coef, shift):
    """Fourier coefficients (2H, d) of ``c(phi + shift)``: the phase origin moves, not the cycle."""
    H = coef.shape[0] // 2
    arg = 2.0 * np.pi * np.arange(1, H + 1)[:, None] * shift
    a, b = coef[:H], coef[H:]
    return np.vstack([a * np.cos(arg) + b * np.sin(arg), b * np.cos(arg) - a * np.sin(arg)])


def _hat_basis(x, knots):
    """
    Return piecewise-linear interpolation through values at ``knots`` (K >= 2) as a matrix (n, K).

    It extrapolates linearly beyond the first and last knot.
    """
    K = knots.size
    B = np.stack([np.interp(x, knots, np.eye(K)[k]) for k in range(K)], axis=1)
    for end, inner, sel in ((0, 1, x < knots[0]), (K - 1, K - 2, x > knots[-1])):
        u = (x[sel] - knots[end]) / (knots[end] - knots[inner])
        B[sel, end] = 1.0 + u
        B[sel, inner] = -u
    return B


def _spline_basis(x, knots, derivative=False):
    """
    Return cubic spline interpolation through values at ``knots`` as a matrix (n, K).

    Or its time derivative; for few knots the degree is lower.
    """
    spline = make_interp_spline(knots, np.eye(knots.size), k=min(3, knots.size - 1))
    return (spline.derivative() if derivative else spline)(x)


def _smoother(samples_per_period):
    """
    Return the discrete part's smoother ``S``.

    A local cubic (Savitzky-Golay) fit over about ``SMOOTHING_PERIODS`` periods (unbiased for a cubic path, unlike a
    box), evaluated on the fitted polynomial over the first and last window at the ends.
    """
    def smooth(x):
        n = x.shape[0]
        L = int(max(SMOOTHING_PERIODS * samples_per_period, SMOOTHING_MIN)) | 1
        L = min(L, n - 1 + n % 2)
        h = L // 2
        kernel = savgol_coeffs(L, 3).reshape((L,) + (1,) * (x.ndim - 1))
        V = np.vander(np.arange(L, dtype=float) - h, 4)
        hat = V @ np.linalg.pinv(V)
        head = np.tensordot(hat[:h], x[:L], axes=(1, 0))
        tail = np.tensordot(hat[L - h:], x[n - L:], axes=(1, 0))
        return np.concatenate([head, oaconvolve(x, kernel, mode="valid", axes=0), tail])
    return smooth


class _Design:
    """
    A pattern linear in its parameters.

    Per-dimension columns ``A`` (n, m), with their own coefficients in every dimension (the mean cycle's), and shared
    columns ``V`` (n, d, k), with one coefficient for all dimensions (the gains' and phase offsets'). Parameters are
    ordered ``theta`` (m, d) dimension by dimension, then the k shared ones.
    """

    def __init__(self, A, V=None):
        self.A = A
        self.V = V

    def smoothed(self, smooth):
        """``S W``: every column smoothed."""
        if self.V is None:
            return _Design(smooth(self.A))
        n, d, k = self.V.shape
        return _Design(smooth(self.A), smooth(self.V.reshape(n, d * k)).reshape(n, d, k))

    def dot(self, p, d):
        """``W p``: the pattern (n, d)."""
        m = self.A.shape[1]
        out = self.A @ p[:m * d].reshape(d, m).T
        return out if self.V is None else out + self.V @ p[m * d:]

    def tdot(self, x):
        """``W^T x`` for ``x`` (n, d)."""
        theta = (self.A.T @ x).T.ravel()
        return theta if self.V is None else np.r_[theta, self.V.reshape(-1, self.V.shape[2]).T @ x.ravel()]

    def gram(self, other, d):
        """``self^T other`` over the parameters of ``d`` dimensions."""
        AA = np.kron(np.eye(d), self.A.T @ other.A)
        if self.V is None:
            return AA
        k = self.V.shape[2]
        AV = np.vstack([self.A.T @ other.V[:, j, :] for j in range(d)])
        VA = np.hstack([self.V[:, j, :].T @ other.A for j in range(d)])
        return np.block([[AA, AV], [VA, self.V.reshape(-1, k).T @ other.V.reshape(-1, k)]])


def _profile_discrete(y, W, smooth):
    """
    Return the discrete part and the pattern's parameters for a pattern linear in its parameters.

    With the pattern ``W p`` (a :class:`_Design`) and ``D = S(y - W p)``, ``p`` the least-squares
    fit of ``y - D``, ``D`` is the fixed point ``D = S(y - M(y - D))``, ``M`` the projection onto
    ``W``, solved in closed form (Woodbury, ``U = S W``):
    ``D = b + U (W^T (W - U))^-1 W^T b``, ``b = S((I - M) y)``.
    Returns ``D`` (n, d) and ``p``.
    """
    d = y.shape[1]
    WtW = W.gram(W, d)
    b = smooth(y - W.dot(np.linalg.solve(WtW, W.tdot(y)), d))
    U = W.smoothed(smooth)
    D = b + U.dot(np.linalg.solve(WtW - W.gram(U, d), W.tdot(b)), d)
    return D, np.linalg.solve(WtW, W.tdot(y - D))


class _Model:
    """The fitted pattern: knots (s), gains and phase offsets (cycles) there, Fourier coefficients."""

    def __init__(self, f0, knots, gains, offsets, coef):
        self.f0, self.knots, self.gains, self.offsets, self.coef = f0, knots, gains, offsets, coef

    def phase(self, tt):
        return self.f0 * tt + _spline_basis(tt, self.knots) @ self.offsets

    def gain(self, tt):
        return _hat_basis(tt, self.knots) @ self.gains


def _gauss_newton_step(tt, y, model, smooth, Lam, Mu):
    """
    One Gauss-Newton step on gains, phase offsets and mean cycle, ``D`` profiled out.

    Linearised: ``y - D = g c(phi) + sum_k dg_k Lambda_k c + g sum_k dphi_k Mu_k c'``, with
    ``Lambda`` (n, K) the gains' and ``Mu`` (n, K) the offsets' interpolation bases. The first
    knot's gain and offset are held: scaling all gains or shifting all offsets is the same as
    scaling or rotating the mean cycle. Returns the largest change of an offset (cycles) or a gain.
    """
    d = y.shape[1]
    H = model.coef.shape[0] // 2
    phase, g = model.f0 * tt + Mu @ model.offsets, Lam @ model.gains
    A = _harmonics(phase, H)
    c, dc = A @ model.coef, _harmonics(phase, H, derivative=True) @ model.coef
    V = np.concatenate([Lam[:, None, 1:] * c[:, :, None],
                        (g[:, None] * Mu[:, 1:])[:, None, :] * dc[:, :, None]], axis=2)
    _, p = _profile_discrete(y, _Design(g[:, None] * A, V), smooth)
    K, m = model.knots.size, 2 * H * d
    dg, dphi = np.r_[0.0, p[m:m + K - 1]], np.clip(np.r_[0.0, p[m + K - 1:]], -0.25, 0.25)
    model.coef = p[:m].reshape(d, 2 * H).T
    model.gains = model.gains + dg
    model.offsets = model.offsets + dphi
    # the gauge: mean gain 1, phase 0 at the first sample
    scale = model.gains.mean()
    model.gains, model.coef = model.gains / scale, model.coef * scale
    shift = float(Mu[0] @ model.offsets)
    model.offsets, model.coef = model.offsets - shift, _rotate(model.coef, shift)
    return max(np.abs(dphi).max(), np.abs(dg).max())


def _fit_pattern(tt, y, f0, n_harmonics):
    """
    Fit the pattern model (module docstring) on ``GN_SAMPLES_PER_CYCLE`` samples per cycle.

    One knot per cycle less one (so that 3 cycles keep a linear gain and a constant tempo),
    at least 2, spread evenly. It starts from the moving average's residual, with the phase of its
    complex demodulation at ``f0`` and unit gains.
    """
    T = tt[-1]
    P = 1.0 / (f0 * tt[1])
    q = max(1, int(P // GN_SAMPLES_PER_CYCLE))
    ts, ys = tt[::q], y[::q]
    K = max(2, int(round(f0 * T)) - 1)
    knots = (np.arange(K) + 0.5) * T / K
    Lam, Mu = _hat_basis(ts, knots), _spline_basis(ts, knots)
    residual = ys - moving_average(ys, P / q)
    offsets = _demodulated_offsets(ts, residual, f0, P / q, Mu)
    coef, *_ = np.linalg.lstsq(_harmonics(f0 * ts + Mu @ offsets, n_harmonics), residual, rcond=None)
    model = _Model(f0, knots, np.ones(K), offsets, coef)
    smooth = _smoother(P / q)
    for _ in range(GN_ITERATIONS):
        if _gauss_newton_step(ts, ys, model, smooth, Lam, Mu) < GN_TOLERANCE:
            break
    return model


def _demodulated_offsets(tt, residual, f0, P, Mu):
    """
    Phase offsets (cycles) at the knots (basis ``Mu``) from complex demodulation at ``f0``.

    ``z_j(t) = MA(r_j(t) e^{-2 pi i f0 t})`` over one period keeps the residual's fundamental,
    ``(A_j / 2) e^{i (alpha_j + 2 pi delta(t))}``, and cancels its harmonics; the dimensions are
    combined along their principal complex direction and ``delta = unwrap(arg z) / (2 pi)``,
    however far the tempo drifts (Gauss-Newton alone converges only within about 0.15 cycles).
    """
    d = residual.shape[1]
    e = np.exp(-2j * np.pi * f0 * tt)[:, None] * residual
    zs = moving_average(np.hstack([e.real, e.imag]), P)
    z = zs[:, :d] + 1j * zs[:, d:]
    direction = np.linalg.svd(z, full_matrices=False)[2][0]
    delta = np.unwrap(np.angle(z @ np.conj(direction))) / (2.0 * np.pi)
    offsets, *_ = np.linalg.lstsq(Mu, delta, rcond=None)
    return offsets - Mu[0] @ offsets


def _tempo(tt, model, phase):
    """Per-cycle frequencies of the measured phase and the tempo profile (see :class:`Decomposition`)."""
    T = tt[-1]
    f_mean = phase[-1] / T
    bounds = np.interp(np.arange(int(np.floor(phase[-1] + 1e-9)) + 1), phase, tt)
    cycle_f = 1.0 / np.diff(bounds)
    at = np.linspace(0.0, T, TEMPO_SAMPLES_PER_KNOT * model.knots.size + 1)
    rate = model.f0 + _spline_basis(at, model.knots, derivative=True) @ model.offsets
    return {"cycle_frequencies": cycle_f, "frequency_drift": float(np.ptp(cycle_f) / cycle_f.mean()),
            "tempo_progress": at / T, "tempo_gain": np.clip(rate / f_mean, 1e-3, None)}


def decompose(t: ArrayLike, y: ArrayLike) -> Decomposition:
    """
    Split an evenly sampled discrete-periodic trajectory ``y(t)`` (n, d) into a discrete and a periodic part.

    With the pattern's phase, amplitude and tempo profiles (module docstring, Sec. III-E, IV-B):
    a :class:`Decomposition`.
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    tt = t - t[0]
    T = tt[-1]
    dt = T / (t.size - 1)
    f0 = dominant_frequency(t, y)
    H = max(1, min(MAX_HARMONICS, int((1.0 / (f0 * dt) - 1) // 2)))
    try:
        model = _fit_pattern(tt, y, f0, H)
        phase = model.phase(tt)
        phase -= phase[0]  # 0 up to rounding already (the gauge)
        W = _Design(model.gain(tt)[:, None] * _harmonics(phase, H))
        discrete, p = _profile_discrete(y, W, _smoother(1.0 / (f0 * dt)))
    except np.linalg.LinAlgError as exc:
        raise CCDMPError("periodic demonstration: the pattern cannot be told apart from the discrete motion") from exc
    if np.any(np.diff(phase) <= 0):
        at = tt[1:][np.diff(phase) <= 0][0]
        raise CCDMPError(f"periodic demonstration: the pattern's phase runs backwards at {at:.2f} s "
                         f"(no steady pattern)")
    coef = p.reshape(y.shape[1], 2 * H).T
    f = phase[-1] / T
    m = max(32, int(round(1.0 / (f * dt))))
    return Decomposition(frequency=float(f), window=float(1.0 / (f * dt)), discrete=discrete, periodic=y - discrete,
                         phase=phase, mean_cycle=_harmonics(np.arange(m) / m, H) @ coef,
                         amplitude_progress=model.knots / T, amplitude_gain=np.clip(model.gains, 1e-3, None),
                         **_tempo(tt, model, phase))
