"""Reference integration with scipy's Radau IIA (order 5) and the analytic Jacobian.

Pure module (numpy/scipy). Slow on this model (it resolves the stiff contact mode while
the poppet sits on a stop) but independent of the project's own integrator: the reference
for accuracy tests and benchmarks.
"""

from __future__ import annotations

import time

import numpy as np
from scipy.integrate import Radau
from scipy.optimize import brentq

from valve_twin.contract import OUTPUT_RATE_HZ
from valve_twin.core import compiled
from valve_twin.core.model import ValveModel
from valve_twin.errors import IntegrationError
from valve_twin.integrate.trajectory import (
    Flow, SolverStats, Trajectory, flow_function, output_grid)

ATOL_SCALE = np.array([1e-10, 1e-6, 0.1])
"""Absolute tolerances (m, m/s, Pa) at rtol = 1e-6; scaled with rtol."""


def default_atol(rtol: float) -> np.ndarray:
    """Absolute tolerances matched to rtol: (1e-10 m, 1e-6 m/s, 0.1 Pa) x rtol / 1e-6."""
    return ATOL_SCALE * (rtol / 1e-6)


def simulate_radau(model: ValveModel, flow: Flow, duration: float, *,
                   y0=(0.0, 0.0, 0.0), rate_hz: float = OUTPUT_RATE_HZ, rtol: float = 1e-6,
                   atol=None, max_steps: int = 5_000_000) -> Trajectory:
    """Integrate from y0 over [0, duration] s and sample on a grid of rate_hz [Hz].

    Raises IntegrationError when Radau fails or exceeds max_steps.
    """
    q_of_t = flow_function(flow)
    pv = model.pv
    x2 = model.params.lift_max
    y0 = np.asarray(y0, dtype=float)
    if y0.shape != (3,) or not np.all(np.isfinite(y0)):
        raise ValueError(f'y0 must be 3 finite numbers (x [m], v [m/s], p [Pa]), got {y0}')

    def fun(t, y):
        return compiled.rhs(y, q_of_t(t), pv)

    def jac(t, y):
        return compiled.jacobian(y, pv)

    grid = output_grid(duration, rate_hz)
    out = np.empty((grid.size, 3))
    out[0] = y0
    filled = 1
    t_first_stop = 0.0 if y0[0] >= x2 else None
    fun(0.0, y0), jac(0.0, y0)            # compile (or load the cache) before timing
    wall0 = time.perf_counter()
    solver = Radau(fun, 0.0, y0, duration, rtol=rtol,
                   atol=default_atol(rtol) if atol is None else atol, jac=jac)
    steps = 0
    while solver.status == 'running':
        message = solver.step()
        if solver.status == 'failed':
            raise IntegrationError(f'Radau failed at t = {solver.t:.6g} s: {message}')
        steps += 1
        if steps > max_steps:
            raise IntegrationError(
                f'Radau exceeded max_steps = {max_steps} at t = {solver.t:.6g} s')
        dense = solver.dense_output()
        if t_first_stop is None and solver.y[0] >= x2:
            t_first_stop = brentq(lambda s, d=dense: d(s)[0] - x2, solver.t_old, solver.t)
        upto = np.searchsorted(grid, solver.t, side='right')
        if upto > filled:
            out[filled:upto] = dense(grid[filled:upto]).T
            filled = upto
    wall = time.perf_counter() - wall0
    stats = SolverStats(steps=steps, nfev=solver.nfev, njev=solver.njev, nlu=solver.nlu,
                        wall_s=wall)
    q = np.array([q_of_t(t) for t in grid])
    return Trajectory(t=grid, y=out, q=q, stats=stats, solver='scipy-radau',
                      t_first_stop=t_first_stop)
