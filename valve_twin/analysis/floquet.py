"""Periodic orbits of the valve at a constant flow by shooting, and their Floquet multipliers.

The module itself is pure (numpy); its functions import the compiled integrators
(`valve_twin.integrate`) when called. Units: flow q [m^3/s], state y = (x [m], v [m/s],
p [Pa]), period T [s], frequencies [Hz]; multipliers are dimensionless.

Shooting: the unknowns are the lift x0 and pressure p0 at a lift maximum (the phase
condition v0 = 0 fixes the point on the orbit) and the period T; Newton's method drives
phi_T(x0, 0, p0) - (x0, 0, p0) to zero, its Jacobian the columns of M - I for x0 and p0
and f(phi_T) for T. The monodromy M = d phi_T / d y0 comes from the variational equations
integrated with the state (`integrate.tangent_flow`, RODAS4 with the analytic Jacobian)
or, as an independent check, from central differences of phi_T (`monodromy_by_differences`,
plain integrations only). At the converged orbit the eigenvalues of M are the Floquet
multipliers: one is 1 (the direction along the orbit), the others decide stability
(inside the unit circle: an orbitally stable cycle).

Non-smooth contact: the stops are penalty springs, so the vector field stays continuous
across x = lift_min and x = lift_max (only its Jacobian jumps). For a continuous field
the saltation matrix of a transversal crossing is the identity, and the variational
monodromy stays valid on a cycle that strikes a stop, provided every crossing is
transversal (a grazing cycle, tangent to a stop, has no monodromy). The finite-difference
monodromy checks this where a cycle touches a stop (`tests/analysis/test_floquet.py`).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import ValveModel

SHOOT_RTOL = 1e-10
"""Relative tolerance of every integration over one period."""
CLOSURE_TOL = 1e-9
"""Newton stops when the scaled closure |phi_T(y0) - y0| / scale is below this."""
SAMPLES_PER_PERIOD = 4096
"""Lift samples per period for the orbit's lift range (x_min, x_max)."""
DEGENERATE_SWING = 1e-6
"""A converged 'orbit' whose lift range is below this fraction of the stroke is the
equilibrium (any T closes it), and is rejected."""
FD_RELATIVE_STEP = 1e-6
"""Central-difference step of `monodromy_by_differences`, relative to each component's scale."""


@dataclasses.dataclass(frozen=True)
class PeriodicOrbit:
    """A periodic orbit at constant flow q, located by shooting.

    y0: the orbit's point at a lift maximum (v = 0) [m, m/s, Pa]; period [s]; monodromy
    (3, 3): d phi_T / d y0 in SI units; multipliers: its eigenvalues, by descending
    modulus; closure: the scaled |phi_T(y0) - y0| at the end; x_min, x_max: the lift
    range over one period [m]; touches_seat / touches_upper: the orbit reaches a stop
    (there the multipliers hold only for transversal crossings, see the module doc).
    """

    q: float
    y0: np.ndarray
    period: float
    monodromy: np.ndarray
    multipliers: np.ndarray
    closure: float
    iterations: int
    x_min: float
    x_max: float
    touches_seat: bool
    touches_upper: bool

    @property
    def frequency_hz(self) -> float:
        """1 / period [Hz]."""
        return 1.0 / self.period

    @property
    def trivial_multiplier(self) -> complex:
        """The multiplier nearest to 1 (the direction along the orbit)."""
        return complex(self.multipliers[np.argmin(np.abs(self.multipliers - 1.0))])

    @property
    def nontrivial_multipliers(self) -> np.ndarray:
        """The two multipliers other than the trivial one, by descending modulus."""
        i = int(np.argmin(np.abs(self.multipliers - 1.0)))
        return np.delete(self.multipliers, i)

    @property
    def stable(self) -> bool:
        """Whether the nontrivial multipliers lie inside the unit circle."""
        return bool(np.all(np.abs(self.nontrivial_multipliers) < 1.0))

    @property
    def floquet_exponents(self) -> np.ndarray:
        """ln |mu| / T of the nontrivial multipliers [1/s] (negative: attracting)."""
        with np.errstate(divide='ignore'):
            return np.log(np.abs(self.nontrivial_multipliers)) / self.period


def _scale(model: ValveModel) -> np.ndarray:
    from valve_twin.integrate.valve_tangent import valve_scale
    return valve_scale(model)


def flow_map(model: ValveModel, q: float, y0, period: float, *,
             rtol: float = SHOOT_RTOL) -> tuple[np.ndarray, np.ndarray, float, float]:
    """phi_T(y0) and its monodromy d phi_T / d y0 by the variational equations.

    Returns (y_T, M (3, 3) in SI units, lowest lift [m], highest lift [m]; the lift range
    from SAMPLES_PER_PERIOD samples over the period).
    """
    from valve_twin.integrate.tangent_flow import MODE_NONE, TangentFlow
    from valve_twin.integrate.valve_tangent import valve_tangent_system
    system = valve_tangent_system(model, constant_flow(q), rtol=rtol)
    scale = system.scale
    flow = TangentFlow(system, np.asarray(y0, dtype=float), np.diag(scale), rtol=rtol,
                       sample_dt=period / SAMPLES_PER_PERIOD)
    out = flow.run(np.array([period]), MODE_NONE)
    at_end = np.isclose(out.samples_t, period, rtol=1e-9, atol=0.0)
    if not at_end.any():
        raise RuntimeError(f'no sample at the period end {period:.6g} s')
    j = int(np.flatnonzero(at_end)[-1])
    y_t = out.samples_y[j].copy()
    m = out.samples_w[j] / scale[None, :]
    xs = out.samples_y[:j + 1, 0]
    return y_t, m, float(xs.min()), float(xs.max())


