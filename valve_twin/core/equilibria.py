"""Equilibria of the valve: the paper's closed-form cases and a general full-model solver.

Pure module (numpy + scipy). Two routes, checked against each other in the tests:

* `analytic_equilibrium` - the paper's Sec. 3A: the force balance (2A-12) with the flow
  balance (2A-13) gives the cubic (2A-14). Cases 1 and 2 (no impact, with or without
  pretension) are its real roots inside the stroke; case 3 is the pseudo-equilibrium on a
  stop (2A-18). The cubic is solved as a polynomial (companion-matrix eigenvalues, then
  Newton polishing), never with the paper's rounded closed-form constants. Eq. (2A-16) as
  printed has a typo: its y1^2 coefficient must read (2fg - ah + e f^2).
* `solve_equilibria` - every root of f(y) = 0 of the full model (any discharge law,
  regularised root, penalty stops), bracketed on a grid in x and polished by Newton.
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray
from scipy.optimize import brentq

from valve_twin.core import kernels as kn
from valve_twin.core.model import ValveModel

PRESSURE_ITERATIONS = 120      # safeguarded Newton steps on p, at most (bisection's 110
                               # halvings take the bracket below an ulp of any p)
PRESSURE_ULPS = 4.0            # a Newton step this small (in ulps of p) ends the search
GRID_POINTS = 2000             # grid in x over the stroke used to bracket force roots
NEWTON_STEPS = 8               # polishing steps of the 2-D (x, p) Newton iteration
REAL_ROOT_TOL = 1e-7           # |imag| / |root| below which a cubic root counts as real


@dataclasses.dataclass(frozen=True)
class Equilibrium:
    """A fixed point y_e = (x, 0, p) of the valve at flow q, with its linear stability."""

    x: float                   #: lift [m]
    p: float                   #: gauge pressure [Pa]
    q: float                   #: flow rate [m^3/s]
    residual: float            #: dimensionless |f(y_e)| (ValveModel.residual_scaled)
    eigenvalues: NDArray[np.complex128]   #: of the Jacobian at y_e [1/s]
    on_stop: str | None        #: 'seat', 'upper' or None

    @property
    def y(self) -> NDArray[np.float64]:
        """State vector (x, v, p)."""
        return np.array([self.x, 0.0, self.p])

    @property
    def stable(self) -> bool:
        """True when every eigenvalue has a negative real part."""
        return bool(np.max(self.eigenvalues.real) < 0.0)


@dataclasses.dataclass(frozen=True)
class AnalyticEquilibrium:
    """The paper's closed-form equilibrium: case, (x, p) and every real root of the cubic."""

    x: float                   #: lift [m]
    p: float                   #: gauge pressure [Pa] from Eq. (2A-13)
    case: str                  #: 'case1', 'case2', 'case3-upper' or 'case3-lower'
    real_roots: tuple[float, ...]   #: all real roots of the cubic, as lifts [m]


def describe_point(model: ValveModel, x: float, p: float, q: float) -> Equilibrium:
    """Residual, eigenvalues and stop flag of the state (x, 0, p) at flow q."""
    y = np.array([x, 0.0, p])
    on_stop = ('seat' if x <= model.params.lift_min
               else 'upper' if x >= model.params.lift_max else None)
    return Equilibrium(x=float(x), p=float(p), q=float(q),
                       residual=model.residual_scaled(y, q),
                       eigenvalues=np.linalg.eigvals(model.jacobian(y)), on_stop=on_stop)


def cubic_coefficients(model: ValveModel, q: float) -> NDArray[np.float64]:
    """Coefficients (highest power first) of Eq. (2A-14) in z = x - x_1, times k.

    With a' = 2 C_f (S C_d,v)^2 / A_p, e' = F_0 + k x_1, f = C_d,v S, g = C_d,b A_b and
    h = rho q^2 / 2 (the paper's a, b, c, e times k, so k = 0 stays well defined)::

        k f^2 z^3 + (2 k f g - a' h + e' f^2) z^2 + (k g^2 + 2 e' f g) z + (e' g^2 - A_p h) = 0

    which is -(f z + g)^2 times the force balance. With e' = 0 this is case 1 (Eq. 2A-15);
    otherwise case 2 (Eq. 2A-16 with its y1^2 coefficient corrected to 2fg - ah + e f^2).
    """
    prm = model.params
    k = prm.spring_stiffness
    f = prm.cd_valve_max * prm.perimeter
    g = prm.cd_bleed_max * prm.bleed_area
    h = 0.5 * prm.density * q * q
    a_ = 2.0 * prm.momentum_coefficient * f * f / prm.pressure_area
    e_ = prm.pretension + k * prm.lift_min
    return np.array([k * f * f, 2 * k * f * g - a_ * h + e_ * f * f,
                     k * g * g + 2 * e_ * f * g, e_ * g * g - prm.pressure_area * h])


