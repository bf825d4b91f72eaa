"""Bookkeeping of a telemetry stream: samples received, time continuity, losses (pure)."""

from __future__ import annotations

import dataclasses

import numpy as np


@dataclasses.dataclass
class TelemetryCounter:
    """Counts [n x 5] telemetry blocks (column 0 = sim time [s]) at a known sample rate."""

    rate_hz: float
    received: int = 0
    blocks: int = 0
    gaps: int = 0               #: places where consecutive samples are not one period apart
    t_first: float | None = None
    t_last: float | None = None

    def add(self, block: np.ndarray) -> None:
        if block.shape[0] == 0:
            return
        t = block[:, 0]
        steps = np.diff(t) if self.t_last is None else np.diff(np.concatenate([[self.t_last], t]))
        self.gaps += int(np.sum(np.abs(steps * self.rate_hz - 1.0) > 1e-6))
        if self.t_first is None:
            self.t_first = float(t[0])
        self.t_last = float(t[-1])
        self.received += t.size
        self.blocks += 1

    @property
    def expected(self) -> int:
        """Samples between the first and last received, inclusive."""
        if self.t_first is None:
            return 0
        return int(round((self.t_last - self.t_first) * self.rate_hz)) + 1

    @property
    def lost(self) -> int:
        """Samples missing between the first and the last received."""
        return self.expected - self.received
