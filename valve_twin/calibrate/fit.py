"""Least-squares fit of model parameters to a rig recording, with honest intervals (pure:
numpy, scipy). docs/calibration.md explains the method; in short:

The residuals are the measured pressure (and lift, when recorded) minus the twin's
prediction (`shooting.predict`), on the samples the layout compares, each over its
signal's noise std. The unknowns are the chosen parameters as logarithms (positive, they
span decades), the pressure's offset [Pa] and drift [Pa/s], the lift's offset [m] and the
flow steps' times [s]. scipy's trust-region least squares finds them in stages: the
parameters that set the equilibria on the settled samples (the dynamic ones held), every
parameter on every compared sample (the steps held where the pressure timed them), the
steps' times on a grid, then everything, REWEIGHTS more times with each signal's std
re-estimated from its residuals.

The covariance is A⁻¹ (JᵀWJ + (JᵀJ_u)(JᵀJ_u)ᵀ) A⁻¹, A = JᵀJ, W the sensor noise's share of
each signal's residual variance and J_u the residuals' change for one std of each flow
line's level and slope (`input_columns`): the flow is an input with an error of its own.
A parameter whose log-std exceeds UNIDENTIFIABLE_LOG_SD is reported not identifiable,
held at its start and the others fitted again.

A fit whose residual std exceeds a signal's sensor noise by more than MISFIT_SUSPECT has
most likely ended in another minimum (a correlated shift of damping, pretension and the
flow-area factor, bench/calibration_coverage.py): the stages are run once more from its
own estimate, and the better of the two (the smaller largest misfit) is kept. One that
still exceeds it is reported `suspect`: its intervals do not hold.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Callable

import numpy as np
from scipy.optimize import least_squares

from valve_twin.calibrate.pieces import (CLEAR_STEP_SNR, CLEAR_STEP_WINDOW_S, Layout,
                                         with_step_times)
from valve_twin.calibrate.shooting import Filters, predict
from valve_twin.core.params import ValveParams

REWEIGHTS = 1
DYNAMIC = ('damping', 'compressibility', 'mass', 'control_volume')
"""Parameters that act on the motion only, not on the equilibria: held in the first stage."""
QUIET_S = 10e-3
"""[s] the first stage compares each piece from this long after its compare time, when a
step's ringing (which the dynamic parameters set) has died down."""
HAC_LAG_S = 20e-3                #: [s] the Newey-West window
UNIDENTIFIABLE_LOG_SD = 0.35     #: log-std above which a parameter is not identifiable
Z95 = 1.959963984540054
LOG_BOUND = math.log(20.0)       #: each parameter may move a factor 20 from its start
MISFIT_SUSPECT = 1.1
"""Residual std over sensor noise std above which a fit is taken for another minimum: a
fit in the right one explains the noise to within the flow's own error (0.98 on both
signals of the coverage bench's rig), one in another shows 1.08-1.43."""


@dataclasses.dataclass(frozen=True)
class Signals:
    """The measured signals: pressure (tp [s], p [Pa]) and lift (tx [s], x [m]) or None."""

    tp: np.ndarray
    p: np.ndarray
    tx: np.ndarray | None = None
    x: np.ndarray | None = None


@dataclasses.dataclass(frozen=True)
class Fit:
    """The result of one fit.

    `values` the fitted parameters [SI]; `log_sd` their std in log (relative) terms;
    `interval` each 95 % interval [SI]; `identifiable` per parameter; `fixed` the
    parameters held at their start (not identifiable); `nuisance` the sensors' offsets and
    drift [SI] with their stds; `sigma` each signal's std from the residuals [SI];
    `chi2` the sum of squared normalised residuals; `n` their number; `correlation` of the
    fitted parameters (in `names` order); `information` each parameter's share of Fisher
    information by the kind of piece it came from; `params` the fitted ValveParams;
    `prediction` (p, x, p_mask, x_mask) at the fit.
    """

    names: tuple[str, ...]
    values: dict[str, float]
    log_sd: dict[str, float]
    interval: dict[str, tuple[float, float]]
    identifiable: dict[str, bool]
    fixed: tuple[str, ...]
    nuisance: dict[str, tuple[float, float]]
    sigma: dict[str, float]
    chi2: float
    n: int
    correlation: np.ndarray
    information: dict[str, dict[str, float]]
    params: ValveParams
    prediction: tuple
    evaluations: int
    log_sd_hac: dict[str, float] = dataclasses.field(default_factory=dict)
    """The log-stds from the residuals' own correlation (Newey-West), for comparison."""
    layout: Layout | None = None
    """The layout at the fit: the flow steps at their fitted times."""
    step_time_sd: tuple[float, ...] = ()
    """[s] std of each step's fitted time (inf: no compared sample sees it)."""
    misfit: dict[str, float] = dataclasses.field(default_factory=dict)
    """Each signal's residual std over its sensor noise std."""
    restarted: bool = False          #: the stages were run again from the first estimate
    suspect: bool = False            #: the misfit still exceeds MISFIT_SUSPECT