def _end_state(model: ValveModel, q: float, y0, period: float, rtol: float) -> np.ndarray:
    """phi_T(y0) by a plain RODAS4 run (no variational equations)."""
    from valve_twin.integrate.session import simulate_rodas
    traj = simulate_rodas(model, constant_flow(q), period, y0=tuple(y0), rate_hz=1.0 / period,
                          rtol=rtol)
    if not math.isclose(traj.t[-1], period, rel_tol=1e-9):
        raise RuntimeError(f'the run ended at {traj.t[-1]:.6g} s, not at {period:.6g} s')
    return traj.y[-1].copy()


def monodromy_by_differences(model: ValveModel, q: float, y0, period: float, *,
                             rel_step: float = FD_RELATIVE_STEP,
                             rtol: float = SHOOT_RTOL) -> np.ndarray:
    """d phi_T / d y0 (3, 3) [SI] by central differences of plain integrations.

    Each column is (phi_T(y0 + h e_j) - phi_T(y0 - h e_j)) / 2h with h = rel_step times the
    component's scale (stroke, 10 m/s, 1 MPa). Independent of the variational equations;
    across a stop impact it holds as long as both perturbed orbits cross the stop.
    """
    scale = _scale(model)
    y0 = np.asarray(y0, dtype=float)
    m = np.empty((3, 3))
    for j in range(3):
        h = rel_step * scale[j]
        plus, minus = y0.copy(), y0.copy()
        plus[j] += h
        minus[j] -= h
        m[:, j] = (_end_state(model, q, plus, period, rtol)
                   - _end_state(model, q, minus, period, rtol)) / (2.0 * h)
    return m


