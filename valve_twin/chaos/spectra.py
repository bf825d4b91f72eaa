"""Spectra of a sampled signal: Welch PSD, dominant frequency, band powers, online buffer.

Pure module (numpy, scipy.signal). Frequencies in Hz; the signal in its own unit (the
valve's lift x [m]); PSD in unit^2/Hz.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
from scipy import signal

PEAK_HALF_WIDTH_BINS = 2
"""Bins either side of the peak counted as the peak's power (Hann main lobe: +-2 bins)."""


@dataclasses.dataclass(frozen=True)
class SpectrumSummary:
    """dominant_hz: frequency of the largest PSD peak (parabolic interpolation);
    peak_fraction: share of the (non-DC) power within +-2 bins of it (1 = a pure tone,
    ~5/n_bins = broadband); bands: share of the power per named band; rms: of the
    detrended signal [signal unit]."""

    dominant_hz: float
    peak_fraction: float
    bands: dict[str, float]
    rms: float


@functools.lru_cache(maxsize=64)
def _hann(n: int) -> tuple[np.ndarray, float]:
    """The periodic Hann window of n samples (scipy's 'hann') and the sum of its squares."""
    w = signal.get_window('hann', n)
    w.setflags(write=False)
    return w, float(np.sum(w * w))


def welch_psd(x, rate_hz: float, *, segment: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Welch PSD of x (Hann, 50 % overlap, mean removed per segment): (f [Hz], psd).

    The same estimate as `scipy.signal.welch(x, fs, 'hann', nperseg, detrend='constant',
    scaling='density')`, to rounding, without its per-call set-up (the monitor takes two
    spectra every 5 ms of sim time)."""
    x = np.asarray(x, dtype=np.float64)
    if x.size < 8:
        raise ValueError(f'need at least 8 samples for a spectrum, got {x.size}')
    if not rate_hz > 0:
        raise ValueError(f'rate_hz = {rate_hz} must be positive')
    n = min(int(segment), x.size)
    step = n - n // 2
    count = (x.size - n // 2) // step
    segs = np.lib.stride_tricks.sliding_window_view(x, n)[::step][:count]
    win, power = _hann(n)
    spec = np.fft.rfft((segs - segs.mean(axis=1, keepdims=True)) * win, axis=1)
    psd = (spec.real ** 2 + spec.imag ** 2).mean(axis=0) / (rate_hz * power)
    psd[1:-1 if n % 2 == 0 else None] *= 2.0          # one-sided: all but DC (and Nyquist)
    return np.fft.rfftfreq(n, 1.0 / rate_hz), psd


def dominant_frequency(freqs: np.ndarray, psd: np.ndarray, *, f_min: float = 0.0) -> float:
    """Frequency of the largest PSD value above f_min [Hz] (and above DC), refined by a
    parabola through the log PSD of the peak and its neighbours."""
    sel = np.flatnonzero(freqs > max(f_min, 0.0))
    if sel.size == 0 or not np.any(psd[sel] > 0):
        return float('nan')
    i = sel[np.argmax(psd[sel])]
    if 0 < i < freqs.size - 1 and np.all(psd[i - 1:i + 2] > 0) \
            and psd[i] >= psd[i - 1] and psd[i] >= psd[i + 1]:
        a, b, c = np.log(psd[i - 1:i + 2])
        denom = a - 2.0 * b + c
        shift = min(max(0.5 * (a - c) / denom, -0.5), 0.5) if denom < 0 else 0.0
        return float(freqs[i] + shift * (freqs[1] - freqs[0]))
    return float(freqs[i])


def summarize(x, rate_hz: float, *, bands: dict[str, tuple[float, float]] | None = None,
              segment: int = 1024, f_min: float = 0.0) -> SpectrumSummary:
    """Dominant frequency, peak concentration, band shares and RMS of a signal.

    With f_min > 0 only the power above f_min counts (the peak is searched there, and the
    shares are of that power): a slow forced motion does not dilute a fast oscillation.
    """
    x = np.asarray(x, dtype=np.float64)
    freqs, psd = welch_psd(x, rate_hz, segment=segment)
    first = max(int(np.searchsorted(freqs, max(f_min, 0.0), side='right')), 1)
    power = psd[first:].sum()
    rms = float(np.std(x))
    if power <= 0.0 or not np.isfinite(power):
        return SpectrumSummary(float('nan'), 0.0, {k: 0.0 for k in bands or {}}, rms)
    f0 = dominant_frequency(freqs, psd, f_min=f_min)
    i = int(np.argmin(np.abs(freqs - f0)))
    lo, hi = max(i - PEAK_HALF_WIDTH_BINS, first), i + PEAK_HALF_WIDTH_BINS + 1
    shares = {name: float(psd[(freqs >= a) & (freqs < b)].sum() / power)
              for name, (a, b) in (bands or {}).items()}
    return SpectrumSummary(f0, float(psd[lo:hi].sum() / power), shares, rms)


class SlidingSpectrum:
    """The last `length` samples of a stream, and their spectrum on demand (online use).

    push(samples) appends (a ring buffer, O(len) per push); summary() analyses the buffer
    once it holds `length` samples (None before).
    """

    def __init__(self, rate_hz: float, length: int, *, segment: int = 1024,
                 bands: dict[str, tuple[float, float]] | None = None) -> None:
        if length < 8:
            raise ValueError(f'length = {length} samples is too short for a spectrum')
        self.rate_hz = float(rate_hz)
        self.length = int(length)
        self.segment = min(int(segment), self.length)
        self.bands = dict(bands or {})
        self._buf = np.zeros(self.length)
        self._count = 0

    @property
    def full(self) -> bool:
        return self._count >= self.length

    def push(self, samples) -> None:
        samples = np.asarray(samples, dtype=np.float64).ravel()[-self.length:]
        k = samples.size
        self._buf = np.roll(self._buf, -k)
        self._buf[-k:] = samples
        self._count += k

    def values(self) -> np.ndarray:
        return self._buf[-min(self._count, self.length):].copy()

    def summary(self) -> SpectrumSummary | None:
        if not self.full:
            return None
        return summarize(self._buf, self.rate_hz, bands=self.bands, segment=self.segment)
