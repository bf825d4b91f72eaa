"""The state and its deviation vectors, integrated together by the stiff integrator.

Pure module (numpy + numba). The augmented system of `tangent_field` is integrated by
the same driver as the valve, with the generic RODAS4 stepper. It is linear in the
deviation vectors, and so is one RODAS4 step, so a renormalisation w -> w M can be
applied to the current state, the previous step and its dense output alike
(`renormalise`) without restarting.

`run_intervals` integrates through a list of times and renormalises after each, in one
compiled call (a call from Python costs ~0.4 ms to unbox the function arguments, more
than hundreds of steps). It is compiled once for every system (first-class function
arguments, see `tangent_system`) and cached on disk.
"""

from __future__ import annotations

import dataclasses
import functools
import math

import numba
import numpy as np
from numba import types
from numba.extending import register_jitable

import valve_twin._numba_cache  # noqa: F401  (before any cached njit)
from valve_twin.errors import IntegrationError
from valve_twin.integrate import controller
from valve_twin.integrate import driver as drv
from valve_twin.integrate.dense import N_ROWS
from valve_twin.integrate.rodas4 import rodas4_step
from valve_twin.integrate.status import Status
from valve_twin.integrate.tangent_field import (FD_STEP, make_args, tangent_dfdt, tangent_gap,
                                                tangent_jac, tangent_region, tangent_rhs)
from valve_twin.integrate.tangent_system import SYSTEM_TYPE, TangentSystem

__all__ = ['FD_STEP', 'MODE_NONE', 'MODE_NORMALISE', 'MODE_QR', 'Intervals', 'TangentFlow',
           'make_args', 'tangent_jac', 'tangent_rhs']

MODE_QR, MODE_NORMALISE, MODE_NONE = 0, 1, 2
"""After each interval: Gram-Schmidt (Benettin), unit length (SALI), or nothing (the raw
tangent map, for tests)."""


@register_jitable
def _right_multiply(arr, n, k, m):
    """Deviation-vector part of arr (columns w_j at n + j n) replaced by W m."""
    row = np.empty(k)
    for i in range(n):
        for j in range(k):
            acc = 0.0
            for q in range(k):
                acc += arr[n + q * n + i] * m[q, j]
            row[j] = acc
        for j in range(k):
            arr[n + j * n + i] = row[j]


@register_jitable
def renormalise(z, z_old, dense, n, k, d, mode, logs):
    """Orthonormalise (MODE_QR) or normalise (MODE_NORMALISE) W in the norm |d * w|.

    Writes ln R_jj (the stretching of each direction) into logs and applies the same
    linear map to the previous step, its dense output and the switch states; returns
    SALI of the first two normalised vectors (nan if k < 2).
    """
    if mode == MODE_NONE:
        logs[:] = 0.0
        return np.nan
    u = np.empty((k, n))
    r = np.zeros((k, k))
    for j in range(k):
        for i in range(n):
            u[j, i] = d[i] * z[n + j * n + i]
    for j in range(k):
        if mode == MODE_QR:
            for q in range(j):
                dot = 0.0
                for i in range(n):
                    dot += u[q, i] * u[j, i]
                r[q, j] = dot
                for i in range(n):
                    u[j, i] -= dot * u[q, i]
        norm = 0.0
        for i in range(n):
            norm += u[j, i] * u[j, i]
        norm = np.sqrt(norm)
        r[j, j] = norm
        logs[j] = np.log(norm) if norm > 0.0 else -np.inf
        if norm > 0.0:
            for i in range(n):
                u[j, i] /= norm
    m = np.linalg.inv(r) if np.all(np.diag(r) > 0.0) else np.eye(k)
    _right_multiply(z, n, k, m)
    _right_multiply(z_old, n, k, m)
    for row in range(N_ROWS):
        _right_multiply(dense[row], n, k, m)
    if k < 2:
        return np.nan
    plus = 0.0
    minus = 0.0
    for i in range(n):
        plus += (u[0, i] + u[1, i]) ** 2
        minus += (u[0, i] - u[1, i]) ** 2
    return np.sqrt(min(plus, minus))


