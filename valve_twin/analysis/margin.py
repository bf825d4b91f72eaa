"""The stability margin of an operating point: how far the valve's flow is from where it
loses stability (pure: numpy and the equilibrium branch).

`MarginTable.compute(params)` (or `MarginBuilder`, a few flows at a time) takes at each
flow of a geometric grid from MARGIN_Q_LO to MARGIN_Q_HI the stable equilibrium (the one
of smallest lift where there is none: `core.equilibria.primary_equilibrium`);
`table.at(q)` then gives, at a flow q [m³/s], in microseconds:

- the least-damped eigenvalue of that equilibrium: growth rate [1/s] (> 0: no stable
  equilibrium at q), frequency [Hz], damping ratio [-] (< 0: growing), linear between
  grid flows;
- `distance` [m³/s]: the flow from q to the nearest flow where the branch is unstable
  (0 when it is unstable at q, inf when it is stable over the whole grid), each
  unstable range's edges located where the growth rate crosses zero between grid flows;
- `multiple`: whether the model has more than one equilibrium at the nearest grid flow.

A stable equilibrium is no promise that the valve sits on it: the heavy poppet is
bistable between a stable equilibrium and a chatter cycle over part of its range, which
no equilibrium shows; a margin is the distance to linear instability only.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np

from valve_twin.analysis.bifurcation import least_damped
from valve_twin.core.equilibria import primary_equilibrium, solve_equilibria
from valve_twin.core.model import ValveModel
from valve_twin.core.params import LPM, ValveParams

MARGIN_Q_LO = 0.5 * LPM      #: [m³/s] the grid's lowest flow
MARGIN_Q_HI = 600.0 * LPM    #: [m³/s] its highest
MARGIN_FLOWS = 120           #: grid points


@dataclasses.dataclass(frozen=True)
class Margin:
    """The margin at one flow q [m³/s]: growth_rate [1/s], frequency_hz [Hz],
    damping_ratio [-] of the least-damped eigenvalue; distance [m³/s] to the nearest
    unstable flow; nearest (lo, hi) unstable range [m³/s] or None; multiple equilibria."""

    q: float
    growth_rate: float
    frequency_hz: float
    damping_ratio: float
    distance: float
    nearest: tuple[float, float] | None
    multiple: bool


class MarginTable:
    """The least-damped eigenvalue of the stable equilibrium (or, where there is none, of
    the equilibrium of smallest lift) at each grid flow, and the unstable ranges."""

    def __init__(self, params: ValveParams, q: np.ndarray, growth: np.ndarray,
                 frequency: np.ndarray, damping: np.ndarray, count: np.ndarray) -> None:
        self.params, self.q = params, q
        self.growth, self.frequency, self.damping, self.count = growth, frequency, damping, count
        self.unstable = unstable_ranges(q, growth)

    @classmethod
    def compute(cls, params: ValveParams, q_lo: float = MARGIN_Q_LO,
                q_hi: float = MARGIN_Q_HI, n: int = MARGIN_FLOWS) -> MarginTable:
        """The whole table at once."""
        builder = MarginBuilder(params, q_lo, q_hi, n)
        table = None
        while table is None:
            table = builder.step(math.inf)
        return table

    def at(self, q: float) -> Margin:
        qc = float(np.clip(q, self.q[0], self.q[-1]))
        distance, nearest = math.inf, None
        for lo, hi in self.unstable:
            d = 0.0 if lo <= q <= hi else min(abs(q - lo), abs(q - hi))
            if d < distance:
                distance, nearest = d, (lo, hi)
        k = int(np.argmin(np.abs(self.q - qc)))
        return Margin(q=float(q), growth_rate=float(np.interp(qc, self.q, self.growth)),
                      frequency_hz=float(np.interp(qc, self.q, self.frequency)),
                      damping_ratio=float(np.interp(qc, self.q, self.damping)),
                      distance=distance, nearest=nearest, multiple=bool(self.count[k] > 1))


class MarginBuilder:
    """A MarginTable computed a few flows at a time (`step`), so a node can build it
    between its callbacks without holding any of them up for long."""

    def __init__(self, params: ValveParams, q_lo: float = MARGIN_Q_LO,
                 q_hi: float = MARGIN_Q_HI, n: int = MARGIN_FLOWS) -> None:
        self.params = params
        self.model = ValveModel(params)
        self.q = np.geomspace(q_lo, q_hi, n)
        self.rows: list[tuple[float, float, float, int]] = []

    def step(self, budget_s: float) -> MarginTable | None:
        """Compute flows for about budget_s [s] of CPU (at least one); the table when the
        last flow is done, else None."""
        t0 = time.process_time()
        while len(self.rows) < self.q.size:
            self.rows.append(_least_damped(self.model, float(self.q[len(self.rows)])))
            if time.process_time() - t0 >= budget_s:
                break
        if len(self.rows) < self.q.size:
            return None
        g, f, z, c = (np.array(col) for col in zip(*self.rows, strict=True))
        return MarginTable(self.params, self.q, g, f, z, c)


def _least_damped(model: ValveModel, q: float) -> tuple[float, float, float, int]:
    """(growth rate [1/s], frequency [Hz], damping ratio [-], number of equilibria) of the
    least-damped eigenvalue of the primary equilibrium at q [m³/s]; NaNs without one."""
    found = solve_equilibria(model, q)
    eq = primary_equilibrium(found)
    if eq is None:
        return math.nan, math.nan, math.nan, 0
    return (*least_damped(np.asarray(eq.eigenvalues, dtype=complex)), len(found))


def unstable_ranges(q: np.ndarray, growth: np.ndarray) -> list[tuple[float, float]]:
    """(lo, hi) [m³/s] of each run of flows where growth > 0, each edge where the growth
    rate crosses zero (linear between grid flows; a run at the grid's end ends there)."""
    out = []
    bad = growth > 0.0
    i, n = 0, q.size
    while i < n:
        if not bad[i]:
            i += 1
            continue
        j = i
        while j + 1 < n and bad[j + 1]:
            j += 1
        lo = q[i] if i == 0 else _zero(q[i - 1], q[i], growth[i - 1], growth[i])
        hi = q[j] if j == n - 1 else _zero(q[j], q[j + 1], growth[j], growth[j + 1])
        out.append((float(lo), float(hi)))
        i = j + 1
    return out


def _zero(q0: float, q1: float, g0: float, g1: float) -> float:
    return q0 + (q1 - q0) * g0 / (g0 - g1)
