"""Where the cycle born at a Hopf point first grazes the seat, by simulation.

The module itself is pure (numpy + scipy); `seat_grazing` imports the compiled integrator
(`valve_twin.integrate.session.simulate_rodas`) when called. Units: flows [m^3/s], lift [m],
time [s].

On the unstable side of a Hopf point the equilibrium's perturbation grows into a cycle
whose amplitude grows with the distance from the Hopf flow. Going away from the Hopf flow,
the first flow at which the settled cycle's lowest lift reaches the seat (lift_min) is the
grazing flow: beyond it the cycle impacts the seat. This is located on the simulated,
settled cycle (not by continuation of periodic orbits): a flow grid from the Hopf flow
towards q_far, then bisection of the bracketing interval.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from valve_twin.analysis.bifurcation import equilibrium_branch, HopfPoint
from valve_twin.core.model import si_to_lpm, ValveModel
from valve_twin.core.params import ValveParams

SETTLE_FRACTION = 0.5      # the last half of each run is taken as the settled cycle [-]
CYCLE_RATE_HZ = 1e6        # [Hz] output rate of the settled cycle: ~450 samples a 2.2 kHz
# period, so its lowest lift is read to ~1e-5 of the amplitude (at 20 kHz, 9 samples a
# period miss the brief seat contact and put the grazing 4 L/min too low)
PERTURBATION = 1e-3        # initial lift offset from the equilibrium, relative to x_e [-]


@dataclasses.dataclass(frozen=True)
class CycleSample:
    """The settled motion at one flow, started next to the equilibrium."""

    q: float                   #: flow rate [m^3/s]
    x_min: float               #: lowest lift over the settled part [m]
    x_max: float               #: highest lift over the settled part [m]
    x_eq: float                #: the equilibrium's lift [m]


@dataclasses.dataclass(frozen=True)
class Grazing:
    """The grazing flow between the last sample whose cycle clears the seat and the first
    that reaches it; `samples` holds every simulated flow."""

    q: float                   #: midpoint of the final bracket [m^3/s]
    bracket: tuple[float, float]   #: (clears the seat, reaches it) [m^3/s]
    samples: tuple[CycleSample, ...]

    @property
    def q_lpm(self) -> float:
        """Grazing flow [L/min]."""
        return float(si_to_lpm(self.q))


def settled_cycle(params: ValveParams, q: float, duration: float = 0.1,
                  rtol: float = 1e-6) -> CycleSample:
    """Simulate `duration` s at constant flow q [m^3/s] from the equilibrium with its lift
    raised by PERTURBATION x_e; the lift range over the last SETTLE_FRACTION of the run,
    sampled at CYCLE_RATE_HZ."""
    from valve_twin.core.flow_input import constant_flow
    from valve_twin.integrate.session import simulate_rodas
    branch = equilibrium_branch(params, [q])
    y0 = branch.y(0)
    y0[0] += PERTURBATION * max(abs(branch.x[0]), params.stroke * 1e-3)
    traj = simulate_rodas(ValveModel(params), constant_flow(q), duration, y0=tuple(y0),
                          rtol=rtol, rate_hz=CYCLE_RATE_HZ)
    tail = traj.x[int(len(traj.t) * (1.0 - SETTLE_FRACTION)):]
    return CycleSample(q=float(q), x_min=float(tail.min()), x_max=float(tail.max()),
                       x_eq=float(branch.x[0]))


def seat_grazing(params: ValveParams, hopf: HopfPoint, q_far: float, *, n_grid: int = 8,
                 bisections: int = 6, duration: float = 0.1) -> Grazing | None:
    """The flow between hopf.q and q_far [m^3/s] where the settled cycle first reaches the
    seat (x_min <= lift_min), None if it clears the seat up to q_far.

    q_far lies on the unstable side of the Hopf point (below it for a 'stabilising' one).
    The grid starts 2 % of |q_far - hopf.q| away from the Hopf flow; the bracket is then
    halved `bisections` times. Cost: up to n_grid + bisections runs of `duration` s.
    """
    span = q_far - hopf.q
    grid = hopf.q + span * np.linspace(0.02, 1.0, n_grid)
    samples = []
    clear = None
    hit = None
    for q in grid:
        s = settled_cycle(params, float(q), duration)
        samples.append(s)
        if s.x_min <= params.lift_min:
            hit = float(q)
            break
        clear = float(q)
    if hit is None:
        return None
    if clear is None:
        clear = float(hopf.q)
    for _ in range(bisections):
        mid = 0.5 * (clear + hit)
        s = settled_cycle(params, mid, duration)
        samples.append(s)
        if s.x_min <= params.lift_min:
            hit = mid
        else:
            clear = mid
    q_mid = 0.5 * (clear + hit)
    if not math.isfinite(q_mid):
        return None
    return Grazing(q=q_mid, bracket=(clear, hit), samples=tuple(samples))
