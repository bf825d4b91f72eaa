"""The largest Lyapunov exponent with a confidence band, over an ensemble of starting points.

The module itself is pure (numpy, scipy.stats); its functions import the compiled
integrators when called. Units: flow q [m^3/s] (the functions that say so take L/min),
exponents [1/s], times [s].

The members start on the attractor: a run from the paper's initial state (rest, seated,
zero gauge pressure) is continued for `t_settle` s and its state taken every `spacing` s
after that, by default every t_transient + t_total, so that the members are disjoint
segments of one long trajectory (batch means: on a chaotic attractor nearly independent
samples of the finite-time exponent). Each member is a Benettin run of
`valve_twin.chaos.lyapunov` (one deviation vector, QR renormalisation every renorm_dt,
rtol 1e-9 as the indicators use) over
`t_total` s after a transient of `t_transient` s. The band is the ensemble mean with its
two-sided 95 % Student-t confidence interval; the spread (lowest, highest member) is kept
too. Independence of the renormalisation interval: the means for two or three intervals
agree when each difference lies inside the quadrature sum of their half-widths.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from scipy import stats

from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel

RTOL = 1e-9
"""Relative tolerance of the tangent runs (the indicators' DEFAULT_RTOL: deviation vectors
through impacts need it)."""
CONFIDENCE = 0.95


@dataclasses.dataclass(frozen=True)
class ExponentBand:
    """lambda_1 over an ensemble at one flow and one renormalisation interval.

    members (n,): each member's lambda_1 [1/s]; mean [1/s]; half_width: of the CONFIDENCE
    interval of the mean [1/s]; renorm_dt [s]; t_total [s] per member.
    """

    q: float
    renorm_dt: float
    t_total: float
    members: np.ndarray

    @property
    def mean(self) -> float:
        return float(np.mean(self.members))

    @property
    def half_width(self) -> float:
        """Half-width of the two-sided CONFIDENCE interval of the mean [1/s]."""
        n = self.members.size
        if n < 2:
            return math.inf
        sem = float(np.std(self.members, ddof=1)) / math.sqrt(n)
        return float(stats.t.ppf(0.5 + CONFIDENCE / 2, n - 1)) * sem

    @property
    def band(self) -> tuple[float, float]:
        """(mean - half_width, mean + half_width) [1/s]."""
        return self.mean - self.half_width, self.mean + self.half_width

    @property
    def spread(self) -> tuple[float, float]:
        """(lowest, highest) member [1/s]."""
        return float(self.members.min()), float(self.members.max())


def attractor_states(model: ValveModel, q: float, n: int, *, t_settle: float = 0.02,
                     spacing: float = 2e-3, rtol: float = RTOL) -> np.ndarray:
    """n states (n, 3) [m, m/s, Pa] of the run from rest at flow q [m^3/s], at t_settle
    + i spacing [s] for i = 0 .. n-1 (the first output sample at or after each; 8 samples
    per spacing)."""
    from valve_twin.integrate.session import simulate_rodas
    times = t_settle + spacing * np.arange(n)
    traj = simulate_rodas(model, constant_flow(q), float(times[-1]) + spacing,
                          rate_hz=8.0 / spacing, rtol=rtol)
    index = np.searchsorted(traj.t, times - 1e-9 * spacing)
    return traj.y[index].copy()


def largest_exponent_from(model: ValveModel, q: float, y0, t_total: float, *,
                          renorm_dt: float, t_transient: float = 1e-3,
                          rtol: float = RTOL) -> float:
    """lambda_1 [1/s] of the run from y0 at flow q [m^3/s] over t_total [s] after
    t_transient [s], renormalising every renorm_dt [s]."""
    from valve_twin.chaos.lyapunov import lyapunov_spectrum_of
    from valve_twin.integrate.valve_tangent import valve_tangent_system
    system = valve_tangent_system(model, constant_flow(q), rtol=rtol)
    result = lyapunov_spectrum_of(system, np.asarray(y0, dtype=float), t_total,
                                  t_transient=t_transient, renorm_dt=renorm_dt,
                                  n_exponents=1, rtol=rtol)
    return result.largest


def exponent_band(model: ValveModel, q_lpm: float, *, members: int = 8,
                  t_total: float = 0.02, renorm_dt: float = 2e-5, t_transient: float = 1e-3,
                  states: np.ndarray | None = None, rtol: float = RTOL) -> ExponentBand:
    """lambda_1 [1/s] at q_lpm [L/min] over `members` starting points on the attractor
    (`attractor_states` spaced t_transient + t_total [s] apart, or the given states
    (n, 3)), each over t_total [s] after t_transient [s]. One process; cost: members
    tangent runs."""
    q = lpm_to_si(q_lpm)
    if states is None:
        states = attractor_states(model, q, members, spacing=t_transient + t_total)
    values = np.array([largest_exponent_from(model, q, y, t_total, renorm_dt=renorm_dt,
                                             t_transient=t_transient, rtol=rtol)
                       for y in states])
    return ExponentBand(q=float(q), renorm_dt=float(renorm_dt), t_total=float(t_total),
                        members=values)


def renormalisation_check(model: ValveModel, q_lpm: float, renorm_dts, *, members: int = 8,
                          t_total: float = 0.02, t_transient: float = 1e-3,
                          rtol: float = RTOL) -> list[ExponentBand]:
    """`exponent_band` for each renormalisation interval [s], on the same starting points."""
    q = lpm_to_si(q_lpm)
    states = attractor_states(model, q, members, spacing=t_transient + t_total)
    return [exponent_band(model, q_lpm, t_total=t_total, renorm_dt=dt, states=states,
                          t_transient=t_transient, rtol=rtol) for dt in renorm_dts]


def bands_agree(bands: list[ExponentBand]) -> bool:
    """Whether every pair of means differs by less than the quadrature sum of their
    confidence half-widths."""
    for i, a in enumerate(bands):
        for b in bands[i + 1:]:
            if abs(a.mean - b.mean) > math.hypot(a.half_width, b.half_width):
                return False
    return True