def _inverse(a: np.ndarray, rcond: float = 1e-12) -> tuple[np.ndarray, np.ndarray]:
    """Inverse of the symmetric information matrix `a` on the directions the data see
    (eigenvalues above rcond times the largest), and which unknowns lean on a direction
    they do not (an eigenvector component above 0.1): those have no finite std."""
    w, v = np.linalg.eigh(a)
    seen = w > rcond * max(float(w.max()), 1e-300)
    inv = (v[:, seen] / w[seen]) @ v[:, seen].T
    unseen = np.any(np.abs(v[:, ~seen]) > 0.1, axis=1) if (~seen).any() \
        else np.zeros(a.shape[0], bool)
    return inv, unseen


def _hac(g: np.ndarray, lags: int) -> np.ndarray:
    """Newey-West estimate of sum_ij g_i g_jᵀ over |i - j| <= lags (Bartlett weights)."""
    out = g.T @ g
    for lag in range(1, min(lags, g.shape[0] - 1) + 1):
        w = 1.0 - lag / (lags + 1.0)
        cross = g[lag:].T @ g[:-lag]
        out += w * (cross + cross.T)
    return out


class Problem:
    """The residual function of a fit of `names` from `start` (ValveParams)."""

    def __init__(self, start: ValveParams, names: tuple[str, ...], lay: Layout,
                 signals: Signals, filters: Filters) -> None:
        self.start, self.names, self.lay = start, names, lay
        self.signals, self.filters = signals, filters
        self.has_x = signals.x is not None
        self.sigma = {'p': lay.sigma['p'], 'x': lay.sigma.get('x', 1.0)}
        self.evaluations = 0
        self.last = None
        self.quiet_s = 0.0          #: [s] compare each piece from this long after t_compare
        self.n_steps = len(lay.steps)   #: the steps' times are unknowns too (last in z)

    def params(self, theta: np.ndarray) -> ValveParams:
        return self.start.replace(**{n: float(math.exp(v)) for n, v in
                                     zip(self.names, theta[:len(self.names)], strict=True)})

    def unpack(self, z: np.ndarray) -> tuple[float, float, float]:
        k = len(self.names)
        return float(z[k]), float(z[k + 1]), float(z[k + 2]) if self.has_x else 0.0

    def residual(self, z: np.ndarray) -> np.ndarray:
        """Pressure residuals, then lift residuals, each over its noise std."""
        self.evaluations += 1
        s = self.signals
        lay = self.layout_for(z)
        p_pred, x_pred, pm, xm = predict(self.params(z), lay, s.tp, s.tx, self.filters)
        offset, drift, x_offset = self.unpack(z)
        if self.quiet_s > 0:
            pm = pm & self._settled(lay, s.tp)
            xm = None if xm is None else xm & self._settled(lay, s.tx)
        rp = (s.p - p_pred - offset - drift * s.tp)[pm] / self.sigma['p']
        self.last = (p_pred, x_pred, pm, xm)
        if not self.has_x:
            return rp
        rx = (s.x - x_pred - x_offset)[xm] / self.sigma['x']
        return np.concatenate([rp, rx])

    def layout_for(self, z: np.ndarray) -> Layout:
        """The layout with the steps at the times z holds."""
        if not self.n_steps:
            return self.lay
        return with_step_times(self.lay, z[-self.n_steps:])

    def step_bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(start, lower, upper) of the steps' times [s]."""
        st = self.lay.steps
        lower = np.array([s.t_before + 2e-6 for s in st])
        upper = np.array([s.t_after - 2e-6 for s in st])
        for i, s in enumerate(st):           # the pressure times a clear step itself
            if s.snr >= CLEAR_STEP_SNR:
                reach = max(CLEAR_STEP_WINDOW_S, 5.0 * s.t_sd)
                lower[i] = max(lower[i], s.t - reach)
                upper[i] = min(upper[i], s.t + reach)
        return np.clip([s.t for s in st], lower, upper), lower, upper

    def _settled(self, lay: Layout, t: np.ndarray) -> np.ndarray:
        keep = np.zeros(t.shape, bool)
        for piece in lay.pieces:
            keep |= (t >= piece.t_compare + self.quiet_s) & (t <= piece.t1)
        return keep

    def split(self) -> int:
        """How many residuals belong to the pressure (the rest are the lift's)."""
        return int(self.last[2].sum())


