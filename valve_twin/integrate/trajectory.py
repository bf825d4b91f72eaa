"""A simulated run on a fixed output grid, its solver statistics and summary figures.

Pure module (numpy only).
"""

from __future__ import annotations

import dataclasses
from typing import Callable, Union

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]
Flow = Union[float, Callable[[float], float]]
"""A flow-rate input [m^3/s]: a constant or a function of time t [s]."""


def flow_function(flow: Flow) -> Callable[[float], float]:
    """Return the flow input as a function of t [s] -> q [m^3/s]."""
    if callable(flow):
        return flow
    value = float(flow)
    return lambda t: value


@dataclasses.dataclass(frozen=True)
class SolverStats:
    """Cost counters of one integration."""

    steps: int = 0          #: accepted steps
    rejected: int = 0       #: rejected steps (where the solver reports them)
    nfev: int = 0           #: right-hand-side evaluations
    njev: int = 0           #: Jacobian evaluations
    nlu: int = 0            #: LU decompositions
    wall_s: float = 0.0     #: wall time of the integration loop alone [s]


@dataclasses.dataclass(frozen=True)
class Trajectory:
    """Samples t [s] (n,), states y (n, 3) = (x [m], v [m/s], p [Pa]), flow q [m^3/s] (n,)."""

    t: Array
    y: Array
    q: Array
    stats: SolverStats
    solver: str
    t_first_stop: float | None = None   #: first time the lift reaches the upper stop [s]

    @property
    def x(self) -> Array:
        """Lift [m]."""
        return self.y[:, 0]

    @property
    def v(self) -> Array:
        """Lift velocity [m/s]."""
        return self.y[:, 1]

    @property
    def p(self) -> Array:
        """Upstream gauge pressure [Pa]."""
        return self.y[:, 2]

    @property
    def duration(self) -> float:
        """Simulated time [s]."""
        return float(self.t[-1] - self.t[0])

    @property
    def rtf(self) -> float:
        """Real-time factor: simulated seconds per wall-clock second."""
        return self.duration / self.stats.wall_s if self.stats.wall_s > 0 else float('inf')


def output_grid(t_end: float, rate_hz: float, t0: float = 0.0) -> Array:
    """Sample times t0, t0 + 1/rate, ... up to and including t_end [s]."""
    n = int(np.floor((t_end - t0) * rate_hz + 1e-9))
    return t0 + np.arange(n + 1) / rate_hz
