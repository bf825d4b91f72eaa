"""The online monitor: chatter detector plus finite-time exponents on a schedule (pure).

Pure module. `OnlineMonitor.push(block)` takes telemetry rows (t [s], x [m], v [m/s],
p [Pa], q [m^3/s]) as they stream in, feeds the detector, and while the poppet oscillates
while the alarm is up estimates a finite-time lambda_1 over about `ftle_cycles` dominant
periods: at every window (`hop`) until the periodic/chaotic label is decided, then every
`ftle_interval` of sim time. The monitor node is a thin shell around it; offline validation
(bench/chatter_validation.py) runs the very same object over a simulated stream.
"""

from __future__ import annotations

import math

import numpy as np

from valve_twin.core.model import ValveModel
from valve_twin.monitor.config import MonitorConfig
from valve_twin.monitor.detector import AlarmEvent, ChatterDetector
from valve_twin.monitor.online_ftle import StreamedExponent


class OnlineMonitor:
    """Detector + streamed exponents for one valve model and detector configuration."""

    def __init__(self, model: ValveModel, config: MonitorConfig, rate_hz: float):
        self.model = model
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
        block = np.asarray(block, dtype=np.float64).reshape(-1, 5)
        block = block[np.isfinite(block[:, 0])]
        if block.size and np.isfinite(self.t_last):
            block = block[block[:, 0] > self.t_last]
        if not block.shape[0]:
            return []
        self.samples += block.shape[0]
        self.t_last = max(self.t_last, float(block[-1, 0]))
        self.exponents.push(block)
        events = self.detector.push(block[:, 0], block[:, 1])
        if any(e.active for e in events):
            self.next_exponent_t = -math.inf        # a new alarm: label it at once
        self._maybe_estimate(float(block[-1, 0]))
        return events

    def _maybe_estimate(self, t_now: float) -> None:
        det = self.detector
        if not det.active or t_now < self.next_exponent_t:      # a label is for chatter
            return
        f = det.last.dominant_hz
        if not (f > 0 and math.isfinite(f)):
            return
        try:
            est = self.exponents.estimate(1.0 / f, self.config.ftle_cycles,
                                          self.config.ftle_max_window)
        except (ArithmeticError, ValueError, RuntimeError) as exc:
            self.exponent_failures.append(f't = {t_now:.4f} s: {exc}')   # never fatal
            self.next_exponent_t = t_now + self.config.ftle_interval
            return
        if est is not None:
            det.push_exponent(est.lambda_1, 1.0 / f, est.sali)
        # until the label is decided, estimate again at the next window; then every
        # ftle_interval (the estimates cost CPU)
        pause = self.config.hop if det.label_pending else self.config.ftle_interval
        self.next_exponent_t = t_now + pause
