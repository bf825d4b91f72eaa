"""The valve as a system for the generic driver, and its compiled (cached) entry point.

Pure module (numpy + numba). args = (pv, flow_spec): the packed parameters
(`core.model.pack`) and a flow-rate spec (`core.flow_input`). Regions: 0 on the seat
(x <= x_1), 1 between the stops, 2 on the upper stop (x >= x_2), the same comparisons the
kernels use to switch the contact force. Stepper: `valve_stepper`, DOPRI5 where the
valve is not stiff at the step size and RODAS4 where it is, on the valve's three scalars.
"""

from __future__ import annotations

import numba
from numba.extending import register_jitable

import valve_twin._numba_cache  # noqa: F401  (before any cached njit)
from valve_twin.core import kernels as kn
from valve_twin.core.flow_input import flow_at, flow_slope
from valve_twin.integrate.driver import advance_loop
from valve_twin.integrate.valve_stepper import valve_step

REGION_SEAT, REGION_FREE, REGION_UPPER = 0, 1, 2
N_REGIONS = 3


@register_jitable
def valve_rhs(t, y, args, out):
    pv, spec = args
    dx, dv, dp = kn.derivatives(y[0], y[1], y[2], flow_at(t, spec), pv)
    out[0] = dx
    out[1] = dv
    out[2] = dp


@register_jitable
def valve_jac(t, y, args, out):
    pv = args[0]
    j10, j11, j12, j20, j22 = kn.jacobian_entries(y[0], y[1], y[2], pv)
    out[0, 0] = 0.0
    out[0, 1] = 1.0
    out[0, 2] = 0.0
    out[1, 0] = j10
    out[1, 1] = j11
    out[1, 2] = j12
    out[2, 0] = j20
    out[2, 1] = 0.0
    out[2, 2] = j22


@register_jitable
def valve_dfdt(t, y, args, out):
    pv, spec = args
    out[0] = 0.0
    out[1] = 0.0
    out[2] = flow_slope(t, spec) / pv[kn.P_BETA_V]


@register_jitable
def valve_region(y, args):
    pv = args[0]
    if y[0] <= pv[kn.P_X1]:
        return REGION_SEAT
    if y[0] >= pv[kn.P_X2]:
        return REGION_UPPER
    return REGION_FREE


@register_jitable
def valve_gap(y, args, r):
    """How far the lift y[0] is inside region r [m]: >= 0 on the stops, > 0 in flight,
    negative beyond (the driver's gap: the stop crossings are its zeros)."""
    pv = args[0]
    if r == REGION_SEAT:
        return pv[kn.P_X1] - y[0]
    if r == REGION_UPPER:
        return y[0] - pv[kn.P_X2]
    return min(y[0] - pv[kn.P_X1], pv[kn.P_X2] - y[0])


@numba.njit(cache=True)
def advance_valve(pv, spec, fs, ist, cs, y, y_old, dense, atol, h_mem, first_entry,
                  t_target, out_t, out_y, out_q, max_steps):
    """Compiled advance of the valve: see driver.advance_loop; also samples q [m^3/s]."""
    n = advance_loop(valve_rhs, valve_jac, valve_dfdt, valve_region, valve_gap, valve_step,
                     (pv, spec), fs, ist, cs, y, y_old, dense, atol, h_mem, first_entry,
                     t_target, out_t, out_y, max_steps)
    for i in range(n):
        out_q[i] = flow_at(out_t[i], spec)
    return n