def input_columns(problem: Problem, z: np.ndarray, r: np.ndarray) -> np.ndarray:
    """d residual / d input, per std of each uncertain input the fit does not estimate:
    each flow line's level and slope (`flow_lines.Line`: the noise's uncertainty of the
    line fit), for the lines a compared piece overlaps. Columns (n_residuals, n_inputs)."""
    lay = problem.lay
    cols = []
    try:
        for line in lay.flow_lines:
            if not any(p.t0 < line.t1 and p.t1 > line.t0 for p in lay.pieces):
                continue
            span = (lay.flow_t >= line.t0 - 1e-9) & (lay.flow_t <= line.t1 + 1e-9)
            for bump in (line.mean_sd * span,
                         line.slope_sd * (lay.flow_t - line.t_mid) * span):
                if not np.any(bump):
                    continue
                problem.lay = dataclasses.replace(lay, flow_q=lay.flow_q + bump)
                cols.append(problem.residual(z) - r)
    finally:
        problem.lay = lay
        problem.residual(z)                  # leaves `last` at the fit
    return np.stack(cols, axis=1) if cols else np.zeros((r.size, 0))


STEP_GRID = 41
"""Times tried for each flow step before the joint fit (across its flow interval)."""


def _grid_step_times(problem: Problem, z: np.ndarray, progress) -> np.ndarray:
    """z with each step's time moved to the best of STEP_GRID times across its interval
    (the others held): the cost of a step's time has a local minimum for each ringing
    period the twin can slip, so the joint fit starts from the best one."""
    if not problem.n_steps:
        return z
    z = z.copy()
    _, lower, upper = problem.step_bounds()
    base = z.size - problem.n_steps
    for i in range(problem.n_steps):
        best_cost, best_t = math.inf, z[base + i]
        for t in np.linspace(lower[i], upper[i], STEP_GRID):
            z[base + i] = t
            r = problem.residual(z)
            cost = float(r @ r)
            if cost < best_cost:
                best_cost, best_t = cost, t
        z[base + i] = best_t
    progress(f'flow steps timed: {", ".join(f"{t * 1e3:.3f} ms" for t in z[base:])}')
    return z


def _solve_subset(problem: Problem, z0: np.ndarray, free: np.ndarray, lower, upper,
                  max_nfev: int) -> np.ndarray:
    """z0 with its `free` entries fitted, the others held."""
    def residual(sub: np.ndarray) -> np.ndarray:
        z = z0.copy()
        z[free] = sub
        return problem.residual(z)
    out = least_squares(residual, z0[free], bounds=(lower[free], upper[free]), x_scale='jac',
                        diff_step=1e-5, max_nfev=max_nfev, xtol=1e-10, ftol=1e-10, gtol=1e-10)
    z = z0.copy()
    z[free] = out.x
    return z


def _solve(problem: Problem, z0: np.ndarray, lower, upper, max_nfev: int):
    return least_squares(problem.residual, z0, bounds=(lower, upper), x_scale='jac',
                         diff_step=1e-5, max_nfev=max_nfev, xtol=1e-10, ftol=1e-10,
                         gtol=1e-10)


def _piece_kind_of(lay: Layout, t: np.ndarray) -> np.ndarray:
    kinds = np.full(t.shape, '', dtype=object)
    for piece in lay.pieces:
        kinds[(t >= piece.t_compare) & (t <= piece.t1)] = piece.kind
    return kinds