def _real_roots(coeffs: NDArray[np.float64]) -> list[float]:
    roots = np.roots(coeffs)
    real = [r.real for r in roots if abs(r.imag) <= REAL_ROOT_TOL * max(abs(r), 1e-300)]
    deriv = np.polyder(coeffs)
    polished = []
    for z in real:
        for _ in range(3):          # Newton polishing against the companion-matrix error
            d = np.polyval(deriv, z)
            if d == 0.0:
                break
            z = z - np.polyval(coeffs, z) / d
        polished.append(float(z))
    return sorted(polished)


def analytic_equilibrium(model: ValveModel, q: float) -> AnalyticEquilibrium:
    """The paper's equilibrium (Sec. 3A) at flow q [m^3/s], constant discharge coefficients.

    Uses the exact orifice root (no regularisation) and C_d = C_d,max, as the paper does.
    A root inside the stroke is case 1 or 2; otherwise the valve rests on the stop that
    the force balance pushes it onto (case 3, Eq. 2A-18). For q <= 0 the valve is seated.
    """
    prm = model.params
    f = prm.cd_valve_max * prm.perimeter
    g = prm.cd_bleed_max * prm.bleed_area
    stroke = prm.stroke

    def pressure(z: float) -> float:
        area = f * z + g
        return float(np.sign(q) * 0.5 * prm.density * (q / area) ** 2) if area > 0 else np.nan

    if q <= 0.0:
        return AnalyticEquilibrium(prm.lift_min, pressure(0.0), 'case3-lower', ())
    coeffs = cubic_coefficients(model, q)
    roots = _real_roots(coeffs)
    inside = [z for z in roots if 0.0 <= z <= stroke]
    smooth_case = 'case1' if prm.pretension == 0.0 and prm.lift_min == 0.0 else 'case2'
    all_x = tuple(z + prm.lift_min for z in roots)
    if inside:
        z = inside[0]
        return AnalyticEquilibrium(z + prm.lift_min, pressure(z), smooth_case, all_x)
    # poly(z) = -(f z + g)^2 F(z): a negative value at the stroke means an opening force there.
    if np.polyval(coeffs, stroke) < 0.0:
        return AnalyticEquilibrium(prm.lift_max, pressure(stroke), 'case3-upper', all_x)
    return AnalyticEquilibrium(prm.lift_min, pressure(0.0), 'case3-lower', all_x)


