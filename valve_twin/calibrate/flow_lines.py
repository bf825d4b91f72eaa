"""The measured flow as straight lines between corners (pure: numpy).

A dyno's profile is made of holds, ramps and steps (a sine is many short lines). Driving
the twin with the flow as logged feeds it the flow sensor's noise; smoothing it rounds the
profile's corners, and a rounded corner moves a valve at low flow by more than the noise
does. So each span between two steps is cut, top-down, into straight lines: a span whose
line leaves a residual within the noise (its chi-square below m + LINE_TEST_SDS sqrt(2 m),
m degrees of freedom) is kept; otherwise it is split where two lines fit best, and each
half is tried again; neighbours whose joint line passes the test are then merged. Each
line's intercept and slope carry the noise's uncertainty,
sigma²/n and 12 sigma² / (n³ dt²), which `fit.input_columns` propagates into the
parameters' intervals.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

LINE_TEST_SDS = 5.0
"""A line is kept while its chi-square stays within this many stds of its mean."""
MIN_LINE_SAMPLES = 4


@dataclasses.dataclass(frozen=True)
class Line:
    """A straight piece of the flow from t0 to t1 [s]: q = mean + slope (t - t_mid)
    [m³/s]; `n` samples; `mean_sd` and `slope_sd` the noise's stds of both [m³/s,
    m³/s²]."""

    t0: float
    t1: float
    mean: float
    slope: float
    n: int
    mean_sd: float
    slope_sd: float

    @property
    def t_mid(self) -> float:
        return 0.5 * (self.t0 + self.t1)

    def at(self, t: np.ndarray) -> np.ndarray:
        return self.mean + self.slope * (np.asarray(t) - self.t_mid)


def _sums(t: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Prefix sums of 1, t, t², q, t q, q² (rows), for the residual of a line fit."""
    ones = np.ones_like(t)
    cols = np.stack([ones, t, t * t, q, t * q, q * q])
    return np.concatenate([np.zeros((6, 1)), np.cumsum(cols, axis=1)], axis=1)


def _rss(sums: np.ndarray, a: np.ndarray | int, b: np.ndarray | int) -> np.ndarray:
    """Residual sum of squares of the least-squares line over samples [a, b)."""
    n, st, stt, sq, stq, sqq = (sums[i, b] - sums[i, a] for i in range(6))
    var_t = stt - st * st / n
    cov = stq - st * sq / n
    var_q = sqq - sq * sq / n
    with np.errstate(divide='ignore', invalid='ignore'):
        out = var_q - np.where(var_t > 0, cov * cov / var_t, 0.0)
    return np.clip(out, 0.0, None)


def lines(t: np.ndarray, q: np.ndarray, sigma: float) -> list[Line]:
    """The flow samples q [m³/s] at t [s] (one span, no step inside), noise std sigma
    [m³/s], as straight lines (see the module's docstring), in time order."""
    t = np.asarray(t, dtype=float)
    q = np.asarray(q, dtype=float)
    sums = _sums(t - t[0], q)
    todo, done = [(0, t.size)], []
    s2 = max(sigma, 1e-9 * max(float(np.max(np.abs(q))), 1e-12)) ** 2   # a noiseless flow

    def excess(a: int, b: int) -> float:
        """How far the line over [a, b) is above the noise's chi-square bound."""
        m = b - a - 2
        return float(_rss(sums, a, b)) / s2 - m - LINE_TEST_SDS * math.sqrt(2.0 * max(m, 1))

    while todo:
        a, b = todo.pop()
        if b - a < 2 * MIN_LINE_SAMPLES or excess(a, b) <= 0:
            done.append((a, b))
            continue
        cuts = np.arange(a + MIN_LINE_SAMPLES, b - MIN_LINE_SAMPLES + 1)
        cost = _rss(sums, a, cuts) + _rss(sums, cuts, b)
        c = int(cuts[int(np.argmin(cost))])
        todo += [(a, c), (c, b)]
    done.sort()
    while len(done) > 1:                 # merge neighbours a split left within the noise
        gains = [excess(done[i][0], done[i + 1][1]) for i in range(len(done) - 1)]
        best = int(np.argmin(gains))
        if gains[best] > 0:
            break
        done[best:best + 2] = [(done[best][0], done[best + 1][1])]
    out = []
    for a, b in done:
        tt, qq = t[a:b], q[a:b]
        n = b - a
        mid = 0.5 * (tt[0] + tt[-1])
        dt = tt - mid
        var_t = float(np.sum((dt - dt.mean()) ** 2))
        slope = float(np.sum((dt - dt.mean()) * (qq - qq.mean())) / var_t) if var_t > 0 else 0.0
        mean = float(qq.mean() - slope * dt.mean())
        out.append(Line(t0=float(tt[0]), t1=float(tt[-1]), mean=mean, slope=slope, n=n,
                        mean_sd=sigma / math.sqrt(n),
                        slope_sd=sigma / math.sqrt(var_t) if var_t > 0 else 0.0))
    return out


def evaluate(pieces: list[Line], t: np.ndarray) -> np.ndarray:
    """The lines' flow at times t [s] (each time by the line whose span holds it, or the
    nearest line)."""
    t = np.asarray(t, dtype=float)
    starts = np.array([p.t0 for p in pieces])
    idx = np.clip(np.searchsorted(starts, t, side='right') - 1, 0, len(pieces) - 1)
    out = np.empty(t.shape)
    for i, line in enumerate(pieces):
        sel = idx == i
        out[sel] = line.at(t[sel])
    return out
