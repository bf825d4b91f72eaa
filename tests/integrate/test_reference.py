"""The scipy Radau reference run: settles onto the equilibria, survives rebound flow."""

from __future__ import annotations

import numpy as np
import pytest

from valve_twin.core.equilibria import analytic_equilibrium
from valve_twin.core.model import lpm_to_si
from valve_twin.errors import IntegrationError
from valve_twin.integrate.reference import simulate_radau
from valve_twin.studies.fixed_points import fixed_point_row


@pytest.mark.parametrize('q_lpm', [2.0, 4.0, 8.0, 14.0, 20.0])
def test_settled_state_matches_the_analytic_equilibrium(model, q_lpm):
    analytic = analytic_equilibrium(model, lpm_to_si(q_lpm))
    row = fixed_point_row(model, q_lpm)
    settled = row['settled']
    assert settled['x'] == pytest.approx(analytic.x, rel=1e-6)
    assert settled['p'] == pytest.approx(analytic.p, rel=1e-6)
    assert abs(settled['v']) < 1e-9
    assert row['residual'] < 1e-9 and row['stable'] and not row['on_stop']


def test_opening_at_50_lpm_reaches_the_stop_once_and_pins(model):
    traj = simulate_radau(model, lpm_to_si(50.0), 0.02)
    # the baseline valve reaches 1.7 mm after about 3.9 ms at 50 L/min
    assert traj.t_first_stop == pytest.approx(3.9e-3, rel=0.05)
    assert np.max(traj.x) <= model.params.lift_max + 1e-6
    assert traj.x[-1] == pytest.approx(model.params.lift_max, abs=1e-8)
    assert traj.t.size == 401 and traj.t[1] == pytest.approx(5e-5)
    assert traj.stats.steps > 0 and traj.stats.nfev > traj.stats.steps
    assert traj.stats.wall_s > 0 and traj.rtf > 0


def test_negative_flow_keeps_the_valve_seated_and_finite(model):
    traj = simulate_radau(model, -lpm_to_si(50.0), 0.01)
    assert np.isfinite(traj.y).all()
    assert traj.p[-1] < 0 and np.max(traj.x) <= 0.0


def test_dyno_sine_with_negative_half_waves_gives_finite_results(model):
    """An 8 Hz sine of +-20 L/min around zero: rebound half-waves included."""
    def flow(t):
        return lpm_to_si(20.0) * np.sin(2 * np.pi * 8.0 * t)

    traj = simulate_radau(model, flow, 0.15, rate_hz=2000.0)
    assert np.isfinite(traj.y).all()
    assert traj.q.min() < 0 < traj.q.max()
    assert traj.p.min() < 0 < traj.p.max()
    assert traj.x.max() > 1e-4                 # opens on the compression half-wave
    assert traj.x[traj.q < -lpm_to_si(5.0)].max() <= 1e-9   # seated while rebounding


def test_invalid_initial_state_is_refused(model):
    with pytest.raises(ValueError, match='y0'):
        simulate_radau(model, 1e-4, 0.01, y0=(0.0, np.nan, 0.0))


def test_step_budget_is_enforced(model):
    with pytest.raises(IntegrationError, match='max_steps'):
        simulate_radau(model, lpm_to_si(50.0), 0.01, max_steps=10)