def pressure_for_flow(model: ValveModel, x: NDArray[np.float64], q: float) -> NDArray[np.float64]:
    """Pressure p(x) [Pa] at which Q_v(x, p) + Q_b(p) = q, for each lift in x (vectorised).

    Total orifice flow is strictly increasing in p for any discharge law, so a bracket
    [0, bound] of |p| holds one root; Newton's method on it, with the analytic dQ/dp of the
    kernels, is kept inside the bracket (a step that leaves it bisects instead) and stops
    where its steps fall below PRESSURE_ULPS units in the last place of p: 6-7 iterations
    from 7 to 500 L/min, 12 at 1e-9 m^3/s (63 with the tanh law, whose coefficient
    vanishes with the flow), where 110 bisections took the bracket below an ulp. The
    root-finder of the force balance (`solve_equilibria`) calls it for each trial lift.
    NaN where no pressure passes q (closed valve, no bleed, q != 0).
    """
    x = np.atleast_1d(np.asarray(x, dtype=float))
    pv = model.pv
    if q == 0.0:
        return np.zeros_like(x)
    prm = model.params
    area = prm.cd_valve_max * prm.perimeter * np.maximum(x - prm.lift_min, 0.0) \
        + prm.cd_bleed_max * prm.bleed_area
    with np.errstate(divide='ignore'):
        bound = np.maximum(2.0 * prm.density * (q / area) ** 2,
                           10.0 * prm.pressure_regularisation)
    bound = np.where(np.isfinite(bound), bound, 1e12)
    sign = np.sign(q)

    def excess(a: NDArray[np.float64]) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Excess flow sign(q) (Q_v + Q_b) - |q| [m^3/s] at p = sign(q) a, and its slope
        in a [m^3/(s Pa)]: it increases with a, through zero at the root."""
        q_v, q_b, _, _, dqv_dp, dqb_dp, _, _ = kn.fluid_terms(x, sign * a, pv)
        return sign * (q_v + q_b) - abs(q), dqv_dp + dqb_dp

    for _ in range(40):                     # widen until the bracket holds q (tanh law)
        short = excess(bound)[0] < 0.0
        if not short.any():
            break
        bound = np.where(short, bound * 10.0, bound)
    lo, hi = np.zeros_like(x), bound.copy()
    a = 0.5 * (lo + hi)
    for _ in range(PRESSURE_ITERATIONS):
        g, slope = excess(a)
        lo, hi = np.where(g < 0.0, a, lo), np.where(g > 0.0, a, hi)
        with np.errstate(divide='ignore', invalid='ignore'):
            newton = a - g / slope
        inside = (newton > lo) & (newton < hi)            # False for NaN too
        step = np.where(g == 0.0, a, np.where(inside, newton, 0.5 * (lo + hi)))
        converged = np.abs(step - a) <= PRESSURE_ULPS * np.spacing(np.maximum(a, step))
        a = step
        if converged.all():
            break
    return np.where(excess(bound)[0] >= 0.0, sign * a, np.nan)


def _force_along_balance(model: ValveModel, x: NDArray[np.float64], q: float):
    p = pressure_for_flow(model, x, q)
    return kn.net_force(x, 0.0, p, model.pv), p


def _polish(model: ValveModel, x: float, p: float, q: float) -> tuple[float, float]:
    """Newton on (v' = 0, p' = 0) in (x, p) with the analytic Jacobian; keeps the best."""
    best = (model.residual_scaled(np.array([x, 0.0, p]), q), x, p)
    for _ in range(NEWTON_STEPS):
        y = np.array([x, 0.0, p])
        _, dv, dp = model.rhs(y, q)
        jac = model.jacobian(y)
        sub = np.array([[jac[1, 0], jac[1, 2]], [jac[2, 0], jac[2, 2]]])
        try:
            dx_, dp_ = np.linalg.solve(sub, [-dv, -dp])
        except np.linalg.LinAlgError:
            break
        x, p = x + dx_, p + dp_
        res = model.residual_scaled(np.array([x, 0.0, p]), q)
        if res < best[0]:
            best = (res, x, p)
    return best[1], best[2]


def solve_equilibria(model: ValveModel, q: float) -> list[Equilibrium]:
    """Every equilibrium of the full model at flow q [m^3/s], sorted by lift.

    The force balance along the flow balance, F(x) = net force at (x, 0, p(x)), is sampled
    over the stroke and a margin beyond each stop wide enough for the penalty contact to
    balance the largest force; each sign change is refined by Brent's method and polished
    by Newton's method in (x, p).
    """
    prm = model.params
    x1, x2 = prm.lift_min, prm.lift_max
    # the largest pressure balancing q: at the seat, or just off it when there is no bleed
    p_top = np.nanmax(pressure_for_flow(model, np.array([x1, x1 + 1e-6 * prm.stroke]), q))
    if not np.isfinite(p_top):
        return []
    force_scale = prm.pretension + prm.spring_stiffness * max(abs(x1), abs(x2)) \
        + prm.pressure_area * abs(p_top) + 1.0
    margin = max(10.0 * force_scale / prm.impact_stiffness, 1e-12)
    outside = np.geomspace(1e-3 * margin, margin, 60)
    grid = np.unique(np.concatenate([x1 - outside, np.linspace(x1, x2, GRID_POINTS),
                                     x2 + outside]))
    force, _ = _force_along_balance(model, grid, q)
    sign = np.sign(force)
    found = []
    for i in np.flatnonzero(sign[:-1] * sign[1:] <= 0):
        if sign[i] == 0.0:
            xr = grid[i]
        elif sign[i + 1] == 0.0:
            continue                       # picked up as sign[i] == 0 at the next index
        else:
            xr = brentq(lambda s: _force_along_balance(model, np.array([s]), q)[0][0],
                        grid[i], grid[i + 1], xtol=1e-18, rtol=4 * np.finfo(float).eps)
        pr = pressure_for_flow(model, np.array([xr]), q)[0]
        found.append(describe_point(model, *_polish(model, xr, pr, q), q))
    return sorted(found, key=lambda e: e.x)


def primary_equilibrium(equilibria: list[Equilibrium]) -> Equilibrium | None:
    """The equilibrium to report when there are several: the stable one of smallest lift."""
    if not equilibria:
        return None
    stable = [e for e in equilibria if e.stable]
    return (stable or equilibria)[0]
