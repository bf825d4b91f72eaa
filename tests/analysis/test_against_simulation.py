"""Hopf points of valve_twin.analysis against simulations of the full model (Rodas4).

The pretensioned valve (F0 = 30 N, Tab. 2 of the paper) has a Hopf point on its open
branch at 53.6 L/min: below it the equilibrium is unstable, above it stable. Runs start at
the equilibrium with the lift raised by 0.1 um and last 0.05 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.analysis import equilibrium_branch, hopf_points
from valve_twin.analysis.grazing import seat_grazing, settled_cycle
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams

KICK = 1e-7          # initial lift offset [m]
DURATION = 0.05      # [s]


@pytest.fixture(scope='module')
def hopf30():
    params = ValveParams().replace(pretension=30.0)
    (h,) = hopf_points(params, lpm_to_si(30.0), lpm_to_si(80.0), n_flows=11)
    return params, h


def _run(params, q):
    from valve_twin.integrate.session import simulate_rodas
    branch = equilibrium_branch(params, [q])
    y0 = branch.y(0) + np.array([KICK, 0.0, 0.0])
    traj = simulate_rodas(ValveModel(params), constant_flow(q), DURATION, y0=tuple(y0))
    return branch, traj.t, traj.x - branch.x[0]


def _window_pp(t, dx, t0, t1):
    sel = (t >= t0) & (t < t1)
    return np.ptp(dx[sel])


def _frequency(t, dx):
    """Mean frequency [Hz] from the upward zero crossings of dx minus its mean."""
    d = dx - dx.mean()
    up = np.flatnonzero((d[:-1] < 0.0) & (d[1:] >= 0.0))
    tc = t[up] - d[up] * (t[up + 1] - t[up]) / (d[up + 1] - d[up])
    return (len(tc) - 1) / (tc[-1] - tc[0])


def test_below_the_hopf_flow_the_equilibrium_grows_into_an_oscillation(hopf30):
    params, h = hopf30
    branch, t, dx = _run(params, 0.95 * h.q)
    growth = branch.pair_growth_rate[0]
    assert growth > 0.0
    # linear phase: the envelope grows at the eigenvalue's rate
    ratio = _window_pp(t, dx, 0.010, 0.015) / _window_pp(t, dx, 0.0, 0.005)
    assert np.log(ratio) / 0.010 == pytest.approx(growth, rel=0.1)
    # then a cycle of finite amplitude near the Hopf frequency
    late = t > 0.5 * DURATION
    assert np.ptp(dx[late]) > 100 * 2 * KICK
    assert _frequency(t[late], dx[late]) == pytest.approx(h.frequency_hz, rel=0.05)


def test_above_the_hopf_flow_the_oscillation_decays_onto_the_equilibrium(hopf30):
    params, h = hopf30
    branch, t, dx = _run(params, 1.05 * h.q)
    growth = branch.pair_growth_rate[0]
    assert growth < 0.0
    ratio = _window_pp(t, dx, 0.010, 0.015) / _window_pp(t, dx, 0.0, 0.005)
    assert np.log(ratio) / 0.010 == pytest.approx(growth, rel=0.1)
    early = t < 0.015
    assert _frequency(t[early], dx[early]) == pytest.approx(branch.pair_frequency_hz[0],
                                                            rel=0.02)
    assert np.ptp(dx[t > 0.5 * DURATION]) < 1e-2 * 2 * KICK       # e^(-253 x 0.025) = 2e-3


def test_the_cycle_grazes_the_seat_between_the_located_bracket(hopf30):
    params, h = hopf30
    g = seat_grazing(params, h, lpm_to_si(6.0), n_grid=5, bisections=3, duration=0.06)
    assert g is not None
    clears, reaches = g.bracket
    # the period-1 cycle's grazing by shooting (analysis.floquet): 36.70 L/min
    assert reaches - lpm_to_si(0.05) <= lpm_to_si(36.70) <= clears + lpm_to_si(0.05)
    by_q = {s.q: s for s in g.samples}
    assert by_q[clears].x_min > params.lift_min >= by_q[reaches].x_min
    assert settled_cycle(params, 0.95 * h.q, 0.06).x_min > params.lift_min


def test_the_hopf_point_is_supercritical(hopf30):
    """The cycle's amplitude grows as sqrt(q_H - q) below the Hopf flow, and above it a
    kick of half the equilibrium lift dies out (no coexisting cycle)."""
    from valve_twin.integrate.session import simulate_rodas
    params, h = hopf30
    scaled = []
    for f in (0.98, 0.96):
        s = settled_cycle(params, f * h.q, 0.2)
        scaled.append((s.x_max - s.x_min) / np.sqrt(1.0 - f))
    assert scaled[1] == pytest.approx(scaled[0], rel=0.03)
    q = 1.02 * h.q
    y0 = equilibrium_branch(params, [q]).y(0)
    y0[0] *= 1.5
    traj = simulate_rodas(ValveModel(params), constant_flow(q), DURATION, y0=tuple(y0))
    first = np.ptp(traj.x[traj.t < 0.005])
    assert np.ptp(traj.x[traj.t > 0.8 * DURATION]) < 0.05 * first