def section_crossings(t: np.ndarray, y: np.ndarray, level: float | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """Crossings of a Poincare section by a sampled run: (times [s], states (k, 3)).

    level None: the lift maxima (v changes sign from + to -; v set to 0); else the
    downward crossings of the lift level [m] (x set to level). Located by linear
    interpolation between the two samples.
    """
    if level is None:
        g, fixed, value = y[:, 1], 1, 0.0
    else:
        g, fixed, value = y[:, 0] - level, 0, float(level)
    i = np.flatnonzero((g[:-1] > 0.0) & (g[1:] <= 0.0))
    w = g[i] / (g[i] - g[i + 1])
    times = t[i] + w * (t[i + 1] - t[i])
    states = y[i] + w[:, None] * (y[i + 1] - y[i])
    states[:, fixed] = value
    return times, states


def guess_from_run(model: ValveModel, q: float, y_start, duration: float, *,
                   level: float | None = None, crossings_per_period: int = 1,
                   rate_hz: float = 2e6, rtol: float = 1e-8) -> tuple[np.ndarray, float]:
    """A starting point for `find_periodic_orbit`: simulate `duration` s from y_start and
    take the last section crossing (`section_crossings` with `level`) and the time since
    the crossing `crossings_per_period` earlier [s] (more than 1 for an orbit that crosses
    the section several times per period, e.g. a period-2 cycle).
    """
    from valve_twin.integrate.session import simulate_rodas
    traj = simulate_rodas(model, constant_flow(q), duration, y0=tuple(y_start),
                          rate_hz=rate_hz, rtol=rtol)
    times, states = section_crossings(traj.t, traj.y, level)
    k = int(crossings_per_period)
    if times.size < 3 * k + 1:
        raise ValueError(f'only {times.size} section crossings in {duration} s: no cycle '
                         'to shoot from')
    return states[-1], float(times[-1] - times[-1 - k])


def find_periodic_orbit(model: ValveModel, q: float, y_guess, period_guess: float, *,
                        section: str = 'lift_max', max_iterations: int = 12,
                        tol: float = CLOSURE_TOL, rtol: float = SHOOT_RTOL) -> PeriodicOrbit:
    """The periodic orbit through y_guess's section point with period near period_guess.

    section 'lift_max': the phase condition v0 = 0, unknowns (x0, p0, T); 'lift_level':
    x0 = y_guess[0] is kept, unknowns (v0, p0, T) (for a cycle whose lift maxima lie in
    contact with the upper stop, where the state changes on the contact's microsecond
    scale; take the level in free flight). Newton's method with the variational
    monodromy (see the module doc), each period step limited to 20 % of T. Raises
    RuntimeError if the closure does not fall below `tol` within `max_iterations`.
    """
    if section not in ('lift_max', 'lift_level'):
        raise ValueError(f"section = {section!r} must be 'lift_max' or 'lift_level'")
    fixed = 1 if section == 'lift_max' else 0
    free = [j for j in range(3) if j != fixed]
    scale = _scale(model)
    y = np.asarray(y_guess, dtype=float).copy()
    if fixed == 1:
        y[1] = 0.0
    period = float(period_guess)
    closure = math.inf
    eye = np.eye(3)
    for it in range(1, max_iterations + 1):
        y_t, m, x_lo, x_hi = flow_map(model, q, y, period, rtol=rtol)
        r = (y_t - y) / scale
        closure = float(np.linalg.norm(r))
        if closure < tol:
            if x_hi - x_lo < DEGENERATE_SWING * model.params.stroke:
                raise RuntimeError(f'shooting converged to the equilibrium at q = {q:.6g} '
                                   f'm^3/s (lift range {x_hi - x_lo:.3g} m), not a cycle')
            mult = np.linalg.eigvals(m)
            mult = mult[np.argsort(-np.abs(mult))]
            p = model.params
            return PeriodicOrbit(q=float(q), y0=y, period=period, monodromy=m,
                                 multipliers=mult, closure=closure, iterations=it,
                                 x_min=x_lo, x_max=x_hi,
                                 touches_seat=bool(x_lo <= p.lift_min),
                                 touches_upper=bool(x_hi >= p.lift_max))
        f_t = np.asarray(model.rhs(y_t, q), dtype=float)
        jac = np.column_stack([(m[:, free[0]] - eye[:, free[0]]) * scale[free[0]] / scale,
                               (m[:, free[1]] - eye[:, free[1]]) * scale[free[1]] / scale,
                               f_t / scale])
        step = np.linalg.solve(jac, -r)            # in (scale units, scale units, s)
        factor = min(1.0, 0.2 * period / abs(step[2])) if step[2] else 1.0
        y[free[0]] += factor * step[0] * scale[free[0]]
        y[free[1]] += factor * step[1] * scale[free[1]]
        period += factor * step[2]
    raise RuntimeError(f'shooting did not converge in {max_iterations} iterations at '
                       f'q = {q:.6g} m^3/s (closure {closure:.3g})')


def orbit_from_run(model: ValveModel, q: float, y_start, duration: float, *,
                   level: float | None = None, crossings_per_period: int = 1,
                   **kwargs) -> PeriodicOrbit:
    """`guess_from_run` then `find_periodic_orbit` on the same section (further keyword
    arguments passed on to `find_periodic_orbit`)."""
    y_guess, period = guess_from_run(model, q, y_start, duration, level=level,
                                     crossings_per_period=crossings_per_period)
    section = 'lift_max' if level is None else 'lift_level'
    return find_periodic_orbit(model, q, y_guess, period, section=section, **kwargs)


def orbit_family(model: ValveModel, flows, first: PeriodicOrbit, *,
                 section: str = 'lift_max', rerun_periods: float = 40.0,
                 max_skips: int = 5, **kwargs) -> list[PeriodicOrbit]:
    """Natural-parameter continuation: the orbit at each flow [m^3/s] of `flows` in turn,
    Newton started from the previous flow's orbit (`first` for the first flow). Where
    that fails (across a grazing the orbit changes non-smoothly), Newton restarts from
    a run of rerun_periods periods from the previous orbit's point; where that fails too
    the flow is skipped (the next one starts from the last orbit found), and the family
    ends after max_skips flows in a row are skipped. Returns the orbits found, in order
    (a skipped flow has none)."""
    out: list[PeriodicOrbit] = []
    previous = first
    level = None if section == 'lift_max' else float(first.y0[0])
    skipped = 0
    for q in flows:
        q = float(q)
        try:
            previous = find_periodic_orbit(model, q, previous.y0, previous.period,
                                           section=section, **kwargs)
        except RuntimeError:
            try:
                y, period = guess_from_run(model, q, previous.y0,
                                           rerun_periods * previous.period, level=level)
                previous = find_periodic_orbit(model, q, y, period, section=section,
                                               **kwargs)
            except (RuntimeError, ValueError):
                skipped += 1
                if skipped >= max_skips:
                    break
                continue
        skipped = 0
        out.append(previous)
    return out


def family_crossings(family: list[PeriodicOrbit], quantity, level: float = 0.0
                     ) -> list[float]:
    """Flows [m^3/s] along an orbit family where quantity(orbit) - level changes sign,
    by linear interpolation between neighbouring orbits. E.g. the seat grazing,
    quantity = lambda o: o.x_min - lift_min; a flip (period doubling) of a real leading
    multiplier, quantity = lambda o: o.nontrivial_multipliers[0].real, level = -1."""
    values = np.array([float(quantity(o)) for o in family]) - level
    flows = np.array([o.q for o in family])
    out = []
    for i in np.flatnonzero(np.signbit(values[:-1]) != np.signbit(values[1:])):
        w = values[i] / (values[i] - values[i + 1])
        out.append(float(flows[i] + w * (flows[i + 1] - flows[i])))
    return out