def fit(start: ValveParams, names: tuple[str, ...], lay: Layout, signals: Signals,
        filters: Filters, progress: Callable[[str], None] = lambda _: None,
        max_nfev: int = 80) -> Fit:
    """Fit `names` (ValveParams fields) from `start`; see the module's docstring."""
    fixed: list[str] = []
    free = tuple(names)
    while True:
        result = _fit_from(start, free, lay, signals, filters, progress, max_nfev)
        weak = [n for n in free if result.log_sd[n] > UNIDENTIFIABLE_LOG_SD]
        if not weak or len(weak) == len(free):
            break
        worst = max(weak, key=lambda n: result.log_sd[n])
        progress(f'{worst} is not identifiable (log-std {result.log_sd[worst]:.2f}): '
                 'held at its start, the others fitted again')
        fixed.append(worst)
        free = tuple(n for n in free if n != worst)
    return dataclasses.replace(
        result, names=tuple(names), fixed=tuple(fixed),
        values={**{n: float(getattr(start, n)) for n in fixed}, **result.values},
        log_sd={**{n: math.inf for n in fixed}, **result.log_sd},
        interval={**{n: (math.nan, math.nan) for n in fixed}, **result.interval},
        identifiable={**{n: False for n in fixed}, **result.identifiable},
        log_sd_hac={**{n: math.inf for n in fixed}, **result.log_sd_hac})


def _misfit(result: Fit, lay: Layout) -> dict[str, float]:
    return {k: v / lay.sigma[k] for k, v in result.sigma.items() if lay.sigma.get(k, 0) > 0}


def _fit_from(start, names, lay, signals, filters, progress, max_nfev) -> Fit:
    """`_fit_once`, run again from its own estimate when its misfit is suspect."""
    result = _fit_once(start, names, lay, signals, filters, progress, max_nfev)
    misfit = _misfit(result, lay)
    worst = max(misfit.values(), default=0.0)
    restarted = False
    if worst > MISFIT_SUSPECT:
        progress(f'residual std {worst:.2f} x the sensor noise: another minimum, most '
                 'likely; the stages again from this estimate')
        again = _fit_once(start.replace(**{n: result.values[n] for n in names}), names, lay,
                          signals, filters, progress, max_nfev)
        again_misfit = _misfit(again, lay)
        restarted = True
        if max(again_misfit.values(), default=0.0) < worst:
            result, misfit = again, again_misfit
    worst = max(misfit.values(), default=0.0)
    return dataclasses.replace(result, misfit=misfit, restarted=restarted,
                               suspect=worst > MISFIT_SUSPECT)


