"""The chatter alarm: sustained oscillation with impacts or a tonal spectrum, debounced.

Pure module (numpy; time passed in). Fed with the streamed lift x(t), it evaluates every
`hop` the last `window` of samples:

- amplitude: peak-to-peak of x over the window, high-passed at `highpass_hz` (a valve
  that follows a slow dyno profile does not chatter), as a fraction of the stroke;
- sustain: peak-to-peak of the window's second half over its first half (a decaying
  start-up chattering sequence falls below `sustain_ratio`, sustained chatter does not);
- impacts per second at the stops (`ImpactCounter`, Schmitt trigger);
- spectral concentration of the window (the tonal test), and the dominant frequency,
  concentration and band shares of x over the longer `spectrum_window` (reported).

A window chatters when amplitude >= amplitude_on (amplitude_off once the alarm is up),
the oscillation is sustained, and there are impacts (impact_rate_on) or a tonal spectrum
(peak_fraction_on). The alarm rises after `set_windows` consecutive chattering windows
and clears after `clear_windows` quiet ones. The type label (periodic / chaotic) comes
from finite-time largest exponents fed in with `push_exponent` (see `online_ftle`); SALI
is reported but never decides anything (docs/indicators.md).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

from valve_twin.chaos.spectra import SpectrumSummary, summarize
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.impacts import ImpactCounter

BANDS_HZ = {'heavy_poppet': (400.0, 1200.0), 'pretension': (2100.0, 2900.0)}
"""The paper's chatter bands (Sec. 3C): heavy poppets and pretensioned springs."""

GAP_SAMPLES = 3
"""A jump of more than this many sample periods is a gap in the stream."""

LABEL_NONE, LABEL_UNKNOWN, LABEL_PERIODIC, LABEL_CHAOTIC = 'none', 'unknown', 'periodic', \
    'chaotic'


@dataclasses.dataclass(frozen=True)
class WindowFeatures:
    """Features of one analysis window ending at t [s]."""

    t: float
    amplitude: float          # peak-to-peak / stroke
    sustain: float            # p2p(second half) / p2p(first half)
    impacts_per_s: float
    dominant_hz: float        # of the spectrum over spectrum_window
    peak_fraction: float      # power share of its peak
    window_peak_fraction: float   # the same over the analysis window (the tonal test)
    bands: dict[str, float]
    chattering: bool


@dataclasses.dataclass(frozen=True)
class AlarmEvent:
    """The alarm switched to `active` at sim time t [s] (the end of the deciding window)."""

    t: float
    active: bool
    label: str


