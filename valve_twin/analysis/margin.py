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
- `multiple`: whether the model has more than one equilibrium at the nearest grid flow;
- `bistable`: whether q lies where a stable equilibrium and a chatter cycle coexist.

A stable equilibrium is no promise that the valve sits on it: the heavy poppet is
bistable between a stable equilibrium and a chatter cycle over part of its range, which
no eigenvalue shows. After the eigenvalues the builder runs a slow rising ramp from the
equilibrium and a falling one from rest over the grid's flows (`analysis.ramps`, BISTABLE
_RAMP_S each, a few 0.1 s of CPU in budgeted pieces): where they disagree and the
equilibrium is stable (more than BISTABLE_PAD of an unstable range away: near a Hopf
point a ramp only lags), the range is bistable. The online monitor's forecast
(`monitor.forecast`) tells which of the two the valve is heading for.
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
BISTABLE_RAMP_S = 1.0        #: [s] each of the two ramps over the grid's flows
BISTABLE_RATE_HZ = 50_000.0  #: [Hz] their sample rate (the 6.6 kHz chatter: 7 a period)
BISTABLE_PAD = 4             #: ramp windows (3 L/min each) kept clear of an unstable range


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
    bistable: bool = False


class MarginTable:
    """The least-damped eigenvalue of the stable equilibrium (or, where there is none, of
    the equilibrium of smallest lift) at each grid flow, and the unstable ranges."""

    def __init__(self, params: ValveParams, q: np.ndarray, growth: np.ndarray,
                 frequency: np.ndarray, damping: np.ndarray, count: np.ndarray,
                 bistable: tuple[float, float] | None = None) -> None:
        self.params, self.q = params, q
        self.growth, self.frequency, self.damping, self.count = growth, frequency, damping, count
        self.unstable = unstable_ranges(q, growth)
        self.bistable = bistable          #: (lo, hi) [m³/s] or None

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
                      distance=distance, nearest=nearest, multiple=bool(self.count[k] > 1),
                      bistable=self.bistable is not None and
                      self.bistable[0] <= q <= self.bistable[1])


class MarginBuilder:
    """A MarginTable computed a few flows at a time (`step`), so a node can build it
    between its callbacks without holding any of them up for long."""

    def __init__(self, params: ValveParams, q_lo: float = MARGIN_Q_LO,
                 q_hi: float = MARGIN_Q_HI, n: int = MARGIN_FLOWS) -> None:
        self.params = params
        self.model = ValveModel(params)
        self.q = np.geomspace(q_lo, q_hi, n)
        self.rows: list[tuple[float, float, float, int]] = []
        self.ramps = None                 # (rising, falling) RampRun, after the rows

    def step(self, budget_s: float) -> MarginTable | None:
        """Compute for about budget_s [s] of CPU (at least one flow, or one ramp piece);
        the table when the eigenvalues and the two ramps are done, else None."""
        t0 = time.process_time()
        while len(self.rows) < self.q.size:
            self.rows.append(_least_damped(self.model, float(self.q[len(self.rows)])))
            if time.process_time() - t0 >= budget_s:
                return None
        g, f, z, c = (np.array(col) for col in zip(*self.rows, strict=True))
        if self.ramps is None:
            self.ramps = _ramps(self.model, self.q, g)
        for ramp in self.ramps:
            if ramp.diagram is None and ramp.step(budget_s - (time.process_time() - t0)) \
                    is None:
                return None
        bistable = _bistable(*(r.diagram for r in self.ramps), unstable_ranges(self.q, g))
        return MarginTable(self.params, self.q, g, f, z, c, bistable)


def _ramps(model: ValveModel, q: np.ndarray, growth: np.ndarray):
    """The rising ramp from the equilibrium at the grid's lowest flow (rest where there is
    none) and the falling one from rest, over the grid's flows."""
    from valve_twin.analysis.ramps import RampRun
    found = primary_equilibrium(solve_equilibria(model, float(q[0])))
    y_low = (0.0, 0.0, 0.0) if found is None else tuple(found.y)
    common = dict(hold=0.05 * BISTABLE_RAMP_S, rate_hz=BISTABLE_RATE_HZ)
    return (RampRun(model, float(q[0]), float(q[-1]), BISTABLE_RAMP_S, y0=y_low, **common),
            RampRun(model, float(q[-1]), float(q[0]), BISTABLE_RAMP_S, **common))


def _bistable(up, down, unstable: list[tuple[float, float]]
              ) -> tuple[float, float] | None:
    """The flows [m³/s] where the ramps disagree, less BISTABLE_PAD windows about each
    linearly unstable range; None if nothing is left."""
    from valve_twin.analysis.ramps import bistable_range
    from valve_twin.core.model import lpm_to_si
    found = bistable_range(up, down)
    if found is None:
        return None
    lo, hi = lpm_to_si(found[0]), lpm_to_si(found[1])
    pad = BISTABLE_PAD * abs(up.q_window[1] - up.q_window[0])
    for u_lo, u_hi in unstable:
        if u_lo - pad <= lo <= u_hi + pad:
            lo = u_hi + pad
        if u_lo - pad <= hi <= u_hi + pad:
            hi = u_lo - pad
    return (float(lo), float(hi)) if lo < hi else None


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
