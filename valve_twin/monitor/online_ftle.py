"""Finite-time exponents along the streamed trajectory of the valve (pure, online).

The monitor keeps the last samples of the telemetry (t, x, v, p, q). When asked, it
re-seeds the model at a streamed state and integrates it with deviation vectors over a
window of whole dominant periods, following the streamed flow rate: first an alignment
window as long as the measurement (the vector turns into the most unstable direction
at the rate lambda_1 - lambda_2), then the measurement window itself. The result is the
finite-time largest exponent lambda_1 [1/s] and SALI over the window.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from valve_twin.chaos.lyapunov import lyapunov_spectrum_of
from valve_twin.chaos.sali import sali_of
from valve_twin.core.flow_input import constant_flow, table_flow
from valve_twin.core.model import ValveModel
from valve_twin.integrate.valve_tangent import valve_tangent_system

RENORM_DT = 2e-5
"""[s] renormalisation interval (below the spread of exponents at a stop, docs/indicators.md)."""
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
        t = np.arange(0.0, 4e-3, 5e-5)
        block = np.column_stack([t, np.full_like(t, 1e-4), np.zeros_like(t),
                                 np.full_like(t, 1e5), np.full_like(t, 1e-4)])
        probe = StreamedExponent(self.model, keep=self.keep, rtol=self.rtol)
        probe.push(block)
        probe.estimate(1e-3, 1.0)

    def set_model(self, model: ValveModel) -> None:
        self.model = model

    def push(self, block: np.ndarray) -> None:
        """Append telemetry rows (t [s], x [m], v [m/s], p [Pa], q [m^3/s])."""
        block = np.asarray(block, dtype=np.float64).reshape(-1, 5)
        block = block[np.isfinite(block).all(axis=1)]
        if self._block.size and block.size:
            block = block[block[:, 0] > self._block[-1, 0]]
        self._block = np.concatenate([self._block, block])
        if self._block.size:
            self._block = self._block[self._block[:, 0] >= self._block[-1, 0] - self.keep]

    def estimate(self, period: float, cycles: float,
                 max_window: float = np.inf) -> ExponentEstimate | None:
        """Exponent over the last `cycles` periods, at most max_window [s] (after as long
        an alignment), or None when the buffer does not reach back far enough."""
        if not (period > 0 and np.isfinite(period)) or self._block.shape[0] < 4:
            return None
        window = min(max(cycles * period, MIN_WINDOW), max(max_window, MIN_WINDOW))
        t_end = self._block[-1, 0]
        t_start = t_end - 2.0 * window
        first = int(np.searchsorted(self._block[:, 0], t_start))
        if self._block[0, 0] > t_start + 1e-12 and first == 0:
            return None
        rows = self._block[first:]
        t0 = rows[0, 0]
        span = t_end - t0
        q = rows[:, 4]
        spec = (constant_flow(float(q[0])) if np.ptp(q) == 0.0
                else table_flow(rows[:, 0], q, hold=True))
        system = valve_tangent_system(self.model, spec, rtol=self.rtol)
        half = 0.5 * span
        renorm = min(RENORM_DT, half / 4.0)
        lyap = lyapunov_spectrum_of(system, rows[0, 1:4], half, t_transient=half,
                                    renorm_dt=renorm, n_exponents=1, t0=t0, rtol=self.rtol)
        mid = int(np.searchsorted(rows[:, 0], t0 + half))
        sal = sali_of(system, rows[min(mid, rows.shape[0] - 1), 1:4],
                      t_end - rows[min(mid, rows.shape[0] - 1), 0] or half, renorm_dt=renorm,
                      t0=rows[min(mid, rows.shape[0] - 1), 0], rtol=self.rtol)
        lam = lyap.largest
        return ExponentEstimate(t_start=t0 + half, t_end=t_end, lambda_1=lam,
                                per_cycle=lam * period, sali=sal.final)
