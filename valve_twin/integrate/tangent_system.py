"""A system for tangent integration: four compiled functions and their parameter vector.

Pure module (numpy + numba). The tangent engine (`tangent_flow`) is compiled once, for
any system, against these first-class function signatures (p: the system's parameters)::

    rhs(t, y, p, out)          f(t, y)            void(float64, f8[::1], f8[::1], f8[::1])
    jac(t, y, p, out)          df/dy              void(float64, f8[::1], f8[::1], f8[:, ::1])
    dfdt(t, y, p, out)         df/dt, explicit    like rhs
    region(y, p) -> int        smooth piece of a piecewise f (0 for a smooth system)

`system_from_callables` wraps plain `f(t, y)` / `jac(t, y)` functions that return arrays:
numba compiles them when it can (numpy-style code, or functions already decorated with
`numba.njit`); otherwise the engine runs them as Python, correctly but ~100x slower.
"""

from __future__ import annotations

import dataclasses
import warnings
from collections.abc import Callable

import numba
import numpy as np
from numba import types

warnings.filterwarnings('ignore', message='First-class function type feature is experimental')

F8 = types.float64
RHS_SIG = types.void(F8, F8[::1], F8[::1], F8[::1])
JAC_SIG = types.void(F8, F8[::1], F8[::1], F8[:, ::1])
REGION_SIG = types.int64(F8[::1], F8[::1])
SYSTEM_TYPE = types.Tuple((types.FunctionType(RHS_SIG), types.FunctionType(JAC_SIG),
                           types.FunctionType(RHS_SIG), types.FunctionType(REGION_SIG)))
DT_FD = 1e-6
"""Relative time step of the central difference that gives df/dt when none is supplied."""


@dataclasses.dataclass(frozen=True)
class TangentSystem:
    """An ODE y' = f(t, y) of dimension n with its Jacobian, ready for the tangent engine.

    scale: typical magnitude of each state component (the unit of the deviation-vector
    norm used for renormalisation and SALI; it does not change Lyapunov exponents);
    atol: absolute tolerance of each state component; n_regions: number of smooth
    pieces reported by `region`; compiled: whether the functions are numba-compiled.
    """

    rhs: Callable
    jac: Callable
    dfdt: Callable
    region: Callable
    params: np.ndarray
    n: int
    scale: np.ndarray
    atol: np.ndarray
    n_regions: int = 1
    compiled: bool = True
    name: str = 'system'

    @property
    def functions(self) -> tuple:
        return (self.rhs, self.jac, self.dfdt, self.region)


def _is_dispatcher(fn) -> bool:
    return isinstance(fn, numba.core.registry.CPUDispatcher)


def _compiled_wrappers(f, jac, dfdt):
    fj = f if _is_dispatcher(f) else numba.njit(f)
    jj = jac if _is_dispatcher(jac) else numba.njit(jac)

    @numba.njit(RHS_SIG)
    def rhs_c(t, y, p, out):
        out[:] = fj(t, y)

    @numba.njit(JAC_SIG)
    def jac_c(t, y, p, out):
        out[:, :] = jj(t, y)

    if dfdt is None:
        @numba.njit(RHS_SIG)
        def dfdt_c(t, y, p, out):
            dt = DT_FD * max(1.0, abs(t))
            out[:] = (fj(t + dt, y) - fj(t - dt, y)) / (2.0 * dt)
    else:
        dj = dfdt if _is_dispatcher(dfdt) else numba.njit(dfdt)

        @numba.njit(RHS_SIG)
        def dfdt_c(t, y, p, out):
            out[:] = dj(t, y)

    return rhs_c, jac_c, dfdt_c, smooth_region


def _python_wrappers(f, jac, dfdt):
    def rhs_py(t, y, p, out):
        out[:] = f(t, y)

    def jac_py(t, y, p, out):
        out[:, :] = jac(t, y)

    def dfdt_py(t, y, p, out):
        if dfdt is not None:
            out[:] = dfdt(t, y)
            return
        dt = DT_FD * max(1.0, abs(t))
        out[:] = (np.asarray(f(t + dt, y)) - np.asarray(f(t - dt, y))) / (2.0 * dt)

    return rhs_py, jac_py, dfdt_py, smooth_region.py_func


@numba.njit(REGION_SIG, cache=True)
def smooth_region(y, p):
    """Region function of a smooth system: a single piece."""
    return 0


def system_from_callables(f: Callable, jac: Callable, y0, *, dfdt: Callable | None = None,
                          scale=None, atol=None, rtol: float = 1e-8,
                          name: str = 'system') -> TangentSystem:
    """Build a `TangentSystem` from `f(t, y)` and `jac(t, y)` that return arrays.

    y0 fixes the dimension and checks both functions once (shapes, finite values), so a
    wrong signature fails here with a clear message instead of deep inside the engine.
    """
    y0 = np.ascontiguousarray(y0, dtype=np.float64)
    n = y0.size
    f0 = np.asarray(f(0.0, y0), dtype=np.float64)
    j0 = np.asarray(jac(0.0, y0), dtype=np.float64)
    if f0.shape != (n,):
        raise ValueError(f'f(t, y) must return an array of shape ({n},), got {f0.shape}')
    if j0.shape != (n, n):
        raise ValueError(f'jac(t, y) must return an array of shape ({n}, {n}), got {j0.shape}')
    if not (np.isfinite(f0).all() and np.isfinite(j0).all()):
        raise ValueError('f(t, y0) or jac(t, y0) is not finite')
    scale = np.ones(n) if scale is None else np.asarray(scale, dtype=np.float64)
    if scale.shape != (n,) or not (scale > 0).all():
        raise ValueError(f'scale must be {n} positive numbers, got {scale}')
    atol = rtol * scale * 1e-2 if atol is None else np.broadcast_to(
        np.asarray(atol, dtype=np.float64), (n,)).copy()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter('ignore', numba.NumbaWarning)
            fns = _compiled_wrappers(f, jac, dfdt)
        compiled = True
    except (numba.core.errors.TypingError, numba.core.errors.UnsupportedError,
            numba.core.errors.NumbaError) as exc:
        warnings.warn(f'numba cannot compile {name}: running it as Python (slow); '
                      f'reason: {str(exc).splitlines()[0]}', RuntimeWarning, stacklevel=2)
        fns = _python_wrappers(f, jac, dfdt)
        compiled = False
    return TangentSystem(*fns, params=np.zeros(1), n=n, scale=scale, atol=atol,
                         compiled=compiled, name=name)
