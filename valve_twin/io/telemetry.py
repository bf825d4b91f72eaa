"""Bookkeeping of a telemetry stream: samples received, time continuity, losses (pure)."""

from __future__ import annotations

import dataclasses

import numpy as np

from valve_twin.contract import T


@dataclasses.dataclass
class TelemetryCounter:
    """Counts [n x 5] telemetry blocks (column T = sim time [s]) at a known sample rate."""

    rate_hz: float
    received: int = 0
    blocks: int = 0
    gaps: int = 0               #: places where consecutive samples are not one period apart
    t_first: float | None = None
    t_last: float | None = None
    arrivals: list[tuple[float, float]] = dataclasses.field(default_factory=list)

    def add(self, block: np.ndarray, received_at: float | None = None) -> None:
        """Count a block; received_at [s, time.monotonic] keeps its last sample's arrival."""
        if block.shape[0] == 0:
            return
        if received_at is not None:
            self.arrivals.append((float(block[-1, T]), received_at))
        t = block[:, T]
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


def latencies(arrivals: list[tuple[float, float]], wall0: float, sim0: float,
              rtf: float) -> np.ndarray:
    """Arrival minus due time [s] of each block's newest sample, for a clock-locked run.

    A sample at sim time t is due at wall0 + (t - sim0) / rtf (the sim's wall-clock lock);
    samples computed before the last lock re-base are left out.
    """
    if rtf <= 0 or not arrivals:
        return np.zeros(0)
    t, arrived = np.array(arrivals).T
    keep = t >= sim0
    return arrived[keep] - (wall0 + (t[keep] - sim0) / rtf)