def _fit_once(start, names, lay, signals, filters, progress, max_nfev) -> Fit:
    problem = Problem(start, names, lay, signals, filters)
    k = len(names)
    theta0 = np.log([float(getattr(start, n)) for n in names])
    p_scale = 10.0 * lay.sigma['p'] + 1.0
    ts0, ts_lo, ts_hi = problem.step_bounds()
    z0 = np.concatenate([theta0, [0.0, 0.0], [0.0] if problem.has_x else [], ts0])
    lower = np.concatenate([theta0 - LOG_BOUND, [-1e3 * p_scale, -1e4 * p_scale],
                            [-0.01] if problem.has_x else [], ts_lo])
    upper = np.concatenate([theta0 + LOG_BOUND, [1e3 * p_scale, 1e4 * p_scale],
                            [0.01] if problem.has_x else [], ts_hi])
    static = [i for i, n in enumerate(names) if n not in DYNAMIC] or list(range(k))
    problem.quiet_s = QUIET_S
    free = np.zeros(z0.size, bool)
    free[static] = True
    free[k:z0.size - problem.n_steps] = True              # the steps stay where timed
    z0 = _solve_subset(problem, z0, free, lower, upper, max_nfev)
    problem.quiet_s = 0.0
    progress(f'fit {", ".join(names[i] for i in static)} on the settled samples '
             f'(the dynamic parameters and the steps held): {problem.evaluations} twin runs')
    free = np.ones(z0.size, bool)
    free[z0.size - problem.n_steps:] = False
    z0 = _solve_subset(problem, z0, free, lower, upper, max_nfev)
    progress(f'fit {", ".join(names)} (the steps held): {problem.evaluations} twin runs')
    z0 = _grid_step_times(problem, z0, progress)
    result = None
    for round_ in range(REWEIGHTS + 1):
        result = _solve(problem, z0 if result is None else result.x, lower, upper, max_nfev)
        n_p = problem.split()
        r = result.fun
        progress(f'fit {", ".join(names)}: round {round_ + 1} of {REWEIGHTS + 1}, '
                 f'chi2/n {float(r @ r) / r.size:.3f}, '
                 f'{problem.evaluations} twin runs')
        if round_ < REWEIGHTS:
            problem.sigma['p'] *= math.sqrt(float(np.mean(r[:n_p] ** 2)))
            if problem.has_x and r.size > n_p:
                problem.sigma['x'] *= math.sqrt(float(np.mean(r[n_p:] ** 2)))
    z = result.x
    jac, r = result.jac, result.fun
    n_p = problem.split()
    s = signals
    lags_p = max(1, int(round(HAC_LAG_S * filters.p.rate_hz)))
    groups = [(slice(0, n_p), lags_p)]
    if problem.has_x:
        lags_x = max(1, int(round(HAC_LAG_S / float(np.median(np.diff(s.tx))))))
        groups.append((slice(n_p, r.size), lags_x))
    scale = np.linalg.norm(jac, axis=0)               # columns of like size before inverting
    blind = scale <= 1e-9 * scale.max()               # the data do not see this unknown
    scale[blind] = 1.0
    js = jac / scale
    a_inv, unseen = _inverse(js.T @ js)
    unseen |= blind
    b = sum(_hac(js[g] * r[g, None], lags) for g, lags in groups)
    cov_hac = (a_inv @ b @ a_inv) / np.outer(scale, scale)
    progress("intervals: the flow lines' uncertainty propagated")
    white = np.concatenate([np.full(n_p, (lay.sigma['p'] / problem.sigma['p']) ** 2)] + (
        [np.full(r.size - n_p, (lay.sigma['x'] / problem.sigma['x']) ** 2)]
        if problem.has_x else []))
    a_in = js.T @ input_columns(problem, z, r)
    cov = (a_inv @ ((js * white[:, None]).T @ js + a_in @ a_in.T) @ a_inv) \
        / np.outer(scale, scale)
    sd_hac = np.sqrt(np.clip(np.diag(cov_hac), 0.0, None))
    sd_hac[unseen] = math.inf
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    sd[unseen] = math.inf
    values = {n: float(math.exp(z[i])) for i, n in enumerate(names)}
    log_sd = {n: float(sd[i]) for i, n in enumerate(names)}
    log_sd_hac = {n: float(sd_hac[i]) for i, n in enumerate(names)}
    interval = {n: (float(math.exp(z[i] - Z95 * sd[i])), float(math.exp(z[i] + Z95 * sd[i])))
                for i, n in enumerate(names)}
    denom = np.sqrt(np.outer(np.diag(cov[:k, :k]), np.diag(cov[:k, :k])))
    corr = np.divide(cov[:k, :k], denom, out=np.zeros((k, k)), where=denom > 0)
    nuisance = {'p_offset': (float(z[k]), float(sd[k])),
                'p_drift': (float(z[k + 1]), float(sd[k + 1]))}
    if problem.has_x:
        nuisance['x_offset'] = (float(z[k + 2]), float(sd[k + 2]))
    p_pred, x_pred, pm, xm = problem.last
    kinds = np.concatenate([_piece_kind_of(lay, s.tp[pm])] +
                           ([_piece_kind_of(lay, s.tx[xm])] if problem.has_x else []))
    total = np.sum(jac[:, :k] ** 2, axis=0)
    information = {}
    for i, n in enumerate(names):
        information[n] = {}
        for kind in sorted(set(kinds)):
            rows = kinds == kind
            share = float(np.sum(jac[rows, i] ** 2) / total[i]) if total[i] > 0 else 0.0
            information[n][kind] = share
    return Fit(names=tuple(names), values=values, log_sd=log_sd, interval=interval,
               identifiable={n: log_sd[n] <= UNIDENTIFIABLE_LOG_SD for n in names},
               fixed=(), nuisance=nuisance,
               sigma={'p': problem.sigma['p'], **({'x': problem.sigma['x']}
                                                  if problem.has_x else {})},
               chi2=float(r @ r), n=int(r.size), correlation=corr,
               information=information, params=problem.params(z), log_sd_hac=log_sd_hac,
               layout=problem.layout_for(z),
               step_time_sd=tuple(float(v) for v in sd[z.size - problem.n_steps:]),
               prediction=(p_pred, x_pred, pm, xm), evaluations=problem.evaluations)
