"""The valve as a `TangentSystem`: its compiled RHS, Jacobian, df/dt and stop regions.

Pure module (numpy + numba, cached). The parameter vector is the packed model
parameters followed by the flow-rate spec: p = (pv, spec), see `core.model.pack` and
`core.flow_input`.
"""

from __future__ import annotations

import numba
import numpy as np

import valve_twin._numba_cache  # noqa: F401  (before any cached njit)
from valve_twin.core import kernels as kn
from valve_twin.core.model import ValveModel
from valve_twin.integrate import valve_system as vs
from valve_twin.integrate.session import default_atol
from valve_twin.integrate.tangent_system import JAC_SIG, REGION_SIG, RHS_SIG, TangentSystem

V_REF = 10.0
"""[m/s] velocity scale of the deviation-vector norm (a full stroke at ~1 kHz)."""
P_REF = 1e6
"""[Pa] pressure scale of the deviation-vector norm (10 bar)."""
RENORM_DT = 2e-5
"""[s] renormalisation interval for the valve: in contact the exponents spread by ~1e6 1/s,
and the vectors must not align to rounding between two renormalisations."""


@numba.njit(RHS_SIG, cache=True)
def _rhs(t, y, p, out):
    vs.valve_rhs(t, y, (p[:kn.N_PACKED], p[kn.N_PACKED:]), out)


@numba.njit(JAC_SIG, cache=True)
def _jac(t, y, p, out):
    vs.valve_jac(t, y, (p[:kn.N_PACKED], p[kn.N_PACKED:]), out)


@numba.njit(RHS_SIG, cache=True)
def _dfdt(t, y, p, out):
    vs.valve_dfdt(t, y, (p[:kn.N_PACKED], p[kn.N_PACKED:]), out)


@numba.njit(REGION_SIG, cache=True)
def _region(y, p):
    return vs.valve_region(y, (p[:kn.N_PACKED], p[kn.N_PACKED:]))


def valve_scale(model: ValveModel) -> np.ndarray:
    """Units of the deviation-vector norm: (stroke [m], V_REF [m/s], P_REF [Pa])."""
    return np.array([model.params.stroke, V_REF, P_REF])


def valve_tangent_system(model: ValveModel, flow_spec: np.ndarray, *,
                         rtol: float = 1e-8) -> TangentSystem:
    """The valve with flow input `flow_spec`, for Lyapunov/SALI integration.

    The deviation-vector norm measures x in strokes, v in V_REF and p in P_REF, so that
    finite-time exponents and SALI do not depend on the units.
    """
    params = np.concatenate([model.pv, np.asarray(flow_spec, dtype=np.float64)])
    return TangentSystem(_rhs, _jac, _dfdt, _region, params=params, n=3,
                         scale=valve_scale(model),
                         atol=default_atol(rtol), n_regions=vs.N_REGIONS, name='valve')
