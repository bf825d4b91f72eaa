"""The valve stepper's choice between DOPRI5 and RODAS4."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core import compiled
from valve_twin.core.flow_input import constant_flow
from valve_twin.core.model import lpm_to_si, ValveModel
from valve_twin.core.params import ValveParams
from valve_twin.integrate import dopri5, rodas4
from valve_twin.integrate.dense import N_ROWS
from valve_twin.integrate.session import simulate_rodas
from valve_twin.integrate.valve_stepper import (spectral_radius_bound, STABILITY, SWITCH_BAND,
                                               valve_step, within_explicit_limit)
from valve_twin.integrate.valve_system import valve_dfdt, valve_jac, valve_rhs

MODEL = ValveModel()
X2 = MODEL.params.lift_max
ATOL = np.array([1e-10, 1e-6, 0.1])


def _step(y, h, q_lpm=500.0):
    """(order of the method used, step size taken) for one valve step."""
    y1, dense = np.zeros(3), np.zeros((N_ROWS, 3))
    err, order, n_fev, n_lu, h_taken = valve_step(
        valve_rhs, valve_jac, valve_dfdt, (MODEL.pv, constant_flow(lpm_to_si(q_lpm))),
        0.0, np.array(y), h, 1e-6, ATOL, y1, dense, rodas4.workspace(3))
    assert np.isfinite(err) and np.isfinite(y1).all()
    assert (n_fev, n_lu) == ((dopri5.N_FEV_PER_STEP, 0) if order == dopri5.ORDER
                             else (rodas4.N_FEV_PER_STEP, 1))
    return order, h_taken


def _order(y, h, q_lpm=500.0):
    order, h_taken = _step(y, h, q_lpm)
    assert h_taken == h
    return order


def test_the_explicit_limit_bounds_the_true_spectral_radius():
    """Never explicit where h |lambda| exceeds the stability limit; always where even
    four times the true radius is inside it (Fujiwara's bound over-estimates the radius
    1.0-3.7x over these states, median 1.6x)."""
    rng = np.random.default_rng(3)
    for _ in range(2000):
        x = rng.uniform(-1e-6, X2 + 1e-6)
        y = np.array([x, rng.normal(0.0, 10.0), rng.uniform(-5e6, 2e7)])
        j = compiled.jacobian(y, MODEL.pv)
        rho = np.abs(np.linalg.eigvals(j)).max()
        for h in 10.0 ** rng.uniform(-9, -3, 3):
            inside = within_explicit_limit(h, j[1, 0], j[1, 1], j[1, 2], j[2, 0], j[2, 2])
            if h * rho > STABILITY:
                assert not inside, (y, h, h * rho)
            if 4.0 * h * rho <= STABILITY:
                assert inside, (y, h, h * rho)


def test_explicit_in_flight_implicit_where_stiff():
    flight = (8e-4, 5.0, 2.0e6)
    assert _order(flight, 1e-6) == dopri5.ORDER
    assert _order(flight, 1e-2) == rodas4.ORDER          # beyond the explicit limit


def test_a_step_just_beyond_the_explicit_limit_is_shortened_to_it():
    """Up to SWITCH_BAND times the limit the step is taken explicitly at the limit; beyond,
    RODAS4 takes the whole step."""
    y = np.array((8e-4, 5.0, 2.0e6))
    j = compiled.jacobian(y, MODEL.pv)
    limit = STABILITY / spectral_radius_bound(j[1, 0], j[1, 1], j[1, 2], j[2, 0], j[2, 2])
    assert _step(y, 0.9 * limit) == (dopri5.ORDER, 0.9 * limit)
    order, h_taken = _step(y, 0.9 * SWITCH_BAND * limit)
    assert order == dopri5.ORDER and h_taken == pytest.approx(limit, rel=1e-12)
    assert _step(y, 1.1 * SWITCH_BAND * limit) == (rodas4.ORDER, 1.1 * SWITCH_BAND * limit)


def test_on_a_stop_explicit_only_where_the_force_pulls_the_poppet_off():
    # upper stop, pressure pushing the poppet into it: RODAS4, however short the step
    assert _order((X2 + 1e-8, 0.5, 2.0e6), 1e-9) == rodas4.ORDER
    # seat, pressure pushing the poppet open: a rebound that must lift off
    assert _order((-1e-7, 2.0, 3.0e6), 1e-9) == dopri5.ORDER
    # seat, no pressure: the pretension holds it there
    assert _order((-1e-7, 2.0, 0.0), 1e-9) == rodas4.ORDER


def test_full_stroke_chatter_is_mostly_explicit():
    """Losing the explicit path (or its selection) fails here: in sustained chatter most
    steps are DOPRI5 steps (no LU), and the evaluations stay below the RODAS4-only
    count (914 000 for this cell)."""
    traj = simulate_rodas(ValveModel(ValveParams(mass=0.0105)),
                          constant_flow(lpm_to_si(500.0)), 0.2)
    attempts = traj.stats.steps + traj.stats.rejected
    assert traj.stats.nlu < 0.5 * attempts, traj.stats
    assert traj.stats.nfev < 700_000, traj.stats
