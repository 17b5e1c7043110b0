"""Decomposition of a discrete-periodic demonstration (Sec. III-E, IV-B, Fig. 3).

A wiping demonstration is one global trajectory: a discrete motion of the anchor (the arm) with a
periodic pattern on top (the hand). Following the paper, the dominant frequency ``f`` of the
movement gives the moving-average window (one period, which removes the periodic part and all its
harmonics exactly), the moving average is the discrete part, and the residual is the periodic part.

The frequency is estimated far more finely than one FFT bin (``1/T``): the coarse peak of a
zero-padded, Hann-windowed spectrum is refined by maximising the windowed periodogram itself
(a continuous function of frequency) within one bin. A phase error of ``df * T`` cycles at the end
of the demonstration is what a bin-accurate estimate would cost.
"""
import numpy as np
from scipy.ndimage import uniform_filter1d
from scipy.optimize import minimize_scalar

from ccdmp_ros.errors import CCDMPError

MIN_CYCLES = 3.0          # a periodic pattern must repeat at least this often in the demonstration
MIN_PEAK_SHARE = 0.15     # share of the band's power within +-2 bins of the peak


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


def _fundamental(power, freqs, k, fmin, bin_width):
    """The fundamental of the strongest peak ``k``: a pattern such as a figure eight puts as much
    power into its second harmonic as into its fundamental, and the pattern's period is the
    fundamental's. The lowest ``f_k / m`` (m = 2..4) holding a spectral peak of at least
    ``SUBHARMONIC_SHARE`` of the strongest is taken."""
    best = k
    for m in (2, 3, 4):
        fc = freqs[k] / m
        if fc < fmin:
            break
        win = np.flatnonzero(np.abs(freqs - fc) <= bin_width)
        if win.size == 0:
            continue
        j = win[np.argmax(power[win])]
        is_peak = 0 < j < power.size - 1 and power[j] >= power[j - 1] and power[j] >= power[j + 1]
        if is_peak and power[j] >= SUBHARMONIC_SHARE * power[k]:
            best = j
    return best


