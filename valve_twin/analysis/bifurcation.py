"""Equilibrium branches over flow, Hopf points and two-parameter Hopf curves of the valve.

Pure module (numpy + scipy). Units are SI throughout: flows q [m^3/s], lift x [m],
pressure p [Pa], eigenvalues [1/s], frequencies [Hz].

* `equilibrium_branch` - at each flow, the full model's equilibrium
  (`valve_twin.core.equilibria.solve_equilibria`, the root nearest in lift to the previous
  point where there are several), its scaled residual (checked: `residual_tolerance`), the
  eigenvalues of the analytic Jacobian (`ValveModel.jacobian`), the least-damped
  eigenvalue (growth rate, frequency, damping ratio), the leading complex pair and the
  regime: 'seat' (x <= lift_min, held by the penalty contact), 'open' (between the
  stops) or 'upper' (x >= lift_max, on the penalty of the upper stop).
* `hopf_points` - the flows where the real part of the leading complex pair changes
  sign on the open branch, bracketed on a grid and located by Brent's method.
* `regime_changes` - the flows where the branch lifts off the seat or reaches the upper
  stop. The Jacobian jumps there (the contact stiffness enters or leaves it), so a change
  of stability across such a flow is a non-smooth transition, not a Hopf point.
* `hopf_curve` - `hopf_points` as one ValveParams field (pretension, mass, damping, ...)
  takes each of a list of values.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from valve_twin.core.equilibria import Equilibrium, primary_equilibrium, solve_equilibria
from valve_twin.core.model import si_to_lpm, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.errors import ValveTwinError

RESIDUAL_TOL = 1e-9        # largest accepted ValveModel.residual_scaled of an equilibrium
                           # [-], plus the contact's resolution (residual_tolerance)
FLOW_RTOL = 1e-12          # relative tolerance of the located Hopf and regime flows [-]
FLOW_XTOL = 1e-16          # absolute tolerance of the located flows [m^3/s]
SLOPE_STEP = 1e-6          # relative flow step of the slope d Re(lambda) / dq [-]
SIDE_STEP = 1e-9           # relative flow offset at which both sides of a regime change
                           # are evaluated [-]
DEFAULT_FLOWS = 121        # grid points between q_lo and q_hi used for bracketing


class AnalysisError(ValveTwinError, ArithmeticError):
    """An equilibrium is missing or does not satisfy f(y) = 0 to RESIDUAL_TOL."""


def regime_of(params: ValveParams, x: float) -> str:
    """'seat', 'open' or 'upper' for lift x [m], as core.equilibria flags the stops."""
    if x <= params.lift_min:
        return 'seat'
    if x >= params.lift_max:
        return 'upper'
    return 'open'


def least_damped(eigenvalues: NDArray[np.complex128]) -> tuple[float, float, float]:
    """(growth rate [1/s], frequency [Hz], damping ratio [-]) of the least-damped
    eigenvalue (`_leading`); the damping ratio is NaN for a zero eigenvalue."""
    lead = _leading(eigenvalues)
    mag = abs(lead)
    return (lead.real, abs(lead.imag) / (2.0 * math.pi),
            -lead.real / mag if mag > 0.0 else math.nan)


def _leading(eigenvalues: NDArray[np.complex128]) -> complex:
    """The least-damped eigenvalue (largest real part; of a pair, the one with Im >= 0)."""
    lam = eigenvalues[np.lexsort((-eigenvalues.imag, -eigenvalues.real))]
    return complex(lam[0])


def _leading_pair(eigenvalues: NDArray[np.complex128]) -> complex | None:
    """The complex eigenvalue with Im > 0 of largest real part, None if all are real."""
    upper = eigenvalues[eigenvalues.imag > 0.0]
    if upper.size == 0:
        return None
    return complex(upper[np.argmax(upper.real)])


def residual_tolerance(params: ValveParams, x: float, p: float) -> float:
    """The largest accepted scaled residual at (x [m], p [Pa]): RESIDUAL_TOL plus, on a
    stop, 4 k_i ulp(x) over the forces A_p |p| + F_0 + k |x| - the penalty contact
    resolves the force to k_i times an ulp of the lift at best (2e-9 N at the upper stop
    of 1.7 mm), which on the stop at low pressure exceeds 1e-9 of the forces."""
    if params.lift_min < x < params.lift_max:
        return RESIDUAL_TOL
    forces = params.pressure_area * abs(p) + abs(params.pretension) \
        + params.spring_stiffness * abs(x)
    return RESIDUAL_TOL + 4.0 * params.impact_stiffness * float(np.spacing(abs(x))) \
        / max(forces, np.finfo(float).tiny)


def _equilibrium(model: ValveModel, q: float, x_near: float | None = None) -> tuple[
        Equilibrium, int]:
    """The equilibrium at q [m^3/s] (nearest in lift to x_near, else the primary one) and
    the number of equilibria there; AnalysisError if none or its residual is too large."""
    found = solve_equilibria(model, q)
    if not found:
        raise AnalysisError(f'no equilibrium at q = {q:.6g} m^3/s')
    if x_near is None or len(found) == 1:
        eq = primary_equilibrium(found) if x_near is None else found[0]
    else:
        eq = min(found, key=lambda e: abs(e.x - x_near))
    tol = residual_tolerance(model.params, eq.x, eq.p)
    if not eq.residual <= tol:
        raise AnalysisError(f'equilibrium at q = {q:.6g} m^3/s has scaled residual '
                            f'{eq.residual:.3g} > {tol:.3g}')
    return eq, len(found)


@dataclasses.dataclass(frozen=True)
class Branch:
    """Equilibria over flow; every array has one entry per flow (length n)."""

    params: ValveParams
    q: NDArray[np.float64]                 #: flow rate [m^3/s]
    x: NDArray[np.float64]                 #: equilibrium lift [m]
    p: NDArray[np.float64]                 #: equilibrium gauge pressure [Pa]
    residual: NDArray[np.float64]          #: scaled |f(y_e)| [-], <= residual_tolerance
    eigenvalues: NDArray[np.complex128]    #: (n, 3) of the Jacobian at y_e [1/s]
    regime: NDArray[np.str_]               #: 'seat', 'open' or 'upper'
    n_equilibria: NDArray[np.int64]        #: how many equilibria the model has at q
    growth_rate: NDArray[np.float64]       #: Re of the least-damped eigenvalue [1/s]
    frequency_hz: NDArray[np.float64]      #: its |Im| / 2 pi [Hz] (0 for a real one)
    damping_ratio: NDArray[np.float64]     #: its -Re / |lambda| [-] (< 0: growing)
    pair_growth_rate: NDArray[np.float64]  #: Re of the leading complex pair [1/s], NaN if none
    pair_frequency_hz: NDArray[np.float64]  #: Im / 2 pi of that pair [Hz], NaN if none

    @property
    def q_lpm(self) -> NDArray[np.float64]:
        """Flow rate [L/min]."""
        return si_to_lpm(self.q)

    @property
    def stable(self) -> NDArray[np.bool_]:
        """True where every eigenvalue has a negative real part."""
        return self.growth_rate < 0.0

    def y(self, i: int) -> NDArray[np.float64]:
        """State (x [m], v [m/s], p [Pa]) of the i-th equilibrium."""
        return np.array([self.x[i], 0.0, self.p[i]])


def equilibrium_branch(params: ValveParams, flows: Any) -> Branch:
    """The equilibrium and its linear stability at each flow of `flows` [m^3/s].

    Flows are taken in the order given; where the model has several equilibria the one
    nearest in lift to the previous flow's is followed (at the first flow, the stable one
    of smallest lift). Raises AnalysisError where there is no equilibrium or its scaled
    residual exceeds `residual_tolerance` (RESIDUAL_TOL between the stops).
    """
    model = ValveModel(params)
    flows = np.atleast_1d(np.asarray(flows, dtype=float))
    rows = []
    x_prev = None
    for q in flows:
        eq, n = _equilibrium(model, float(q), x_prev)
        x_prev = eq.x
        lam = np.asarray(eq.eigenvalues, dtype=complex)
        pair = _leading_pair(lam)
        rows.append((eq.x, eq.p, eq.residual, lam, regime_of(params, eq.x), n,
                     *least_damped(lam),
                     pair.real if pair is not None else math.nan,
                     pair.imag / (2.0 * math.pi) if pair is not None else math.nan))
    cols = list(zip(*rows, strict=True)) if rows else [()] * 11
    return Branch(params=params, q=flows, x=np.array(cols[0], dtype=float),
                  p=np.array(cols[1], dtype=float), residual=np.array(cols[2], dtype=float),
                  eigenvalues=np.array(cols[3], dtype=complex).reshape(len(rows), 3),
                  regime=np.array(cols[4], dtype=str),
                  n_equilibria=np.array(cols[5], dtype=np.int64),
                  growth_rate=np.array(cols[6], dtype=float),
                  frequency_hz=np.array(cols[7], dtype=float),
                  damping_ratio=np.array(cols[8], dtype=float),
                  pair_growth_rate=np.array(cols[9], dtype=float),
                  pair_frequency_hz=np.array(cols[10], dtype=float))


def flow_grid(q_lo: float, q_hi: float, n: int = DEFAULT_FLOWS) -> NDArray[np.float64]:
    """n flows from q_lo to q_hi [m^3/s]: geometric when q_lo > 0, else linear."""
    if not (math.isfinite(q_lo) and math.isfinite(q_hi) and q_hi > q_lo):
        raise ValueError(f'need finite q_lo < q_hi, got {q_lo!r}, {q_hi!r} m^3/s')
    if n < 2:
        raise ValueError(f'need at least 2 grid flows, got {n}')
    return np.geomspace(q_lo, q_hi, n) if q_lo > 0.0 else np.linspace(q_lo, q_hi, n)


@dataclasses.dataclass(frozen=True)
class HopfPoint:
    """A flow where the leading complex pair of the open equilibrium crosses Re = 0."""

    q: float                   #: flow rate [m^3/s]
    frequency_hz: float        #: Im / 2 pi of the crossing pair [Hz]
    direction: str             #: 'destabilising' (Re < 0 below q, > 0 above) or 'stabilising'
    slope: float               #: d Re(lambda) / dq at q [1/s per m^3/s]
    growth_rate: float         #: Re of the pair at the located q [1/s] (~ 0)
    x: float                   #: equilibrium lift [m]
    p: float                   #: equilibrium gauge pressure [Pa]
    residual: float            #: scaled |f(y_e)| [-]
    other_growth_rate: float   #: largest Re of the remaining eigenvalue [1/s]
    bracket: tuple[float, float]   #: grid flows that bracketed the crossing [m^3/s]

    @property
    def q_lpm(self) -> float:
        """Flow rate [L/min]."""
        return float(si_to_lpm(self.q))

    @property
    def omega(self) -> float:
        """Angular frequency of the crossing pair [rad/s]."""
        return 2.0 * math.pi * self.frequency_hz

    @property
    def changes_stability(self) -> bool:
        """True when the rest of the spectrum is stable, so the equilibrium itself turns
        (un)stable at q."""
        return self.other_growth_rate < 0.0


def _pair_growth(model: ValveModel, q: float, x_near: float) -> float:
    """Re of the leading complex pair of the equilibrium nearest x_near at q; NaN if the
    equilibrium is not open or has no complex pair."""
    eq, _ = _equilibrium(model, q, x_near)
    pair = _leading_pair(np.asarray(eq.eigenvalues))
    if pair is None or regime_of(model.params, eq.x) != 'open':
        return math.nan
    return pair.real


def hopf_points(params: ValveParams, q_lo: float, q_hi: float, *,
                n_flows: int = DEFAULT_FLOWS) -> list[HopfPoint]:
    """Hopf points of the open equilibrium between flows q_lo and q_hi [m^3/s].

    The branch is sampled on `flow_grid(q_lo, q_hi, n_flows)`; every interval whose two ends
    are both on the open branch, both with a complex pair, and whose pair real parts differ
    in sign is refined by Brent's method to FLOW_RTOL. A sign change across a regime change
    (lift-off, the stop) is not a Hopf point (see `regime_changes`); two crossings inside
    one grid interval are missed, so n_flows sets the resolution.
    """
    model = ValveModel(params)
    branch = equilibrium_branch(params, flow_grid(q_lo, q_hi, n_flows))
    g = branch.pair_growth_rate
    out = []
    for i in range(len(branch.q) - 1):
        if not (branch.regime[i] == branch.regime[i + 1] == 'open'):
            continue
        if not (np.isfinite(g[i]) and np.isfinite(g[i + 1])) or g[i] * g[i + 1] > 0.0:
            continue
        a, b = float(branch.q[i]), float(branch.q[i + 1])
        x_near = 0.5 * (branch.x[i] + branch.x[i + 1])
        if g[i] == 0.0:
            qh = a
        elif g[i + 1] == 0.0:
            continue                 # picked up as g[i] == 0 in the next interval
        else:
            qh = brentq(lambda s, xn=x_near: _pair_growth(model, s, xn), a, b,
                        xtol=FLOW_XTOL, rtol=FLOW_RTOL)
        eq, _ = _equilibrium(model, qh, x_near)
        lam = np.asarray(eq.eigenvalues)
        pair = _leading_pair(lam)
        others = np.delete(lam, np.argmin(np.abs(lam - pair)))
        others = others[np.abs(others - np.conj(pair)) > 0.0]
        dq = SLOPE_STEP * max(abs(qh), abs(b - a))
        slope = (_pair_growth(model, qh + dq, eq.x) - _pair_growth(model, qh - dq, eq.x)) \
            / (2.0 * dq)
        out.append(HopfPoint(
            q=float(qh), frequency_hz=pair.imag / (2.0 * math.pi),
            direction='destabilising' if g[i + 1] > g[i] else 'stabilising',
            slope=float(slope), growth_rate=pair.real, x=eq.x, p=eq.p, residual=eq.residual,
            other_growth_rate=float(np.max(others.real)) if others.size else -math.inf,
            bracket=(a, b)))
    return out


@dataclasses.dataclass(frozen=True)
class RegimeChange:
    """A flow where the equilibrium branch lifts off the seat or reaches the upper stop."""

    q: float                   #: flow rate [m^3/s]
    before: str                #: regime just below q ('seat', 'open' or 'upper')
    after: str                 #: regime just above q
    growth_before: float       #: Re of the least-damped eigenvalue just below q [1/s]
    growth_after: float        #: the same just above q [1/s]

    @property
    def q_lpm(self) -> float:
        """Flow rate [L/min]."""
        return float(si_to_lpm(self.q))

    @property
    def changes_stability(self) -> bool:
        """True when the equilibrium is stable on one side and unstable on the other."""
        return (self.growth_before < 0.0) != (self.growth_after < 0.0)


def regime_changes(params: ValveParams, q_lo: float, q_hi: float, *,
                   n_flows: int = DEFAULT_FLOWS) -> list[RegimeChange]:
    """Flows between q_lo and q_hi [m^3/s] where the branch's regime changes.

    Located by Brent's method on the lift minus the stop's position (continuous across the
    penalty contact), with the least-damped growth rate evaluated SIDE_STEP (relative)
    below and above the located flow.
    """
    model = ValveModel(params)
    branch = equilibrium_branch(params, flow_grid(q_lo, q_hi, n_flows))
    out = []
    for i in range(len(branch.q) - 1):
        before, after = str(branch.regime[i]), str(branch.regime[i + 1])
        if before == after:
            continue
        a, b = float(branch.q[i]), float(branch.q[i + 1])
        stop = params.lift_min if 'seat' in (before, after) else params.lift_max
        x_near = 0.5 * (branch.x[i] + branch.x[i + 1])

        def lift_off(s: float, stop: float = stop, x_near: float = x_near) -> float:
            return _equilibrium(model, s, x_near)[0].x - stop

        qc = brentq(lift_off, a, b, xtol=FLOW_XTOL, rtol=FLOW_RTOL)
        sides = equilibrium_branch(params, [max(a, qc * (1.0 - SIDE_STEP)),
                                            min(b, qc * (1.0 + SIDE_STEP))])
        out.append(RegimeChange(q=float(qc), before=before, after=after,
                                growth_before=float(sides.growth_rate[0]),
                                growth_after=float(sides.growth_rate[1])))
    return out


@dataclasses.dataclass(frozen=True)
class HopfCurve:
    """Hopf points over a second parameter: points[j] are those at values[j]."""

    name: str                              #: the ValveParams field varied
    values: NDArray[np.float64]            #: its values (in the field's SI unit)
    points: tuple[tuple[HopfPoint, ...], ...]

    def rows(self) -> list[dict[str, Any]]:
        """One dict per Hopf point: the value, q [m^3/s], q_lpm, frequency_hz, direction."""
        return [{self.name: float(v), 'q': h.q, 'q_lpm': h.q_lpm,
                 'frequency_hz': h.frequency_hz, 'direction': h.direction}
                for v, pts in zip(self.values, self.points, strict=True) for h in pts]


def hopf_curve(params: ValveParams, name: str, values: Any, q_lo: float, q_hi: float, *,
               n_flows: int = DEFAULT_FLOWS) -> HopfCurve:
    """`hopf_points(params with name = v, q_lo, q_hi)` for each v in values.

    name is a numeric ValveParams field (e.g. 'pretension' [N], 'mass' [kg], 'damping'
    [N s/m]); each value is validated by ValveParams (ParameterError when out of bounds).
    """
    fields = {f.name: f for f in dataclasses.fields(ValveParams)}
    if name not in fields or isinstance(getattr(params, name), (str, bool)):
        raise ValueError(f'{name!r} is not a numeric ValveParams field')
    values = np.atleast_1d(np.asarray(values, dtype=float))
    pts = tuple(tuple(hopf_points(params.replace(**{name: float(v)}), q_lo, q_hi,
                                  n_flows=n_flows)) for v in values)
    return HopfCurve(name=name, values=values, points=pts)
