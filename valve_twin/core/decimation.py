"""The telemetry at a lower rate without aliasing: a streaming low-pass and an envelope.

Pure module (numpy, scipy.signal). Every sample of the full-rate stream goes through an
elliptic low-pass (pass band to 0.4 f_out with 0.1 dB ripple, unit gain at DC, at least
80 dB down from 0.5 f_out, the new Nyquist frequency) whose state carries over between
blocks; every `factor`-th filtered sample is kept. A component above f_out / 2 (a 743 Hz
chatter seen at 1 kHz) is removed, not folded onto a false frequency; the filter delays
the slow part of the signal by its group delay (`delay_s`, 2.2 ms at 1 kHz). Beside it,
the envelope: min and max of the raw samples over each output interval, so a chattering
valve shows the band it sweeps at the low rate.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from scipy import signal

PASS_EDGE = 0.4       # of f_out: pass band edge
STOP_EDGE = 0.5       # of f_out: stop band edge (the output's Nyquist frequency)
PASS_RIPPLE_DB = 0.1
STOP_ATTENUATION_DB = 80.0


@dataclasses.dataclass(frozen=True)
class Decimated:
    """Output samples of one block: t [s] (m,), filtered values (m, k), and per output
    interval ending at t the min and max of the raw values (m, k)."""

    t: np.ndarray
    values: np.ndarray
    low: np.ndarray
    high: np.ndarray


class Decimator:
    """Streaming anti-aliased decimation of k channels from rate_in to rate_in / factor."""

    def __init__(self, rate_in: float, factor: int, channels: int) -> None:
        if factor < 1:
            raise ValueError(f'factor = {factor} must be >= 1')
        self.rate_in = float(rate_in)
        self.factor = int(factor)
        self.channels = int(channels)
        f_out = self.rate_in / self.factor
        self._sos = None if self.factor == 1 else signal.iirdesign(
            PASS_EDGE * f_out, STOP_EDGE * f_out, PASS_RIPPLE_DB, STOP_ATTENUATION_DB,
            ftype='ellip', output='sos', fs=self.rate_in)
        if self._sos is not None:       # unit gain at DC: a steady pressure reads true
            _, dc = signal.sosfreqz(self._sos, worN=[0.0], fs=self.rate_in)
            self._sos[0, :3] /= abs(dc[0])
        self._zi = None
        self._index = 0                         # samples seen so far
        self._low = np.full(self.channels, np.inf)
        self._high = np.full(self.channels, -np.inf)

    @property
    def rate_out(self) -> float:
        return self.rate_in / self.factor

    @property
    def delay_s(self) -> float:
        """Group delay of the low-pass at low frequency [s] (0 without filtering)."""
        if self._sos is None:
            return 0.0
        impulse = np.zeros(int(0.25 * self.rate_in))       # the response has died by then
        impulse[0] = 1.0
        h = signal.sosfilt(self._sos, impulse)
        return float(np.sum(np.arange(h.size) * h) / np.sum(h)) / self.rate_in

    def push(self, t: np.ndarray, values: np.ndarray) -> Decimated:
        """Feed samples t [s] (n,), values (n, k); the output samples they complete."""
        values = np.asarray(values, dtype=np.float64).reshape(-1, self.channels)
        n = values.shape[0]
        if n == 0:
            empty = np.empty((0, self.channels))
            return Decimated(np.empty(0), empty, empty, empty)
        if self._sos is None:
            filtered = values
        else:
            if self._zi is None:                # start as if the signal had always been here
                self._zi = signal.sosfilt_zi(self._sos)[:, :, None] * values[0]
            filtered, self._zi = signal.sosfilt(self._sos, values, axis=0, zi=self._zi)
        first = (-self._index) % self.factor    # the output grid: every factor-th sample
        picks = np.arange(first, n, self.factor)
        if picks.size:                          # interval j: samples after pick j-1 to j
            starts = np.concatenate([[0], picks[:-1] + 1])
            done = values[:picks[-1] + 1]
            low = np.minimum.reduceat(done, starts, axis=0)
            high = np.maximum.reduceat(done, starts, axis=0)
            low[0] = np.minimum(low[0], self._low)
            high[0] = np.maximum(high[0], self._high)
            self._low = np.full(self.channels, np.inf)
            self._high = np.full(self.channels, -np.inf)
            rest = values[picks[-1] + 1:]
        else:
            low = high = np.empty((0, self.channels))
            rest = values
        if rest.size:
            self._low = np.minimum(self._low, rest.min(axis=0))
            self._high = np.maximum(self._high, rest.max(axis=0))
        self._index += n
        return Decimated(np.asarray(t)[picks], filtered[picks], low, high)
