"""Finite-time exponents along the streamed trajectory of the valve (pure, online).

The monitor keeps the last samples of the telemetry (t, x, v, p, q). When asked, it
re-seeds the model at a streamed state and integrates it with deviation vectors over a
whole number of recurrences of the streamed orbit (`recurrence_lag`), following the
streamed flow rate: first an alignment window as long as the measurement (the vector
turns into the most unstable direction at the rate lambda_1 - lambda_2), then the
measurement window itself. The result is the
finite-time largest exponent lambda_1 [1/s] and SALI over the window.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from valve_twin.chaos.lyapunov import lyapunov_spectrum_of
from valve_twin.chaos.sali import sali_of
from valve_twin.core.flow_input import constant_flow, table_flow
from valve_twin.contract import N_TELEMETRY, Q, T, X
from valve_twin.core.model import ValveModel
from valve_twin.integrate.valve_tangent import RENORM_DT, valve_scale, valve_tangent_system

MIN_WINDOW = 1e-3
"""[s] shortest measurement window."""


@dataclasses.dataclass(frozen=True)
class ExponentEstimate:
    """lambda_1 [1/s] over [t_start, t_end] [s], its value per dominant period, and SALI."""

    t_start: float
    t_end: float
    lambda_1: float
    per_cycle: float
    sali: float


class StreamedExponent:
    """Buffer of streamed telemetry and finite-time exponent estimates along it."""

    def __init__(self, model: ValveModel, *, keep: float = 0.2, rtol: float = 1e-8):
        self.model = model
        self.keep = float(keep)
        self.rtol = float(rtol)
        self._block = np.empty((0, 5))

    def warm_up(self) -> None:
        """Compile (or load from the cache) the tangent integrator on a short window."""
        t = np.arange(0.0, 0.04, 5e-5)
        block = np.column_stack([t, np.full_like(t, 1e-4), np.zeros_like(t),
                                 np.full_like(t, 1e5), np.full_like(t, 1e-4)])
        probe = StreamedExponent(self.model, keep=self.keep, rtol=self.rtol)
        probe.push(block)
        probe.estimate(1e-3, 1.0)

    def snapshot(self) -> StreamedExponent:
        """A copy of the buffer as it is now (for an estimate on another thread)."""
        copy = StreamedExponent(self.model, keep=self.keep, rtol=self.rtol)
        copy._block = self._block.copy()
        return copy

    def push(self, block: np.ndarray) -> None:
        """Append telemetry rows (t [s], x [m], v [m/s], p [Pa], q [m^3/s])."""
        block = np.asarray(block, dtype=np.float64).reshape(-1, N_TELEMETRY)
        block = block[np.isfinite(block).all(axis=1)]
        if self._block.size and block.size:
            block = block[block[:, T] > self._block[-1, T]]
        self._block = np.concatenate([self._block, block])
        if self._block.size:
            self._block = self._block[self._block[:, T] >= self._block[-1, T] - self.keep]

    def recurrence_lag(self, period: float, max_cycles: float = 12.0) -> int | None:
        # period: the dominant period [s]; returns a lag in samples
        """Samples after which the streamed state returns closest to itself.

        Over the last period of samples, the mean scaled distance between y(t) and
        y(t - L) for lags L from 0.6 to max_cycles dominant periods; the smallest lag
        within 10 % of the best one (a period-k orbit returns after k loops, not one).
        """
        dt = float(np.median(np.diff(self._block[-64:, 0]))) if self._block.shape[0] > 8 \
            else 0.0
        if not dt > 0:
            return None
        per = max(int(round(period / dt)), 1)
        lags = np.arange(max(int(0.6 * per), 1), int(max_cycles * per) + 1)
        if lags.size == 0 or self._block.shape[0] < lags[-1] + per + 1:
            return None
        y = self._block[:, X:Q] / valve_scale(self.model)
        ref = y[-per:]
        dist = np.array([np.mean(np.sum((ref - y[-per - lag:y.shape[0] - lag]) ** 2, axis=1))
                         for lag in lags])
        best = dist.min()
        return int(lags[np.flatnonzero(dist <= 1.1 * best + 1e-30)[0]])

    def estimate(self, period: float, cycles: float,
                 max_window: float = np.inf) -> ExponentEstimate | None:
        """Exponent over a whole number of recurrences of the streamed state, about
        `cycles` dominant periods long but at most max_window [s] (at least one
        recurrence), after an alignment as long; None when the buffer is too short.

        A window that ends where it began in the orbit measures the orbit's exponent; a
        partial loop of a strongly stretching-and-folding cycle would not.
        """
        if not (period > 0 and np.isfinite(period)) or self._block.shape[0] < 16:
            return None
        lag = self.recurrence_lag(period)
        if lag is None:
            return None
        dt = float(np.median(np.diff(self._block[-64:, 0])))
        target = min(max(cycles * period, MIN_WINDOW), max(max_window, MIN_WINDOW))
        repeats = max(1, int(round(target / (lag * dt))))
        length = repeats * lag                       # samples in the measurement window
        if self._block.shape[0] < 2 * length + 1:
            return None
        rows = self._block[-(2 * length + 1):]
        t0, t_mid, t_end = rows[0, T], rows[length, T], rows[-1, T]
        q = rows[:, Q]
        spec = (constant_flow(float(q[0])) if np.ptp(q) == 0.0
                else table_flow(rows[:, T], q))     # linear: as the sim follows commands
        system = valve_tangent_system(self.model, spec, rtol=self.rtol)
        renorm = min(RENORM_DT, (t_end - t_mid) / 4.0)
        lyap = lyapunov_spectrum_of(system, rows[0, X:Q], t_end - t_mid,
                                    t_transient=t_mid - t0, renorm_dt=renorm, n_exponents=1,
                                    t0=t0, rtol=self.rtol)
        sal = sali_of(system, rows[length, X:Q], t_end - t_mid, renorm_dt=renorm, t0=t_mid,
                      rtol=self.rtol)
        lam = lyap.largest
        return ExponentEstimate(t_start=t_mid, t_end=t_end, lambda_1=lam,
                                per_cycle=lam * period, sali=sal.final)