@register_jitable
def run_intervals(fns, p, n, k, eps, d, mode, fs, ist, cs, z, z_old, dense, atol,
                  h_mem, first_entry, targets, out_end, out_logs, out_trace, out_sali,
                  out_t, out_z, max_steps):
    """Advance through each target time, renormalising after each; returns (done, samples).

    Per interval i: out_end[i] the time reached, out_logs[i] ln R_jj, out_trace[i] the
    trace integral there, out_sali[i] SALI. Stops early on an integrator failure (the
    status is in ist) or when the deviation vectors collapse.
    """
    args = make_args(fns, p, n, k, eps)
    n_samples = 0
    done = 0
    for i in range(targets.size):
        n_samples += drv.advance_loop(tangent_rhs, tangent_jac, tangent_dfdt, tangent_region,
                                      tangent_gap, rodas4_step, args, fs, ist, cs, z, z_old,
                                      dense, atol, h_mem, first_entry, targets[i],
                                      out_t[n_samples:], out_z[n_samples:], max_steps)
        if ist[drv.I_STATUS] != drv.S_SUCCESS:
            break
        out_sali[i] = renormalise(z, z_old, dense, n, k, d, mode, out_logs[i])
        out_end[i] = fs[drv.F_T]
        out_trace[i] = z[n + k * n]
        done += 1
        if not np.all(np.isfinite(out_logs[i])):
            break
    return done, n_samples


_A1 = types.float64[::1]
_A2 = types.float64[:, ::1]


_RUN_INTERVALS_SIG = types.Tuple((types.int64, types.int64))(
    SYSTEM_TYPE, _A1, types.int64, types.int64, _A1, _A1, types.int64, _A1,
    types.int64[::1], _A1, _A1, _A1, _A2, _A1, _A2, _A1, _A1, _A1, _A2, _A1, _A1, _A1, _A2,
    types.int64)


def _run_intervals_entry(fns, p, n, k, eps, d, mode, fs, ist, cs, z, z_old, dense, atol,
                         h_mem, first_entry, targets, out_end, out_logs, out_trace, out_sali,
                         out_t, out_z, max_steps):
    return run_intervals(fns, p, n, k, eps, d, mode, fs, ist, cs, z, z_old, dense, atol,
                         h_mem, first_entry, targets, out_end, out_logs, out_trace, out_sali,
                         out_t, out_z, max_steps)


@functools.cache
def run_intervals_compiled():
    """`run_intervals` compiled for the system type (one compilation for every system,
    cached on disk), built on first use: with an explicit signature numba compiles at
    decoration, and at import that cost every importer of the chaos package (the viz node
    among them) up to a minute on a cold cache."""
    return numba.njit(_RUN_INTERVALS_SIG, cache=True, nogil=True)(_run_intervals_entry)


@dataclasses.dataclass(frozen=True)
class Intervals:
    """Result of `TangentFlow.run`: per renormalisation interval, and the state samples."""

    end: np.ndarray          # (m,) time reached
    logs: np.ndarray         # (m, k) ln of the stretching of each direction
    trace: np.ndarray        # (m,) int tr J dt since t0, at end
    sali: np.ndarray         # (m,) SALI after the interval (nan if k < 2)
    samples_t: np.ndarray
    samples_y: np.ndarray
    samples_w: np.ndarray    # (s, n, k) deviation vectors at the sample times (as integrated)


