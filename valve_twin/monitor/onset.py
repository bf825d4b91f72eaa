"""Where chatter begins in a lift trace: the physical onset the alarm's latency and the
warning's lead are measured from (pure: numpy and scipy).

The lift is high-passed as the detector does (`MonitorConfig.highpass_hz`, zero-phase
here: the trace is whole), so that a quasi-static change of lift after a flow step does
not count; its rolling peak-to-peak over ONSET_WINDOW (more than one period of the
slowest chatter, 400 Hz) is then compared with `amplitude_on` of the stroke.

- `chatter_onset`: over a whole run, the first time from which the oscillation stays at
  that level to the end (the run ends in chatter);
- `episode_start`: where the oscillation that an alarm flagged began (a profile that
  leaves the unstable range again, an 8 Hz sine, chatters in bursts; the ringing after a
  step that raises no alarm is no onset);
- `sustained_onset`: over a finite look-ahead, the first time from which it stays there
  for at least `persist` seconds to the end of the trace without dying away (the last
  quarter of that span keeps `sustain_ratio` of its largest peak-to-peak), so that the
  ringing after a step near the stability boundary, which decays, does not count.
"""

from __future__ import annotations

import functools

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view
from scipy import signal

ONSET_WINDOW = 3e-3      #: [s] rolling peak-to-peak window (> 1 period at 400 Hz)


@functools.lru_cache(maxsize=16)
def _highpass(highpass_hz: float, rate_hz: float) -> np.ndarray:
    """The detector's 2nd-order Butterworth high-pass as second-order sections."""
    return signal.butter(2, min(highpass_hz / (0.5 * rate_hz), 0.99), btype='highpass',
                         output='sos')


def rolling_peak_to_peak(t: np.ndarray, x: np.ndarray, highpass_hz: float
                         ) -> tuple[np.ndarray, np.ndarray]:
    """(window end times [s], peak-to-peak [m]) of the high-passed lift x [m] sampled
    uniformly at times t [s]; empty arrays when the trace is shorter than one window."""
    if t.size < 2:
        return np.empty(0), np.empty(0)
    rate = 1.0 / (t[1] - t[0])
    n = max(int(round(ONSET_WINDOW * rate)), 2)
    pad = 3 * 2 * 2 + 1                             # sosfiltfilt's default padding, order 2
    if t.size < max(n, pad + 1):
        return np.empty(0), np.empty(0)
    win = sliding_window_view(signal.sosfiltfilt(_highpass(highpass_hz, rate), x), n)
    return t[n - 1:], win.max(axis=1) - win.min(axis=1)


def chatter_onset(t: np.ndarray, x: np.ndarray, stroke: float, after: float, level: float,
                  highpass_hz: float) -> float | None:
    """First time [s] after `after` from which the rolling peak-to-peak of the lift stays
    >= level * stroke [m] to the end of the run; None if the run does not end so."""
    t_end, p2p = rolling_peak_to_peak(t, x, highpass_hz)
    ok = t_end >= after
    if not ok.any():
        return None
    big = p2p >= level * stroke
    if not big[ok][-1]:
        return None
    quiet = np.flatnonzero(~big & ok)
    return float(t_end[quiet[-1] + 1]) if quiet.size else float(t_end[ok][0])


def episode_start(t: np.ndarray, x: np.ndarray, stroke: float, level: float,
                  highpass_hz: float, t_alarm: float) -> float | None:
    """Where the oscillation an alarm at t_alarm [s] flagged began [s]: the start of the
    last run of rolling peak-to-peak >= level * stroke [m] that begins at or before
    t_alarm; None if there is none."""
    t_end, p2p = rolling_peak_to_peak(t, x, highpass_hz)
    big = np.flatnonzero((p2p >= level * stroke) & (t_end <= t_alarm))
    if big.size == 0:
        return None
    quiet = np.flatnonzero(p2p[:big[-1]] < level * stroke)
    return float(t_end[quiet[-1] + 1]) if quiet.size else float(t_end[0])


def sustained_onset(t: np.ndarray, x: np.ndarray, stroke: float, level: float,
                    highpass_hz: float, persist: float, sustain_ratio: float
                    ) -> float | None:
    """First time [s] from which the lift's rolling peak-to-peak stays >= level * stroke
    to the end of a finite trace, for at least persist [s], with its last quarter keeping
    sustain_ratio of the span's largest peak-to-peak; None otherwise."""
    t_end, p2p = rolling_peak_to_peak(t, x, highpass_hz)
    if t_end.size == 0 or p2p[-1] < level * stroke:
        return None
    quiet = np.flatnonzero(p2p < level * stroke)
    first = quiet[-1] + 1 if quiet.size else 0
    if t_end[-1] - t_end[first] < persist:
        return None
    span = p2p[first:]
    tail = span[-max(span.size // 4, 1):]
    if tail.max() < sustain_ratio * span.max():
        return None                                   # dying away: ringing, not chatter
    return float(t_end[first])
