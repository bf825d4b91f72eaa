"""Basins of attraction over start-up states: which initial (x, p) or (x, v) settle or chatter.

The module itself is pure (numpy); `basin_map` imports the compiled integrator
(`valve_twin.integrate.session.simulate_rodas`) when called. Units: flow q [m^3/s] (the
functions that say so take L/min), lift x [m], pressure p [Pa], time [s].

Each grid point is a run of `duration` s at constant flow from (x0, 0, p0) or from
(x0, v0, p_fixed), classed by the criterion of `studies.case_metrics.run_case` (the
stability maps' classes), applied to a run from any initial state (`case_metrics.classify_run`):

- `unstable` (a sustained oscillation: over the last quarter the lift crosses its mean at
  least MIN_CROSSINGS times, its peak-to-peak exceeds SUSTAINED_AMPLITUDE of the stroke and
  SUSTAINED_RATIO of the third quarter's): counted as **chatter**;
- `transient_chatter` (CHATTER_REBOUNDS rebounds from the upper stop, then settled) and
  `stable`: counted as **settled**.

The pressure is the fast variable (Q / (beta V) is of order 1e10 Pa/s at 100 L/min: the
pressure forgets its initial value within microseconds), so over (x0, p0) the basins are
bands in x0; the slow start-up variables are the lift and the velocity (axis 'v').
"""

from __future__ import annotations

import dataclasses

import numpy as np

from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.studies.case_metrics import classify_run, RATE_HZ

SETTLED, CHATTER = 0, 1
"""Codes of the class map."""


@dataclasses.dataclass(frozen=True)
class BasinMap:
    """Classes over a grid of initial states at constant flow q.

    axis 'p': the states (x0[j], 0, values[i]), values are pressures [Pa]; axis 'v': the
    states (x0[j], values[i], fixed), values are velocities [m/s] and fixed the pressure
    [Pa]. x0 (nx,) [m]; classes (n, nx): CHATTER or SETTLED (row: the second axis,
    column: lift); labels (n, nx): the run classes ('unstable', 'transient_chatter',
    'stable'); q [m^3/s]; duration [s] of each run.
    """

    q: float
    x0: np.ndarray
    values: np.ndarray
    axis: str
    fixed: float
    classes: np.ndarray
    labels: np.ndarray
    duration: float

    @property
    def chatter_fraction(self) -> float:
        """Share of the grid's initial states that end in a sustained chatter [-]."""
        return float(np.mean(self.classes == CHATTER))

    def state(self, i: int, j: int) -> tuple[float, float, float]:
        """The initial state (x [m], v [m/s], p [Pa]) of grid point (i, j)."""
        x, s = float(self.x0[j]), float(self.values[i])
        return (x, 0.0, s) if self.axis == 'p' else (x, s, self.fixed)


def run_class(model: ValveModel, q: float, y0, duration: float, rtol: float = 1e-6) -> str:
    """The class (see `classify_run`) of a run of duration [s] at flow q [m^3/s] from y0."""
    from valve_twin.integrate.session import simulate_rodas
    traj = simulate_rodas(model, constant_flow(q), duration, y0=tuple(y0), rate_hz=RATE_HZ,
                          rtol=rtol)
    p = model.params
    return classify_run(traj.t, traj.x, duration, p.stroke, p.lift_max)


def basin_map(model: ValveModel, q_lpm: float, x0, values, *, axis: str = 'p',
              fixed: float = 0.0, duration: float = 0.1, rtol: float = 1e-6) -> BasinMap:
    """Run every initial state of the grid x0 [m] x values at q_lpm [L/min] for duration
    [s] and class it settled or chatter (see the module doc). axis 'p': values are the
    initial pressures [Pa] at v = 0; axis 'v': the initial velocities [m/s] at the
    pressure fixed [Pa]. One process; cost: one run per grid point."""
    if axis not in ('p', 'v'):
        raise ValueError(f"axis = {axis!r} must be 'p' (pressure) or 'v' (velocity)")
    x0 = np.asarray(x0, dtype=float)
    values = np.asarray(values, dtype=float)
    q = lpm_to_si(q_lpm)
    grid = BasinMap(q=float(q), x0=x0, values=values, axis=axis, fixed=float(fixed),
                    classes=np.zeros((values.size, x0.size), dtype=np.int8),
                    labels=np.empty((values.size, x0.size), dtype=object), duration=duration)
    labels = np.empty((values.size, x0.size), dtype=object)
    for i in range(values.size):
        for j in range(x0.size):
            labels[i, j] = run_class(model, q, grid.state(i, j), duration, rtol)
    classes = np.where(labels == 'unstable', CHATTER, SETTLED).astype(np.int8)
    return dataclasses.replace(grid, classes=classes, labels=labels.astype(str))