class TangentFlow:
    """Resumable integration of a state y and k deviation vectors W (n x k columns).

    `run(targets)` integrates through the target times (renormalising after each) and
    returns the state samples on the grid t0 + i * sample_dt; the internal time `t` may
    lie a step beyond the last target (the driver never shortens a step to land on a
    target). `deviations` (W), `y` and `trace_integral` are the internal state at `t`.
    Tolerances: rtol, and the system's atol for the state and for each deviation vector
    (whose components are of the size of `scale` when its scaled norm is 1).
    """

    def __init__(self, system: TangentSystem, y0, w0, *, t0: float = 0.0,
                 rtol: float = 1e-8, sample_dt: float | None = None,
                 h_max: float = math.inf, max_steps: int = 50_000_000) -> None:
        n = system.n
        y0 = np.ascontiguousarray(y0, dtype=np.float64)
        w0 = np.asarray(w0, dtype=np.float64).reshape(n, -1)
        if y0.shape != (n,) or not np.isfinite(y0).all():
            raise ValueError(f'y0 must be {n} finite numbers, got {y0}')
        if not np.isfinite(w0).all():
            raise ValueError('the deviation vectors must be finite')
        self.system = system
        self.n = n
        self.k = w0.shape[1]
        size = n * (self.k + 1) + 1
        self.z = np.zeros(size)
        self.z[:n] = y0
        self.z[n:n + n * self.k] = w0.T.ravel()
        self.z_old = self.z.copy()
        self.dense = np.zeros((N_ROWS, size))
        # a deviation vector of unit scaled norm has components of the size of `scale`,
        # so it gets the state's absolute tolerances
        self.atol = np.concatenate([system.atol, np.tile(system.atol, self.k), [1e-6]])
        self.eps = np.maximum(FD_STEP * system.scale, 1e-300)
        self.fs = np.zeros(drv.N_F)
        self.fs[[drv.F_T, drv.F_T_OLD, drv.F_T0]] = t0
        self.fs[drv.F_DT] = sample_dt if sample_dt else 1e300
        self.fs[drv.F_RTOL] = rtol
        self.fs[drv.F_H_MAX] = h_max
        self.fs[drv.F_RECOVERED_AT] = np.nan
        self.ist = np.zeros(drv.N_I, dtype=np.int64)
        self.cs = np.zeros(controller.N_STATE)
        n_regions = max(system.n_regions, 1)
        self.h_mem = np.zeros((n_regions, n_regions))
        self.first_entry = np.full(n_regions, -1.0)
        self.max_steps = max_steps

    @property
    def t(self) -> float:
        return float(self.fs[drv.F_T])

    @property
    def y(self) -> np.ndarray:
        return self.z[:self.n].copy()

    @property
    def deviations(self) -> np.ndarray:
        return self.z[self.n:self.n * (self.k + 1)].reshape(self.k, self.n).T.copy()

    @property
    def trace_integral(self) -> float:
        """int tr J dt since t0 (= ln det of the tangent map, Liouville)."""
        return float(self.z[-1])

    @property
    def steps(self) -> int:
        return int(self.ist[drv.I_STEPS])

    def run(self, targets, mode: int = MODE_QR) -> Intervals:
        """Advance through the increasing target times, renormalising after each.

        mode MODE_QR: Gram-Schmidt in the scaled norm (Benettin); MODE_NORMALISE: unit
        length only (SALI). Raises IntegrationError on an integrator failure.
        """
        targets = np.ascontiguousarray(targets, dtype=np.float64)
        fs, ist, m, k = self.fs, self.ist, targets.size, self.k
        next_t = fs[drv.F_T0] + ist[drv.I_EMITTED] * fs[drv.F_DT]
        span = (targets[-1] - next_t) / fs[drv.F_DT] if m else 0.0
        capacity = max(int(math.floor(span + 1e-9)) + 2, 1) + m
        out_t = np.empty(capacity)
        out_z = np.empty((capacity, self.z.size))
        end, trace, sal = np.empty(m), np.empty(m), np.empty(m)
        logs = np.empty((m, k))
        sysm = self.system
        call = run_intervals_compiled() if sysm.compiled else run_intervals
        done, count = call(sysm.functions, sysm.params, self.n, k, self.eps,
                           1.0 / sysm.scale, mode, fs, ist, self.cs, self.z, self.z_old,
                           self.dense, self.atol, self.h_mem, self.first_entry,
                           targets, end, logs, trace, sal, out_t, out_z, self.max_steps)
        status = Status(int(ist[drv.I_STATUS]))
        if status != Status.SUCCESS:
            raise IntegrationError(f'tangent integration of {sysm.name} stopped at '
                                   f't = {self.t:.6g}: {status.message}')
        if done < m:
            raise FloatingPointError('a deviation vector collapsed to zero at '
                                     f't = {self.t:.6g}: renormalise more often')
        w = out_z[:count, self.n:self.n * (k + 1)].reshape(count, k, self.n).transpose(0, 2, 1)
        return Intervals(end=end, logs=logs, trace=trace, sali=sal,
                         samples_t=out_t[:count], samples_y=out_z[:count, :self.n].copy(),
                         samples_w=w.copy())
