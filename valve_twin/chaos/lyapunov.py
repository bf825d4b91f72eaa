"""Lyapunov exponents by Benettin's method with QR re-orthonormalisation.

Pure module. k deviation vectors are integrated with the state (`TangentFlow`, the
stiff RODAS4 integrator with the analytic Jacobian); every `renorm_dt` they are
re-orthonormalised by a QR decomposition W = Q R in the scaled norm, and ln R_ii
accumulates the stretching of the i-th direction (Benettin, Galgani, Giorgilli & Strelcyn
1980, Meccanica 15; Geist, Parlitz & Lauterborn 1990, Prog. Theor. Phys. 83, method "H2").
lambda_i = sum ln R_ii / (t - t_transient) [1/unit of t].

Check that holds for any flow (Liouville): the sum of the k = n exponents equals the
time average of tr J along the same trajectory; the result carries both.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable

import numpy as np

from valve_twin.chaos._intervals import run_renormalised
from valve_twin.integrate.tangent_flow import MODE_QR, TangentFlow
from valve_twin.integrate.tangent_system import TangentSystem, system_from_callables


@dataclasses.dataclass(frozen=True)
class LyapunovResult:
    """Lyapunov exponents and their history.

    exponents: final values, sorted descending [1/time unit]; times (m,): ends of the
    renormalisation intervals, measured from the end of the transient; history (m, k):
    running exponents at those times; log_stretch (m, k): ln R_ii of each interval, of
    length durations (m,) (for finite-time exponents); trace_average (m,): running time
    average of tr J (compare with history.sum(axis=1) when k = n); samples_t,
    samples_y: the state on the sample grid (if one was asked for); steps: integrator
    steps.
    """

    exponents: np.ndarray
    times: np.ndarray
    history: np.ndarray
    log_stretch: np.ndarray
    durations: np.ndarray
    trace_average: np.ndarray
    samples_t: np.ndarray
    samples_y: np.ndarray
    steps: int

    @property
    def largest(self) -> float:
        return float(self.exponents[0])

    @property
    def exponent_sum(self) -> float:
        return float(self.exponents.sum())


def _orthonormal_start(n: int, k: int, scale: np.ndarray) -> np.ndarray:
    """k deviation vectors of unit scaled norm, orthogonal, spread over all components."""
    rng = np.random.default_rng(12345)
    q, _ = np.linalg.qr(rng.standard_normal((n, k)))
    return q * scale[:, None]


def lyapunov_spectrum_of(system: TangentSystem, y0, t_total: float, *,
                         t_transient: float = 0.0, renorm_dt: float = 1.0,
                         n_exponents: int | None = None, t0: float = 0.0,
                         rtol: float = 1e-8, sample_dt: float | None = None,
                         progress: Callable[[float], None] | None = None) -> LyapunovResult:
    """Benettin's algorithm on a prepared `TangentSystem` (see `lyapunov_spectrum`)."""
    n = system.n
    k = n if n_exponents is None else int(n_exponents)
    if not 1 <= k <= n:
        raise ValueError(f'n_exponents = {k} must lie in [1, {n}]')
    flow = TangentFlow(system, y0, _orthonormal_start(n, k, system.scale), t0=t0, rtol=rtol,
                       sample_dt=sample_dt)
    rec = run_renormalised(flow, t0, t_transient, t_total, renorm_dt, MODE_QR,
                           progress=progress)
    sums = np.cumsum(rec.logs, axis=0)
    history = sums / rec.end[:, None]
    order = np.argsort(-history[-1])
    return LyapunovResult(exponents=history[-1][order], times=rec.end,
                          history=history[:, order], log_stretch=rec.logs[:, order],
                          durations=rec.duration, trace_average=rec.trace / rec.end,
                          samples_t=rec.samples_t, samples_y=rec.samples_y, steps=rec.steps)


def lyapunov_spectrum(f: Callable, jac: Callable, y0, t_total: float, *,
                      t_transient: float = 0.0, renorm_dt: float = 1.0,
                      n_exponents: int | None = None, scale=None, rtol: float = 1e-8,
                      atol=None, dfdt: Callable | None = None) -> LyapunovResult:
    """Lyapunov spectrum of y' = f(t, y) with Jacobian jac(t, y), both returning arrays.

    Integrates over t_transient (vectors renormalised, nothing accumulated), then over
    t_total. renorm_dt must be short enough that the spread of the exponents times
    renorm_dt stays well below ~30 (vectors must not align to rounding). scale: typical
    size of each component (the norm of the deviation vectors). Returns exponents sorted
    descending, with their history.
    """
    system = system_from_callables(f, jac, y0, dfdt=dfdt, scale=scale, atol=atol, rtol=rtol)
    return lyapunov_spectrum_of(system, y0, t_total, t_transient=t_transient,
                                renorm_dt=renorm_dt, n_exponents=n_exponents, rtol=rtol)


def largest_exponent(f: Callable, jac: Callable, y0, t_total: float, **kwargs) -> float:
    """The largest Lyapunov exponent (one deviation vector), see `lyapunov_spectrum`."""
    return lyapunov_spectrum(f, jac, y0, t_total, n_exponents=1, **kwargs).largest


def finite_time_exponents(result: LyapunovResult, window: float) -> tuple[np.ndarray,
                                                                           np.ndarray]:
    """Finite-time exponents over consecutive windows of length ~window.

    Returns (t_end (w,), exponents (w, k)): the stretching summed over the renormalisation
    intervals of each window, divided by the window's actual duration.
    """
    if window <= 0:
        raise ValueError(f'window = {window} must be positive')
    ends = result.times
    starts = ends - result.durations
    index = np.floor(ends / window - 1e-12).astype(int)
    t_out, values = [], []
    for w in np.unique(index):
        sel = index == w
        duration = ends[sel][-1] - starts[sel][0]
        if duration < 0.5 * window:
            continue
        t_out.append(ends[sel][-1])
        values.append(result.log_stretch[sel].sum(axis=0) / duration)
    k = result.log_stretch.shape[1]
    return np.array(t_out), np.array(values, dtype=np.float64).reshape(len(t_out), k)
