"""Fixed points per flow rate: the paper's closed form, the full-model root, the settled state.

Pure module. Reproduces the comparison of the paper's Fig. 3A-1 (analytic vs numerically
integrated equilibria at 2, 4, 8, 14, 20 L/min).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from valve_twin.core.equilibria import (
    analytic_equilibrium, describe_point, primary_equilibrium, solve_equilibria)
from valve_twin.core.model import ValveModel, lpm_to_si
from valve_twin.integrate.reference import simulate_radau
from valve_twin.studies.defaults import SETTLE_RATE_HZ, SETTLE_RTOL, SETTLE_TIME_S


def _state(y: np.ndarray) -> dict[str, float]:
    return {'x': float(y[0]), 'v': float(y[1]), 'p': float(y[2])}


def fixed_point_row(model: ValveModel, q_lpm: float, *, settle_time: float = SETTLE_TIME_S,
                    rtol: float = SETTLE_RTOL) -> dict[str, Any]:
    """Everything known about the equilibrium at q_lpm [L/min], as a JSON-ready dict.

    `analytic`: the paper's case 1-3 solution; `equilibrium`: the full-model root that the
    residual and eigenvalues refer to (the analytic point itself when the full model has
    none); `settled`: the final state of an integration from rest over settle_time [s]
    (omitted when settle_time <= 0).
    """
    q = lpm_to_si(q_lpm)
    analytic = analytic_equilibrium(model, q)
    roots = solve_equilibria(model, q)
    eq = primary_equilibrium(roots)
    if eq is None:
        eq = describe_point(model, analytic.x, analytic.p, q)
    row: dict[str, Any] = {
        'q_lpm': q_lpm,
        'analytic': {'x': analytic.x, 'p': analytic.p, 'case': analytic.case,
                     'real_roots': list(analytic.real_roots)},
        'equilibrium': _state(eq.y),
        'residual': eq.residual,
        'analytic_residual': describe_point(model, analytic.x, analytic.p, q).residual,
        'eigenvalues': [[float(ev.real), float(ev.imag)] for ev in eq.eigenvalues],
        'stable': eq.stable,
        'on_stop': eq.on_stop is not None,
        'stop': eq.on_stop,
        'all_equilibria': [dict(_state(e.y), stable=e.stable, stop=e.on_stop,
                                residual=e.residual) for e in roots],
    }
    if settle_time > 0:
        traj = simulate_radau(model, q, settle_time, rate_hz=SETTLE_RATE_HZ, rtol=rtol)
        final = traj.y[-1]
        row['settled'] = _state(final)
        row['settled_after_s'] = settle_time
        row['settled_rel_error'] = {
            'x': abs(final[0] - eq.x) / max(abs(eq.x), model.params.stroke * 1e-9),
            'p': abs(final[2] - eq.p) / max(abs(eq.p), 1.0)}
    return row