def dominant_frequency(t, y, min_cycles=MIN_CYCLES, max_frequency=None):
    """Dominant (fundamental) frequency (Hz) of an evenly sampled signal ``y`` (n, d), the power
    summed over dimensions.

    Raises :class:`CCDMPError` when no frequency stands out: less than ``MIN_PEAK_SHARE`` of the
    power above ``min_cycles / T`` lies within two bins of the peak (noise or a non-periodic motion).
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
    fmin = min_cycles / T
    fmax = 0.5 / dt if max_frequency is None else max_frequency
    band = (freqs >= fmin) & (freqs <= fmax)
    if not np.any(band):
        raise CCDMPError("periodic demonstration: too short to contain two periods")
    idx = np.flatnonzero(band)
    k = idx[np.argmax(power[idx])]
    bin_width = 1.0 / T
    near = band & (np.abs(freqs - freqs[k]) <= 2.0 * bin_width)
    share = power[near].sum() / max(power[idx].sum(), 1e-300)
    if share < MIN_PEAK_SHARE:
        raise CCDMPError(f"periodic demonstration: no dominant frequency (the strongest, {freqs[k]:.3f} Hz, "
                         f"holds only {100 * share:.0f}% of the power)")
    k = _fundamental(power, freqs, k, fmin, bin_width)
    f0 = freqs[k]
    res = minimize_scalar(lambda f: -_periodogram(r, t, f), bounds=(max(f0 - bin_width, 0.5 * fmin), f0 + bin_width),
                          method="bounded", options={"xatol": 1e-7 * max(f0, 1e-3)})
    if res.x < fmin:
        raise CCDMPError(f"periodic demonstration: no dominant frequency above {fmin:.3f} Hz "
                         f"({min_cycles:g} cycles in {T:.2f} s)")
    return float(res.x)


def moving_average(y, window):
    """Centred moving average of ``y`` (n, d) over ``window`` samples (odd, one period).

    The ends are extended by one period of the signal itself, shifted by the discrete motion over
    one period (``y[k - w] ~ y[k] - (mean of the next period - mean of this one)``), so that the
    average keeps cancelling the periodic part up to the ends and the discrete part keeps the
    demonstration's full length (the problem the paper notes for large windows).
    """
    window = int(window) | 1
    h = window // 2
    n = y.shape[0]
    if 2 * window > n:
        raise CCDMPError(f"moving average: window of {window} samples needs at least {2 * window} samples, got {n}")
    w = window
    d_head = y[w:2 * w].mean(axis=0) - y[:w].mean(axis=0)
    d_tail = y[n - w:].mean(axis=0) - y[n - 2 * w:n - w].mean(axis=0)
    head = y[w - h:w] - d_head
    tail = y[n - w:n - w + h] + d_tail
    ext = np.concatenate([head, y, tail])
    return uniform_filter1d(ext, window, axis=0, mode="nearest")[h:h + n]


class Decomposition:
    """Result of :func:`decompose`: the parts of a discrete-periodic demonstration.

    Attributes
    ----------
    frequency : float
        Dominant frequency (Hz).
    window : int
        Moving-average window (samples).
    discrete : ndarray (n, d)
        The discrete part (the leader).
    periodic : ndarray (n, d)
        The periodic residual.
    mean_cycle : ndarray (m, d)
        The residual's periods cut and averaged (:func:`average_period`), at phases
        ``2 pi k / m``, normalised by the amplitude profile.
    amplitude_progress, amplitude_gain : ndarray (p,)
        The amplitude profile: each period's RMS over the mean RMS, at the period's centre,
        as a function of the demonstration's progress (0 at the start, 1 at the end).
    """

    def __init__(self, **kw):
        self.__dict__.update(kw)


def average_period(t, y, frequency, samples=None):
    """The periods of ``y(t)`` (n, d) at ``frequency`` cut and averaged: one mean cycle (m, d).

    Period ``k`` covers phases ``[k, k + 1)`` cycles from ``t[0]``; each full period is sampled at
    the phases ``j / m`` by linear interpolation (so any sampling rate works) and the periods are
    averaged. ``m`` defaults to the number of samples per period (at least 32).
    """
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    cycles = frequency * (t - t[0])
    n_periods = int(np.floor(cycles[-1] + 1e-9))
    if n_periods < 2:
        raise CCDMPError(f"periodic demonstration: only {n_periods} full period(s) at {frequency:.3f} Hz")
    m = samples or max(32, int(round((t.size - 1) / cycles[-1])))
    phases = (np.arange(n_periods)[:, None] + np.arange(m)[None, :] / m).ravel()
    cut = np.stack([np.interp(phases, cycles, y[:, j]) for j in range(y.shape[1])], axis=1)
    return cut.reshape(n_periods, m, y.shape[1]).mean(axis=0)


def amplitude_profile(t, periodic, frequency):
    """Each full period's RMS over the mean RMS, at the period's centre (progress 0..1)."""
    T = t[-1] - t[0]
    cycles = frequency * (t - t[0])
    n_periods = int(np.floor(cycles[-1] + 1e-9))
    rms = np.array([np.sqrt(np.mean(np.sum(periodic[(cycles >= k) & (cycles < k + 1)] ** 2, axis=1)))
                    for k in range(n_periods)])
    gain = np.clip(rms / max(rms.mean(), 1e-300), 1e-3, None)
    return (np.arange(n_periods) + 0.5) / frequency / T, gain


def decompose(t, y):
    """Split an evenly sampled discrete-periodic trajectory ``y(t)`` (n, d), see the module docstring."""
    t = np.asarray(t, dtype=float)
    y = np.asarray(y, dtype=float)
    f = dominant_frequency(t, y)
    dt = (t[-1] - t[0]) / (t.size - 1)
    window = max(3, int(round(1.0 / (f * dt))) | 1)
    discrete = moving_average(y, window)
    periodic = y - discrete
    centres, gain = amplitude_profile(t, periodic, f)
    # periods cut and averaged, each normalised by its amplitude
    g_t = np.interp((t - t[0]) / (t[-1] - t[0]), centres, gain)
    mean_cycle = average_period(t, periodic / g_t[:, None], f)
    return Decomposition(frequency=f, window=window, discrete=discrete, periodic=periodic,
                         mean_cycle=mean_cycle, amplitude_progress=centres, amplitude_gain=gain)