class ChatterDetector:
    """Streaming chatter detector for a valve with stops x_1 < x_2 [m]."""

    def __init__(self, config: MonitorConfig, x_1: float, x_2: float, rate_hz: float):
        if not (rate_hz > 0 and np.isfinite(rate_hz)):
            raise ValueError(f'rate_hz = {rate_hz} must be positive and finite')
        self.config = config
        self.x_1, self.x_2 = float(x_1), float(x_2)
        self.stroke = self.x_2 - self.x_1
        self.rate_hz = float(rate_hz)
        self.impacts = ImpactCounter(x_1, x_2, config.contact_band, config.release_band)
        nyquist = 0.5 * self.rate_hz
        self._sos = (signal.butter(2, config.highpass_hz / nyquist, btype='highpass',
                                   output='sos') if config.highpass_hz < 0.9 * nyquist
                     else None)
        self._keep = max(config.window, config.spectrum_window) + 2.0 * config.hop
        self._t = np.empty(0)
        self._x = np.empty(0)
        self._xh = np.empty(0)                      # x high-passed (streaming)
        self._zi = None
        self._impact_times = np.empty(0)
        self._next_eval: float | None = None
        self._streak_on = 0
        self._streak_off = 0
        self._chaos_streak = 0
        self.active = False
        self.label = LABEL_NONE
        self.last: WindowFeatures | None = None
        self.exponent: float = float('nan')          # finite-time lambda_1 [1/s]
        self.exponent_per_cycle: float = float('nan')
        self.sali: float = float('nan')
        self.events: list[AlarmEvent] = []

    # -- input ------------------------------------------------------------------------
    def push(self, t, x) -> list[AlarmEvent]:
        """Feed samples (t [s] increasing, x [m]); returns the alarm changes they caused."""
        t = np.asarray(t, dtype=np.float64)
        x = np.asarray(x, dtype=np.float64)
        if t.shape != x.shape or t.ndim != 1:
            raise ValueError(f't and x must be 1-D arrays of one length, got {t.shape}, '
                             f'{x.shape}')
        ok = np.isfinite(t) & np.isfinite(x)
        t, x = t[ok], x[ok]
        if self._t.size and t.size:
            newer = t > self._t[-1]
            t, x = t[newer], x[newer]
        if not t.size:
            return []
        hits = self.impacts.push(t, x)
        self._impact_times = np.concatenate([self._impact_times, hits])
        self._t = np.concatenate([self._t, t])
        self._x = np.concatenate([self._x, x])
        self._xh = np.concatenate([self._xh, self._highpass_segments(t, x)])
        if self._next_eval is None:
            self._next_eval = self._t[0] + self.config.window
        changes = []
        while self._next_eval is not None and self._t[-1] >= self._next_eval - 1e-12:
            event = self._evaluate(self._next_eval)
            if event is not None:
                changes.append(event)
            self._next_eval += self.config.hop
        cut = self._t[-1] - self._keep
        keep = self._t >= cut
        self._t, self._x, self._xh = self._t[keep], self._x[keep], self._xh[keep]
        self._impact_times = self._impact_times[self._impact_times >= cut]
        self.events.extend(changes)
        return changes

    def push_exponent(self, lambda_1: float, period: float, sali: float = float('nan')):
        """A finite-time largest exponent [1/s] over a window of dominant period [s]."""
        self.exponent = float(lambda_1)
        self.sali = float(sali)
        self.exponent_per_cycle = float(lambda_1 * period)
        if self.exponent_per_cycle > self.config.chaos_per_cycle:
            self._chaos_streak += 1
        else:
            self._chaos_streak = 0
        self._update_label()

    def _update_label(self) -> None:
        if not self.active:
            self.label = LABEL_NONE
        elif np.isnan(self.exponent_per_cycle):
            self.label = LABEL_UNKNOWN
        else:
            self.label = (LABEL_CHAOTIC if self._chaos_streak >= self.config.chaos_windows
                          else LABEL_PERIODIC)

    # -- evaluation -------------------------------------------------------------------
    def features(self, t_end: float) -> WindowFeatures | None:
        """Features of the window ending at t_end (None without enough samples)."""
        cfg = self.config
        sel = (self._t > t_end - cfg.window) & (self._t <= t_end + 1e-12)
        x = self._xh[sel]
        if x.size < 8:
            return None
        half = x.size // 2
        p2p = float(np.ptp(x))
        first, second = float(np.ptp(x[:half])), float(np.ptp(x[half:]))
        sustain = second / first if first > 0 else (1.0 if second == 0 else np.inf)
        n_imp = np.count_nonzero((self._impact_times > t_end - cfg.window)
                                 & (self._impact_times <= t_end))
        amplitude = p2p / self.stroke
        threshold = cfg.amplitude_off if self.active else cfg.amplitude_on
        rate = n_imp / cfg.window
        if amplitude >= cfg.amplitude_off:
            # the tonal test looks at the analysis window itself: the longer spectrum
            # (reported frequency and bands) would still hold the time before an onset
            tonal = summarize(x, self.rate_hz, segment=x.size, f_min=cfg.highpass_hz)
            spec_sel = (self._t > t_end - cfg.spectrum_window) & (self._t <= t_end + 1e-12)
            summary = summarize(self._x[spec_sel], self.rate_hz, bands=BANDS_HZ,
                                segment=int(min(spec_sel.sum(), 1024)),
                                f_min=cfg.highpass_hz)
        else:                         # no oscillation: no spectrum to look at
            tonal = summary = SpectrumSummary(float('nan'), 0.0,
                                              {k: 0.0 for k in BANDS_HZ}, 0.0)
        chattering = bool(amplitude >= threshold and sustain >= cfg.sustain_ratio
                          and (rate >= cfg.impact_rate_on
                               or tonal.peak_fraction >= cfg.peak_fraction_on))
        return WindowFeatures(t=t_end, amplitude=amplitude, sustain=float(sustain),
                              impacts_per_s=rate, dominant_hz=summary.dominant_hz,
                              peak_fraction=summary.peak_fraction,
                              window_peak_fraction=tonal.peak_fraction, bands=summary.bands,
                              chattering=chattering)

    def _highpass_segments(self, t: np.ndarray, x: np.ndarray) -> np.ndarray:
        """High-pass each gap-free run of samples; a gap (lost blocks, dropped NaN rows)
        restarts the filter, so that the jump across it is no spike."""
        prev = self._t[-1 - t.size] if self._t.size > t.size else None
        edges = np.diff(t) > GAP_SAMPLES / self.rate_hz
        if prev is not None and t[0] - prev > GAP_SAMPLES / self.rate_hz:
            self._zi = None
        starts = np.concatenate([[0], np.flatnonzero(edges) + 1, [t.size]])
        parts = []
        for a, b in zip(starts[:-1], starts[1:], strict=True):
            if a > 0:
                self._zi = None
            parts.append(self._highpass(x[a:b]))
        return np.concatenate(parts)

    def _highpass(self, x: np.ndarray) -> np.ndarray:
        """The stream without its slow part: a causal Butterworth high-pass (order 2, at
        highpass_hz) whose state carries over between blocks, so no window has edges."""
        if self._sos is None:
            return x.copy()
        if self._zi is None:                       # start as if x had always been x[0]
            self._zi = signal.sosfilt_zi(self._sos) * x[0]
        out, self._zi = signal.sosfilt(self._sos, x, zi=self._zi)
        return out

    def _evaluate(self, t_end: float) -> AlarmEvent | None:
        feats = self.features(t_end)
        if feats is None:
            return None
        self.last = feats
        cfg = self.config
        if feats.chattering:
            self._streak_on += 1
            self._streak_off = 0
        else:
            self._streak_off += 1
            self._streak_on = 0
        if not self.active and self._streak_on >= cfg.set_windows:
            self.active = True
            self._update_label()
            return AlarmEvent(t_end, True, self.label)
        if self.active and self._streak_off >= cfg.clear_windows:
            self.active = False
            self._chaos_streak = 0
            self.exponent_per_cycle = float('nan')
            self._update_label()
            return AlarmEvent(t_end, False, self.label)
        return None

    @property
    def label_pending(self) -> bool:
        """Whether the type label waits for more exponent estimates (none yet, or a
        chaotic run of estimates shorter than chaos_windows)."""
        return np.isnan(self.exponent_per_cycle) or \
            0 < self._chaos_streak < self.config.chaos_windows
