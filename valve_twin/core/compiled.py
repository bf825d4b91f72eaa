"""numba-compiled RHS and Jacobian of the valve (the same kernels, compiled, cached on disk).

Pure module (numpy + numba). Importing it compiles nothing; the first call does, and the
result is cached (`cache=True`) next to the module or in NUMBA_CACHE_DIR.
"""

from __future__ import annotations

import numba
import numpy as np

import valve_twin._numba_cache  # noqa: F401  (before any cached njit)
from valve_twin.core import kernels as kn


@numba.njit(cache=True)
def rhs_into(y, q, pv, out):
    """Write f(y, q) into out (shape (3,)); y = (x [m], v [m/s], p [Pa]), q [m^3/s]."""
    dx, dv, dp = kn.derivatives(y[0], y[1], y[2], q, pv)
    out[0] = dx
    out[1] = dv
    out[2] = dp


@numba.njit(cache=True)
def jacobian_into(y, pv, out):
    """Write df/dy into out (shape (3, 3))."""
    j10, j11, j12, j20, j22 = kn.jacobian_entries(y[0], y[1], y[2], pv)
    out[:] = 0.0
    out[0, 1] = 1.0
    out[1, 0] = j10
    out[1, 1] = j11
    out[1, 2] = j12
    out[2, 0] = j20
    out[2, 2] = j22


def rhs(y, q, pv):
    """f(y, q) as a new array (compiled)."""
    out = np.empty(3)
    rhs_into(np.asarray(y, dtype=np.float64), float(q), pv, out)
    return out


def jacobian(y, pv):
    """df/dy as a new (3, 3) array (compiled)."""
    out = np.empty((3, 3))
    jacobian_into(np.asarray(y, dtype=np.float64), pv, out)
    return out
