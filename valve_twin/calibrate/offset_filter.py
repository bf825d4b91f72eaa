"""The pressure sensor's offset and drift, followed by a two-state Kalman filter (pure:
numpy only).

State at time t_b: the offset b [Pa] and its drift rate b' [Pa/s]; between updates

    b(t) = b + b' (t - t_b)
    the rate b' is a random walk: its variance grows by drift_pa_s^2 / drift_change_s per s

Each update is one measurement of b [Pa] with its variance [Pa^2] (a window's mean
residual, measured minus twin, where the twin is taken as right). The prior is b ~ N(0,
level_pa^2), b' ~ N(0, drift_pa_s^2): a sensor whose offset is unknown and whose drift is
of the order of drift_pa_s. Once the filter has seen a while of windows its gain is
small, so a changed valve (a step in the residual) moves b little before the tracker's
alarm stops the updates.
"""

from __future__ import annotations

import numpy as np


class OffsetFilter:
    """Offset b [Pa] and drift rate b' [Pa/s] of a sensor (see the module docstring)."""

    def __init__(self, drift_pa_s: float, drift_change_s: float, level_pa: float = 1e5,
                 t0: float = 0.0) -> None:
        self.state = np.zeros(2)
        self.cov = np.diag([level_pa ** 2, drift_pa_s ** 2])
        self.t = float(t0)
        self._q = drift_pa_s ** 2 / drift_change_s          # [Pa^2/s^3]

    def at(self, t: float) -> float:
        """The offset [Pa] at t [s]."""
        return float(self.state[0] + self.state[1] * (t - self.t))

    @property
    def drift(self) -> float:
        """The drift rate b' [Pa/s]."""
        return float(self.state[1])

    def update(self, t: float, value: float, variance: float) -> float:
        """Take one measurement `value` [Pa] of the offset at t [s] with `variance`
        [Pa^2]; returns the innovation (value less the prediction) [Pa]."""
        dt = t - self.t
        f = np.array([[1.0, dt], [0.0, 1.0]])
        self.state = f @ self.state
        self.cov = f @ self.cov @ f.T + np.diag([0.0, self._q * abs(dt)])
        self.t = float(t)
        innovation = value - self.state[0]
        gain = self.cov[:, 0] / (self.cov[0, 0] + variance)
        self.state = self.state + gain * innovation
        self.cov = self.cov - np.outer(gain, self.cov[0, :])
        return float(innovation)
