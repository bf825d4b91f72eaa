"""Per-window features of a pressure trace, for comparing a valve with its twin (pure:
numpy only).

A chattering valve is chaotic: two runs that start a hair apart differ sample by sample
within a few cycles, so the tracker compares windows by their statistics instead:

    mean      the mean pressure over the window [Pa]
    rms       the RMS about that mean [Pa], less the sensor noise (in quadrature)
    dominant  the frequency of the spectrum's highest peak [Hz], interpolated between
              bins (a parabola through the log magnitudes), of the window with its
              mean removed and a Hann taper

The noise is estimated from the second differences (robust to a smooth signal and to a
few spikes). `sync_lift` gives the lift x [m] and velocity v [m/s] at a window's start
from the measured lift, for starting the twin there.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

MAD_TO_STD = 1.4826
"""Normal std / median absolute deviation."""


@dataclasses.dataclass(frozen=True)
class Features:
    """The statistics of one window: mean [Pa], rms [Pa] (noise removed), dominant [Hz]."""

    mean: float
    rms: float
    dominant: float


def noise_std(p: np.ndarray) -> float:
    """White-noise std [Pa] of samples p from their second differences: 1.4826 MAD /
    sqrt(6) (the second difference of white noise has variance 6 sigma^2)."""
    d2 = np.diff(np.asarray(p, dtype=float), 2)
    if d2.size == 0:
        return 0.0
    return float(MAD_TO_STD * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def dominant_hz(p: np.ndarray, rate_hz: float) -> float:
    """Frequency [Hz] of the highest peak of p's spectrum (mean removed, Hann taper),
    between bins by a parabola through the log magnitudes; nan for fewer than 8 samples."""
    p = np.asarray(p, dtype=float)
    if p.size < 8:
        return math.nan
    spec = np.abs(np.fft.rfft((p - p.mean()) * np.hanning(p.size)))
    k = int(np.argmax(spec[1:])) + 1
    offset = 0.0
    if 1 <= k < spec.size - 1 and spec[k] > 0:
        a, b, c = np.log(np.maximum(spec[k - 1:k + 2], spec[k] * 1e-12))
        denom = a - 2.0 * b + c
        offset = 0.5 * (a - c) / denom if denom < 0 else 0.0
    return float((k + offset) * rate_hz / p.size)


def features(p: np.ndarray, rate_hz: float, noise: float = 0.0) -> Features:
    """The features of window samples p [Pa] sampled at rate_hz [Hz], the RMS less the
    noise std `noise` [Pa] in quadrature (0 for a clean signal such as the twin's)."""
    p = np.asarray(p, dtype=float)
    mean = float(p.mean())
    var = float(np.mean((p - mean) ** 2)) - noise * noise
    return Features(mean=mean, rms=math.sqrt(max(var, 0.0)), dominant=dominant_hz(p, rate_hz))


def sync_lift(t: np.ndarray, x: np.ndarray, lift_min: float, lift_max: float,
              span: int = 8, margin: float = 0.01) -> tuple[int, float, float]:
    """Where and how to start the twin from the measured lift (t [s], x [m]): (index,
    x [m], v [m/s]).

    A parabola is fitted through each run of `span` samples; the run whose samples all
    keep `margin` of the stroke away from the stops [lift_min, lift_max] [m] and fit it
    best gives the state at its middle sample (a poppet in flight: an impact inside a run
    would spoil its velocity). Without such a run (a poppet on or near a stop) the start
    is the first sample, from a line through the first run: x held within the stops, v
    = 0 where it would push x further.
    """
    t = np.asarray(t, dtype=float)
    x = np.asarray(x, dtype=float)
    n_runs = t.size - span + 1
    gap = margin * (lift_max - lift_min)
    best: tuple[float, int, float, float] | None = None
    for j in range(max(n_runs, 0)):
        xs = x[j:j + span]
        if xs.min() < lift_min + gap or xs.max() > lift_max - gap:
            continue
        mid = j + span // 2
        c, res, *_ = np.polyfit(t[j:j + span] - t[mid], xs, 2, full=True)
        err = float(res[0]) if res.size else 0.0
        if best is None or err < best[0]:
            best = (err, mid, float(c[2]), float(c[1]))
    if best is None:                     # at a stop: a line through the first run
        k = min(span, t.size)
        v, x0 = np.polyfit(t[:k] - t[0], x[:k], 1) if k >= 2 else (0.0, x[0])
        x0 = float(np.clip(x0, lift_min, lift_max))
        if (x0 <= lift_min and v < 0) or (x0 >= lift_max and v > 0):
            v = 0.0
        return 0, x0, float(v)
    return best[1], best[2], best[3]
