"""The online monitor: chatter detector plus finite-time exponents on a schedule (pure).

Pure module. `OnlineMonitor.push(block)` takes telemetry rows (t [s], x [m], v [m/s],
p [Pa], q [m^3/s]) as they stream in and feeds every sample to the detector. While the
alarm is up it asks for a finite-time lambda_1 over about `ftle_cycles` dominant periods:
at every window (`hop`) until the periodic/chaotic label is decided, then every
`ftle_interval` of sim time. The estimates run on an estimator (`exponent_worker`): at
once offline (validation and the sample recording, deterministic), on a worker thread
within a CPU budget live (the monitor node), where a window offered while the worker
is busy is skipped and counted. The monitor node is a thin shell around this object;
offline validation (bench/chatter_validation.py) runs the very same object.
"""

from __future__ import annotations

import math

import numpy as np

from valve_twin.contract import N_TELEMETRY, T, X
from valve_twin.core.model import ValveModel
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.detector import AlarmEvent, ChatterDetector
from valve_twin.monitor.exponent_worker import InlineEstimator
from valve_twin.monitor.online_ftle import StreamedExponent


class OnlineMonitor:
    """Detector + streamed exponents for one valve model and detector configuration."""

    def __init__(self, model: ValveModel, config: MonitorConfig, rate_hz: float,
                 estimator=None):
        self.model = model
        self.estimator = InlineEstimator() if estimator is None else estimator
        self.config = config
        p = model.params
        self.detector = ChatterDetector(config, p.lift_min, p.lift_max, rate_hz)
        self.exponents = StreamedExponent(model, rtol=config.ftle_rtol)
        self.next_exponent_t = -math.inf
        self.exponent_failures: list[str] = []
        self.samples = 0
        self.t_last = -math.inf

    def push(self, block: np.ndarray) -> list[AlarmEvent]:
        """Feed telemetry rows; returns the alarm changes they caused."""
        block = np.asarray(block, dtype=np.float64).reshape(-1, N_TELEMETRY)
        block = block[np.isfinite(block[:, T])]
        if block.size and np.isfinite(self.t_last):
            block = block[block[:, T] > self.t_last]
        if not block.shape[0]:
            return []
        self.samples += block.shape[0]
        self.t_last = max(self.t_last, float(block[-1, T]))
        self.exponents.push(block)
        events = self.detector.push(block[:, T], block[:, X])
        if any(e.active for e in events):
            self.next_exponent_t = -math.inf        # a new alarm: label it at once
        self.collect()
        self._maybe_estimate(float(block[-1, T]))
        return events

    def collect(self) -> None:
        """Apply the estimates finished since the last call (live: from the worker)."""
        det = self.detector
        for outcome in self.estimator.collect():
            t_now, period = outcome.tag
            if outcome.error is not None:
                self.exponent_failures.append(f't = {t_now:.4f} s: {outcome.error}')
                self.next_exponent_t = max(self.next_exponent_t,
                                           t_now + self.config.ftle_interval)
                continue
            est = outcome.value
            if est is not None and det.active:          # a label is for the chatter now
                det.push_exponent(est.lambda_1, period, est.sali)
                if not det.label_pending:
                    self.next_exponent_t = max(self.next_exponent_t,
                                               t_now + self.config.ftle_interval)

    def _maybe_estimate(self, t_now: float) -> None:
        det = self.detector
        if not det.active or t_now < self.next_exponent_t:      # a label is for chatter
            return
        f = det.last.dominant_hz
        if not (f > 0 and math.isfinite(f)):
            return
        cfg = self.config
        snapshot = self.exponents.snapshot()
        job = lambda: snapshot.estimate(1.0 / f, cfg.ftle_cycles, cfg.ftle_max_window)  # noqa: E731
        if not self.estimator.submit((t_now, 1.0 / f), job):
            self.next_exponent_t = t_now + cfg.hop           # skipped: offer the next window
            return
        before = self.next_exponent_t
        self.collect()                                       # offline: done already
        if self.next_exponent_t != before:
            return                                           # its outcome set the pause
        # until the label is decided, estimate again at the next window; then every
        # ftle_interval (the estimates cost CPU)
        pause = cfg.hop if det.label_pending else cfg.ftle_interval
        self.next_exponent_t = t_now + pause
